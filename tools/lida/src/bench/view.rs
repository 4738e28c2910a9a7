//! `lida bench --view`: what watching a run in Foxglove costs it. In one bench run, lockstep
//! launches without a viewer and with `--view` and a Foxglove client attached (a WebSocket
//! client on the `foxglove.sdk.v1` subprotocol that subscribes to every channel and reads
//! everything), and launches without a viewer whose nodes are where a viewed run puts them
//! (the viewer takes the recorder's CPU of its own), alternating; median seconds per cycle of
//! each and the costs (goal: ≤ 5%).

use super::{launched_cycle, list_us, median};
use anyhow::{Context, Result, anyhow};
use lida_core::RunId;
use lida_node::launcher::{CpuPlan, LaunchOptions, allowed_cpus};
use lida_runtime::Protocol;
use lida_transport::session::free_loopback_endpoint;
use std::time::{Duration, Instant};

/// A port that was free a moment ago.
fn free_port() -> Result<u16> {
    let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
    Ok(listener.local_addr()?.port())
}

/// Connects to the viewer on `port` (retrying while it starts), subscribes to every channel
/// it advertises and reads until it closes; returns the data messages read.
fn attach(port: u16) -> Result<u64> {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut request = tungstenite::client::IntoClientRequest::into_client_request(format!(
        "ws://127.0.0.1:{port}"
    ))?;
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        tungstenite::http::HeaderValue::from_static("foxglove.sdk.v1"),
    );
    let mut socket = loop {
        match tungstenite::connect(request.clone()) {
            Ok((socket, _)) => break socket,
            Err(_) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => return Err(anyhow!("connecting to the viewer on port {port}: {e}")),
        }
    };
    let mut data = 0;
    loop {
        match socket.read() {
            Ok(tungstenite::Message::Text(text)) => {
                let message: serde_json::Value = serde_json::from_str(&text)?;
                if message["op"] != "advertise" {
                    continue;
                }
                let subscriptions: Vec<serde_json::Value> = message["channels"]
                    .as_array()
                    .context("advertise without channels")?
                    .iter()
                    .enumerate()
                    .map(|(i, c)| serde_json::json!({"id": i + 1, "channelId": c["id"]}))
                    .collect();
                let subscribe =
                    serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
                socket.send(tungstenite::Message::text(subscribe.to_string()))?;
            }
            Ok(tungstenite::Message::Binary(_)) => data += 1,
            Ok(_) => {}
            Err(_) => return Ok(data),
        }
    }
}

/// Alternates `rounds` plain launches of `options` and viewed ones, and prints both and the
/// ratio.
pub(super) fn run(options: &LaunchOptions, rounds: usize) -> Result<()> {
    let fresh = || -> Result<LaunchOptions> {
        Ok(LaunchOptions {
            protocol: Protocol {
                run_id: RunId::new(crate::launch::fresh_run_id()),
                ..options.protocol.clone()
            },
            listen: Some(free_loopback_endpoint()?),
            ..options.clone()
        })
    };
    // A viewed run puts its nodes on the CPUs the recorder would leave them: the control is
    // the same nodes there without a viewer.
    let plan = CpuPlan::new(&allowed_cpus(), true, true);
    let (mut plain, mut viewed, mut read) = (Vec::new(), Vec::new(), Vec::new());
    let mut pinned = Vec::new();
    for _ in 0..rounds.max(1) {
        plain.push(launched_cycle(&fresh()?)?.0);
        let alone = LaunchOptions {
            node_cpus: plan.nodes.clone(),
            ..fresh()?
        };
        pinned.push(launched_cycle(&alone)?.0);
        let port = free_port()?;
        let mut watched = fresh()?;
        watched.view = Some(
            ["--port", &port.to_string(), "--view-wait"]
                .map(str::to_owned)
                .to_vec(),
        );
        let client = std::thread::spawn(move || attach(port));
        viewed.push(launched_cycle(&watched)?.0);
        read.push(
            client
                .join()
                .map_err(|_| anyhow!("the Foxglove client panicked"))??,
        );
    }
    let cycles = f64::from(options.protocol.steps + 1);
    let (p, a, v) = (
        median(plain.clone()),
        median(pinned.clone()),
        median(viewed.clone()),
    );
    println!(
        "lockstep cycle, 9 processes                 {:>9.1} µs  ({:.0} cycles/s; runs: {})",
        p * 1e6,
        1.0 / p,
        list_us(&plain)
    );
    println!(
        "the same, nodes on CPU {:<20} {:>9.1} µs  ({:.0} cycles/s; where --view puts them; runs: {})",
        plan.nodes
            .as_ref()
            .map_or("all".into(), |c| format!("{c:?}")),
        a * 1e6,
        1.0 / a,
        list_us(&pinned)
    );
    println!(
        "with --view and a client attached           {:>9.1} µs  ({:.0} cycles/s; the client read {:.1} messages a cycle; runs: {})",
        v * 1e6,
        1.0 / v,
        median(read.iter().map(|&n| n as f64).collect()) / cycles,
        list_us(&viewed)
    );
    println!(
        "viewing costs {:+.1}% against the plain run, {:+.1}% against its nodes alone where it puts them (goal ≤ 5%)",
        (v / p - 1.0) * 100.0,
        (v / a - 1.0) * 100.0
    );
    Ok(())
}
