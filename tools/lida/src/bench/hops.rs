//! Raw transport latencies for `lida bench`, without any LIDA code in the way: one Zenoh hop
//! (a ring of two processes, like zenoh's `z_ping`/`z_pong`), a ring of as many processes as
//! the lockstep cycle has (each relays what it gets at once), and one iceoryx2 frame.

use super::median;
use anyhow::{Context, Result, anyhow};
use lida_transport::frames::{FramePublisher, FrameSubscriber, RawFrame};
use lida_transport::session::free_loopback_endpoint;
use lida_transport::{Mode, SessionOptions};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// A relay process: everything on `input` is put on `output` at once (from the callback), until
/// `<input>/stop`.
pub fn relay(endpoint: &str, input: &str, output: &str) -> Result<()> {
    let session = lida_transport::open(&SessionOptions::peer(vec![endpoint.to_owned()]))?;
    let out = session
        .declare_publisher(output.to_owned())
        .express(true)
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let _relay = session
        .declare_subscriber(input.to_owned())
        .callback(move |s| {
            let _ = out.put(s.payload().clone()).wait();
        })
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let stop = session
        .declare_subscriber(format!("{input}/stop"))
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let _ = stop.recv_timeout(Duration::from_secs(120));
    Ok(())
}

/// How the rounds of a ring are timed.
pub struct Rounds {
    /// Rounds measured.
    pub count: usize,
    /// Wait before each round (zero: back to back).
    pub pause: Duration,
}

/// A ring through `relays` child processes and this one: the median time of one round, in
/// seconds. The children join a router this process embeds, as `lida launch`'s nodes do.
pub fn ring(relays: usize, rounds: Rounds) -> Result<f64> {
    let endpoint = free_loopback_endpoint()?;
    let session = lida_transport::open(&SessionOptions {
        mode: Mode::Router,
        listen: vec![endpoint.clone()],
        connect: vec![],
        config_file: None,
        config_text: None,
        lease: None,
    })?;
    let prefix = format!("bench/{}", crate::launch::fresh_run_id());
    let key = |i: usize| format!("{prefix}/r{i}");
    let mut children = Vec::with_capacity(relays);
    for i in 0..relays {
        let child = std::process::Command::new(std::env::current_exe()?)
            .args(["bench", "--relay", &endpoint, &key(i), &key(i + 1)])
            .spawn()
            .context("starting a relay process")?;
        children.push(child);
    }
    let result = time_rounds(&session, &key(0), &key(relays), rounds);
    for i in 0..relays {
        let _ = session.put(format!("{}/stop", key(i)), "").wait();
    }
    for mut child in children {
        let _ = child.wait();
    }
    result
}

fn time_rounds(session: &zenoh::Session, first: &str, last: &str, rounds: Rounds) -> Result<f64> {
    let replies = session
        .declare_subscriber(last.to_owned())
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let publisher = session
        .declare_publisher(first.to_owned())
        .express(true)
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let payload = vec![0u8; 64];
    let put = || {
        publisher
            .put(payload.clone())
            .wait()
            .map_err(|e| anyhow!("{e}"))
    };
    // Warm up until the whole ring has its routes, then let stragglers arrive and drop them.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        put()?;
        let answered = replies
            .recv_timeout(Duration::from_millis(50))
            .map_err(|e| anyhow!("{e}"))?
            .is_some();
        if answered {
            break;
        }
        if Instant::now() > deadline {
            return Err(anyhow!("the ring never answered"));
        }
    }
    std::thread::sleep(Duration::from_millis(100));
    while replies.try_recv().map_err(|e| anyhow!("{e}"))?.is_some() {}
    let mut samples = Vec::with_capacity(rounds.count);
    for _ in 0..rounds.count {
        if !rounds.pause.is_zero() {
            std::thread::sleep(rounds.pause);
        }
        let t = Instant::now();
        put()?;
        replies.recv().map_err(|e| anyhow!("{e}"))?;
        samples.push(t.elapsed().as_secs_f64());
    }
    Ok(median(samples))
}

