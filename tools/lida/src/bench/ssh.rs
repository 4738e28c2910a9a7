//! `lida bench --ssh PLACEMENT`: the time from launch to the first cycle of a launch whose
//! placement starts processes on other hosts over ssh, against the same run launched on this
//! host alone (one process per component), in alternating rounds, medians printed. Each ssh
//! round opens its own shared connection per host (the version check), so the figure holds the
//! whole ssh start-up. `tools/bench/ssh_namespaces.sh` makes two network namespaces with an
//! sshd and runs this there; any placement with `[hosts.NAME] ssh = ...` works as well.
//! Nothing is asserted.

use super::{launched_cycle, median};
use anyhow::{Context, Result};
use lida_core::RunId;
use lida_node::launcher::LaunchOptions;
use lida_node::placement::Placement;
use lida_runtime::Protocol;
use lida_transport::session::free_loopback_endpoint;
use std::path::Path;

/// Where the rounds go: (launch to first cycle, to every component up), in seconds.
type Startups = Vec<(f64, f64)>;

/// One launch of `options` with `placement` listening at `listen`: (to first cycle, to up).
fn startup(options: &LaunchOptions, placement: &Placement, listen: String) -> Result<(f64, f64)> {
    let fresh = LaunchOptions {
        placement: placement.clone(),
        protocol: Protocol {
            run_id: RunId::new(crate::launch::fresh_run_id()),
            ..options.protocol.clone()
        },
        listen: Some(listen),
        ..options.clone()
    };
    let (_, first, ready, started) = launched_cycle(&fresh)?;
    Ok((
        (first - started).as_secs_f64(),
        (ready - started).as_secs_f64(),
    ))
}

/// Runs the rounds: `options` (a local lockstep launch) as it is and with `file`'s placement,
/// whose nodes reach the embedded router at `listen` (an address the other hosts reach).
pub(super) fn run(options: &LaunchOptions, file: &Path, listen: &str, rounds: usize) -> Result<()> {
    let remote = Placement::load(file, &options.graph)?;
    let hosts: Vec<&String> = remote.hosts.keys().collect();
    anyhow::ensure!(
        !hosts.is_empty(),
        "{}: no [hosts.NAME] with `ssh`: nothing to start over ssh",
        file.display()
    );
    let local = Placement::one_per_component(&options.graph);
    let (mut here, mut there): (Startups, Startups) = (Vec::new(), Vec::new());
    for round in 0..rounds.max(1) {
        here.push(startup(options, &local, free_loopback_endpoint()?)?);
        let over_ssh = startup(options, &remote, listen.to_owned())
            .with_context(|| format!("round {round} over ssh"))?;
        there.push(over_ssh);
    }
    let row = |what: &str, rows: &Startups| {
        let first = median(rows.iter().map(|r| r.0).collect());
        let up = median(rows.iter().map(|r| r.1).collect());
        println!(
            "launch to first cycle, {what:<34} {:>8.1} ms  (components up after {:.1} ms)",
            first * 1e3,
            up * 1e3
        );
        first
    };
    println!("{} rounds, medians", rounds.max(1));
    let local_first = row("on this host", &here);
    let names: Vec<&str> = hosts.iter().map(|h| h.as_str()).collect();
    let remote_first = row(&format!("over ssh ({})", names.join(", ")), &there);
    println!(
        "ssh launch - local launch                 {:>8.1} ms  (goal: ssh launch ≤ 2000 ms)",
        (remote_first - local_first) * 1e3
    );
    Ok(())
}
