//! Which path each message of a node takes. Every message goes on Zenoh under its key, for
//! every observer (recorders, `lida topic`, other languages) and every consumer on another
//! host. A consumer on the same host but in another process gets it over iceoryx2 shared
//! memory instead (`lida_transport::ports`): one kernel wake-up per hop instead of Zenoh's
//! TCP path. Components in one process keep Zenoh's in-session delivery, a function call.
//! The environment's frames follow their own setting ([`FramesMode`]). The placement
//! decides both; the launcher hands each process its share.

use crate::frames::FramesMode;
use crate::graph::ComponentKind;
use lida_transport::frames::DEFAULT_SPIN;
use std::time::Duration;

/// A node process's paths.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Wiring {
    /// How frames reach Sensory Memory.
    pub frames: FramesMode,
    /// Components on this host in other processes: messages to and from them travel over
    /// shared memory. Empty: everything over Zenoh.
    pub shm_peers: Vec<ComponentKind>,
    /// How long a shared-memory input polls before it sleeps (see
    /// `lida_transport::ports::ShmInbox::set_spin`).
    pub spin: Duration,
}

impl Wiring {
    /// Everything over Zenoh, frames as `frames` says.
    pub fn zenoh(frames: FramesMode) -> Self {
        Self {
            frames,
            shm_peers: Vec::new(),
            spin: DEFAULT_SPIN,
        }
    }

    /// Whether a message from `from`'s `port` to a component of this process travels over
    /// shared memory. The environment's frame port never does: frames have their own path.
    pub fn over_shm(&self, from: ComponentKind, port: &str) -> bool {
        !(from == ComponentKind::Environment && port == "frame") && self.shm_peers.contains(&from)
    }

    /// Whether `consumer`'s input from `from`'s `port` arrives over shared memory here: as a
    /// message ([`Wiring::over_shm`]) or, for Sensory Memory, as frames.
    pub fn input_over_shm(&self, consumer: ComponentKind, from: ComponentKind, port: &str) -> bool {
        let frame = from == ComponentKind::Environment && port == "frame";
        if frame {
            consumer == ComponentKind::SensoryMemory && self.frames == FramesMode::Shm
        } else {
            self.over_shm(from, port)
        }
    }

    /// The consumers of `kind`'s `port` this process reaches over shared memory.
    pub fn shm_consumers(&self, kind: ComponentKind, port: &str) -> Vec<ComponentKind> {
        if kind == ComponentKind::Environment && port == "frame" {
            return Vec::new();
        }
        kind.consumers(port)
            .into_iter()
            .filter(|c| self.shm_peers.contains(c))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ComponentKind::*;

    #[test]
    fn peers_get_shared_memory_and_frames_keep_their_own_path() {
        let wiring = Wiring {
            shm_peers: vec![Environment, Pam, Sms, GlobalWorkspace],
            ..Wiring::zenoh(FramesMode::Zenoh)
        };
        assert!(wiring.over_shm(Pam, "percept"));
        assert!(!wiring.over_shm(Csm, "situation"), "not a peer");
        assert!(!wiring.over_shm(Environment, "frame"), "frames decide");
        assert_eq!(wiring.shm_consumers(SensoryMemory, "data"), vec![Pam, Sms]);
        assert_eq!(
            wiring.shm_consumers(GlobalWorkspace, "broadcast"),
            vec![Sms],
            "procedural memory is not a peer"
        );
        assert!(wiring.shm_consumers(Environment, "frame").is_empty());
        assert!(
            Wiring::zenoh(FramesMode::Shm)
                .shm_consumers(Sms, "output")
                .is_empty()
        );
        assert!(!wiring.input_over_shm(SensoryMemory, Environment, "frame"));
        assert!(Wiring::zenoh(FramesMode::Shm).input_over_shm(SensoryMemory, Environment, "frame"));
        assert!(wiring.input_over_shm(Sms, GlobalWorkspace, "broadcast"));
    }
}