/// One iceoryx2 frame between two threads: ping-pong over two frame services, halved.
pub fn iceoryx2_hop(round_trips: usize) -> Result<f64> {
    let run = crate::launch::fresh_run_id();
    let (ping_run, pong_run) = (format!("{run}-ping"), format!("{run}-pong"));
    let ping = FramePublisher::create(&ping_run)?;
    let pong_sub = FrameSubscriber::open(&pong_run)?;
    let echo = std::thread::spawn({
        let (ping_run, pong_run) = (ping_run.clone(), pong_run.clone());
        move || -> Result<()> {
            let sub = FrameSubscriber::open(&ping_run)?;
            let publisher = FramePublisher::create(&pong_run)?;
            loop {
                if let Some(f) = sub.receive_timeout(Duration::from_secs(5))? {
                    if f.step == u32::MAX {
                        return Ok(());
                    }
                    publisher.publish(&f)?;
                } else {
                    return Ok(());
                }
            }
        }
    });
    ping.wait_for_subscribers(1, Duration::from_secs(5))?;
    let mut frame = RawFrame::zeroed();
    let mut samples = Vec::with_capacity(round_trips);
    for i in 0..round_trips + 10 {
        frame.step = i as u32;
        let t = Instant::now();
        ping.publish(&frame)?;
        while pong_sub.receive_timeout(Duration::from_secs(5))?.is_none() {}
        if i >= 10 {
            samples.push(t.elapsed().as_secs_f64() / 2.0);
        }
    }
    frame.step = u32::MAX;
    ping.publish(&frame)?;
    echo.join().map_err(|_| anyhow!("echo thread panicked"))??;
    Ok(median(samples))
}

/// A relay process of the iceoryx2 ring: every frame on run `input`'s frame service is
/// published at once on run `output`'s, until a frame with step `u32::MAX` (passed on).
pub fn relay_shm(input: &str, output: &str, spin: Duration) -> Result<()> {
    let mut sub = FrameSubscriber::open(input)?;
    sub.set_spin(spin);
    let publisher = FramePublisher::create(output)?;
    publisher.wait_for_subscribers(1, Duration::from_secs(10))?;
    loop {
        match sub.receive_timeout(Duration::from_secs(30))? {
            Some(frame) => {
                publisher.publish(&frame)?;
                if frame.step == u32::MAX {
                    return Ok(());
                }
            }
            None => return Err(anyhow!("the iceoryx2 ring went quiet")),
        }
    }
}

/// A ring of iceoryx2 frame services through `relays` child processes and this one, each
/// polling for `spin` and then sleeping on its frames-ready event: the median time of one
/// round, in seconds. It is the cycle's shape with shared memory on every hop.
pub fn ring_shm(relays: usize, rounds: Rounds, spin: Duration) -> Result<f64> {
    let base = crate::launch::fresh_run_id();
    let run = |i: usize| format!("{base}-r{i}");
    let first = FramePublisher::create(&run(0))?;
    let mut last = FrameSubscriber::open(&run(relays))?;
    last.set_spin(spin);
    let spin_us = spin.as_micros().to_string();
    let mut children = Vec::with_capacity(relays);
    for i in 0..relays {
        let child = std::process::Command::new(std::env::current_exe()?)
            .args(["bench", "--relay-shm", &run(i), &run(i + 1), &spin_us])
            .spawn()
            .context("starting an iceoryx2 relay process")?;
        children.push(child);
    }
    let result = (|| -> Result<f64> {
        first.wait_for_subscribers(1, Duration::from_secs(10))?;
        let mut frame = RawFrame::zeroed();
        let mut samples = Vec::with_capacity(rounds.count);
        for i in 0..rounds.count + 10 {
            if !rounds.pause.is_zero() {
                std::thread::sleep(rounds.pause);
            }
            frame.step = i as u32;
            let t = Instant::now();
            first.publish(&frame)?;
            if last.receive_timeout(Duration::from_secs(10))?.is_none() {
                return Err(anyhow!("the iceoryx2 ring never answered"));
            }
            if i >= 10 {
                samples.push(t.elapsed().as_secs_f64());
            }
        }
        Ok(median(samples))
    })();
    let mut stop = RawFrame::zeroed();
    stop.step = u32::MAX;
    let _ = first.publish(&stop);
    for mut child in children {
        let _ = child.wait();
    }
    result
}
