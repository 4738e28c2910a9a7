//! One node process: a Zenoh session shared by the components placed in it, one thread each.
//! The process exits when the launcher stops the run, or — so that no orphan survives a dead
//! launcher — when the launcher's liveliness token disappears.

use crate::environment::run_environment;
use crate::launcher::LAUNCHER;
use crate::node::{NodeError, run_component};
use crate::wiring::Wiring;
use lida_core::config::{AgentConfig, WorldConfig};
use lida_transport::{SessionOptions, TransportError, keys};
use zenoh::Wait;
use zenoh::sample::SampleKind;

/// Exit code of a node whose launcher vanished.
pub const LAUNCHER_GONE: i32 = 3;

/// Where the launcher runs, for a node process: what its token going away means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Launcher {
    /// In another process: its token going means it died, and this process exits
    /// ([`LAUNCHER_GONE`]) so that no orphan survives it.
    Elsewhere,
    /// In this process (`lida run` of a graph with externals, `lida launch --in-process`): its
    /// token goes when it ends, and it ends the process itself, after it has said why (exiting
    /// here raced with that and lost its error message).
    Here,
}

/// Runs the built-in `components` of `wiring`'s graph (by instance name) in this process until
/// the run ends.
pub fn run_process(
    components: &[String],
    run: &str,
    agent: &AgentConfig,
    world: &WorldConfig,
    session: &SessionOptions,
    wiring: &Wiring,
    launcher: Launcher,
) -> Result<(), NodeError> {
    let options = session;
    let session = lida_transport::open(options)?;
    let _metrics = crate::metrics::Publishing::start(&session, run); // metrics
    let launcher_key = keys::alive(run, LAUNCHER);
    let _watch = session
        .liveliness()
        .declare_subscriber(&launcher_key)
        .callback(move |sample| {
            if sample.kind() == SampleKind::Delete && launcher == Launcher::Elsewhere {
                tracing::error!("the launcher is gone: exiting");
                std::process::exit(LAUNCHER_GONE);
            }
        })
        .wait()
        .map_err(|e| TransportError::declare("liveliness subscriber", &launcher_key, e))?;
    let instances = components
        .iter()
        .map(|name| {
            wiring
                .graph
                .instance(name)
                .ok_or_else(|| NodeError::NotInGraph(name.clone()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    std::thread::scope(|scope| {
        let mut handles = Vec::with_capacity(instances.len());
        for instance in instances {
            let session = session.clone();
            handles.push(scope.spawn(move || {
                let result = if instance
                    .kind()
                    .is_some_and(lida_graph::ComponentKind::owns_time)
                {
                    run_environment(&session, run, instance, agent, world, wiring)
                } else {
                    run_component(&session, options, run, instance, agent, world, wiring)
                };
                result.map_err(|e| say_failure(&session, run, &instance.name, e))
            }));
        }
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or(Err(NodeError::Closed)))
            .collect::<Result<Vec<()>, NodeError>>()
            .map(drop)
    })
}

/// Says why `component` failed, at once, on its `@failure` key for the launcher, which
/// prints it (its liveliness token alone cannot say why): the error comes back
/// [`NodeError::Reported`], so that the process does not print it a second time. If that put
/// fails, the process logs it here and returns it as it was.
fn say_failure(
    session: &zenoh::Session,
    run: &str,
    component: &str,
    error: NodeError,
) -> NodeError {
    let failure = crate::node::NodeFailure {
        component: component.to_owned(),
        error: error.to_string(),
    };
    let key = keys::failure(run, component);
    match session.put(&key, lida_transport::encode(&failure)).wait() {
        Ok(()) => NodeError::Reported(Box::new(error)),
        Err(e) => {
            tracing::error!("{component}: {error} (and cannot say so on `{key}`: {e})");
            error
        }
    }
}
