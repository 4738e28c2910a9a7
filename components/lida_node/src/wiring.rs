//! Which path each message of a node takes. Every message goes on Zenoh under its key, for
//! every observer (recorders, `lida topic`, other languages) and every consumer on another
//! host. A consumer on the same host but in another process gets it over iceoryx2 shared
//! memory instead (`lida_transport::ports`): one kernel wake-up per hop instead of Zenoh's
//! TCP path. Components in one process keep Zenoh's in-session delivery, a function call.
//! The environment's frames follow their own setting ([`FramesMode`]). External components
//! speak Zenoh only. The placement decides; the launcher hands each process its share.

use crate::frames::FramesMode;
use lida_graph::{ComponentKind, Graph, Instance, PortRef, ports};
use lida_transport::frames::DEFAULT_SPIN;
use std::sync::Arc;
use std::time::Duration;

/// A node process's paths.
#[derive(Clone, Debug, PartialEq)]
pub struct Wiring {
    /// The run's graph.
    pub graph: Arc<Graph>,
    /// How frames reach Sensory Memory.
    pub frames: FramesMode,
    /// Built-in components on this host in other processes: messages to and from them travel
    /// over shared memory. Empty: everything over Zenoh.
    pub shm_peers: Vec<String>,
    /// How long a shared-memory input polls before it sleeps (see
    /// `lida_transport::ports::ShmInbox::set_spin`).
    pub spin: Duration,
}

impl Wiring {
    /// Everything over Zenoh, frames as `frames` says.
    pub fn zenoh(graph: Arc<Graph>, frames: FramesMode) -> Self {
        Self {
            graph,
            frames,
            shm_peers: Vec::new(),
            spin: DEFAULT_SPIN,
        }
    }

    /// Whether `from` is the environment's frame port, whose messages have their own path.
    pub fn is_frame(&self, from: &PortRef) -> bool {
        from.port == ports::ENVIRONMENT_FRAME.name
            && self
                .graph
                .instance(&from.component)
                .is_some_and(|i| i.kind().is_some_and(ComponentKind::owns_time))
    }

    /// Whether a message from `from` to a built-in component of this process travels over
    /// shared memory. The environment's frame port never does: frames have their own path.
    pub fn over_shm(&self, from: &PortRef) -> bool {
        !self.is_frame(from) && self.shm_peers.contains(&from.component)
    }

    /// Whether `consumer`'s input from `from` arrives over shared memory here: as a message
    /// ([`Wiring::over_shm`]) or, for Sensory Memory, as frames.
    pub fn input_over_shm(&self, consumer: &Instance, from: &PortRef) -> bool {
        if consumer.kind().is_none() {
            false
        } else if self.is_frame(from) {
            // A built-in consumer of the frames (Sensory Memory in the paper's graph).
            self.frames == FramesMode::Shm
        } else {
            self.over_shm(from)
        }
    }

    /// The consumers of `from` this process reaches over shared memory.
    pub fn shm_consumers(&self, from: &PortRef) -> Vec<String> {
        if self.is_frame(from) {
            return Vec::new();
        }
        let mut names: Vec<String> = self
            .graph
            .consumers(from)
            .filter(|(c, _)| c.kind().is_some() && self.shm_peers.contains(&c.name))
            .map(|(c, _)| c.name.clone())
            .collect();
        names.dedup();
        names
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn port(component: &str, port: &str) -> PortRef {
        PortRef {
            component: component.into(),
            port: port.into(),
        }
    }

    #[test]
    fn peers_get_shared_memory_and_frames_keep_their_own_path() {
        let graph = Arc::new(lida_config::default_graph().config);
        let peers = ["environment", "pam", "sms", "global_workspace"];
        let wiring = Wiring {
            shm_peers: peers.map(String::from).to_vec(),
            ..Wiring::zenoh(graph.clone(), FramesMode::Zenoh)
        };
        assert!(wiring.over_shm(&port("pam", "percept")));
        assert!(!wiring.over_shm(&port("csm", "situation")), "not a peer");
        assert!(
            !wiring.over_shm(&port("environment", "frame")),
            "frames decide"
        );
        assert_eq!(
            wiring.shm_consumers(&port("sensory_memory", "data")),
            ["pam", "sms"]
        );
        assert_eq!(
            wiring.shm_consumers(&port("global_workspace", "broadcast")),
            ["sms"],
            "procedural memory is not a peer"
        );
        assert!(
            wiring
                .shm_consumers(&port("environment", "frame"))
                .is_empty()
        );
        let shm_frames = Wiring::zenoh(graph.clone(), FramesMode::Shm);
        assert!(shm_frames.shm_consumers(&port("sms", "output")).is_empty());
        let memory = graph.instance("sensory_memory").unwrap();
        let sms = graph.instance("sms").unwrap();
        assert!(!wiring.input_over_shm(memory, &port("environment", "frame")));
        assert!(shm_frames.input_over_shm(memory, &port("environment", "frame")));
        assert!(wiring.input_over_shm(sms, &port("global_workspace", "broadcast")));
    }
}
