//! The metrics page over plain HTTP/1.1 on a std [`TcpListener`]: `GET /metrics` answers the
//! text format, anything else 404. One short-lived connection at a time, on a thread of its
//! own; a scraper that does not send its request within 2 s is dropped.

use crate::MetricsError;
use crate::meter::{Registry, Sampler};
use crate::prometheus::CONTENT_TYPE;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// What the page shows, rendered at each scrape.
pub type Page = Arc<dyn Fn() -> String + Send + Sync>;

/// A running metrics server; dropping it stops it.
pub struct MetricsServer {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
}

impl std::fmt::Debug for MetricsServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MetricsServer")
            .field("addr", &self.addr)
            .finish()
    }
}

impl MetricsServer {
    /// Listens on `addr` (`HOST:PORT`; port 0 picks a free one) and serves `page`.
    pub fn start(addr: &str, page: Page) -> Result<Self, MetricsError> {
        let bad = |reason: String| MetricsError::BadAddress {
            addr: addr.to_owned(),
            reason,
        };
        let target = addr
            .to_socket_addrs()
            .map_err(|e| bad(e.to_string()))?
            .next()
            .ok_or_else(|| bad("it names no address".into()))?;
        let listener = TcpListener::bind(target).map_err(|source| MetricsError::Bind {
            addr: addr.to_owned(),
            source,
        })?;
        let local = listener.local_addr().map_err(|source| MetricsError::Bind {
            addr: addr.to_owned(),
            source,
        })?;
        let stop = Arc::new(AtomicBool::new(false));
        let stopped = stop.clone();
        std::thread::Builder::new()
            .name("metrics-http".into())
            .spawn(move || {
                for stream in listener.incoming() {
                    if stopped.load(Ordering::Relaxed) {
                        return;
                    }
                    if let Ok(stream) = stream
                        && let Err(e) = answer(stream, &page)
                    {
                        tracing::debug!("metrics: a scrape failed: {e}");
                    }
                }
            })
            .map_err(|source| MetricsError::Bind {
                addr: addr.to_owned(),
                source,
            })?;
        Ok(Self { addr: local, stop })
    }

    /// Serves the page of run `run`'s components metered in `registry` (a process's own:
    /// `lida run` and `lida node`).
    pub fn registry(
        addr: &str,
        registry: &'static Registry,
        run: &str,
    ) -> Result<Self, MetricsError> {
        let run = run.to_owned();
        let page = move || crate::prometheus::render(&Sampler::new().sample(registry, &run, false));
        Self::start(addr, Arc::new(page))
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for MetricsServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Wakes the accepting thread, which then sees the flag.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
    }
}

/// Reads one request and answers it.
fn answer(mut stream: TcpStream, page: &Page) -> std::io::Result<()> {
    stream.set_read_timeout(Some(Duration::from_secs(2)))?;
    stream.set_write_timeout(Some(Duration::from_secs(5)))?;
    let mut request = Vec::with_capacity(512);
    let mut buffer = [0u8; 512];
    while !request.windows(4).any(|w| w == b"\r\n\r\n") && request.len() < 16 * 1024 {
        let n = stream.read(&mut buffer)?;
        if n == 0 {
            break;
        }
        request.extend_from_slice(&buffer[..n]);
    }
    let line = String::from_utf8_lossy(&request);
    let mut words = line.split_whitespace();
    let (method, target) = (words.next().unwrap_or(""), words.next().unwrap_or(""));
    let path = target.split('?').next().unwrap_or("");
    let (status, content_type, body) = match (method, path) {
        ("GET" | "HEAD", "/metrics") => ("200 OK", CONTENT_TYPE, page()),
        ("GET" | "HEAD", "/") => (
            "200 OK",
            "text/plain; charset=utf-8",
            "lida metrics: see /metrics\n".to_owned(),
        ),
        _ => (
            "404 Not Found",
            "text/plain; charset=utf-8",
            "not found\n".to_owned(),
        ),
    };
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    if method != "HEAD" {
        stream.write_all(body.as_bytes())?;
    }
    stream.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(addr: SocketAddr, path: &str) -> String {
        let mut stream = TcpStream::connect(addr).unwrap();
        write!(stream, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
        let mut reply = String::new();
        stream.read_to_string(&mut reply).unwrap();
        reply
    }

    #[test]
    fn the_page_is_served_at_metrics_and_nothing_else() {
        let server =
            MetricsServer::start("127.0.0.1:0", Arc::new(|| "x_total 1\n".to_owned())).unwrap();
        let reply = get(server.addr(), "/metrics");
        assert!(reply.starts_with("HTTP/1.1 200 OK\r\n"), "{reply}");
        assert!(reply.contains("version=0.0.4"));
        assert!(reply.ends_with("\r\n\r\nx_total 1\n"));
        assert!(get(server.addr(), "/other").starts_with("HTTP/1.1 404"));
    }

    #[test]
    fn a_bad_address_is_named() {
        let e = MetricsServer::start("nonsense", Arc::new(String::new)).unwrap_err();
        assert!(e.to_string().contains("`nonsense`"), "{e}");
    }
}
