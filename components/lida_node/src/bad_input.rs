//! A payload on a node's input that does not decode as its port's type. From an external
//! component, in lockstep, its cycle can never run, and the run would wait for it forever: once
//! the run has started, the node fails at once, naming the sender (component and port), the field and itself, and the
//! launcher hears why on the node's `@failure` key. On a built-in component's key (built-ins
//! never send what does not decode, so it is a stranger's), before the start (components
//! publish only after it) and in free-run (which goes on without any one message) it is
//! dropped and counted in the report's `dropped_messages`.

use crate::message::MessageError;
use crate::node::{Dropped, Event, NodeError};
use lida_graph::PortRef;
use lida_runtime::Protocol;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};

/// One node's handling of undecodable inputs, shared by its subscribers' callbacks.
#[derive(Debug)]
pub(crate) struct BadInput {
    receiver: String,
    dropped: Dropped,
    lockstep: AtomicBool,
    failed: Mutex<mpsc::Sender<Event>>,
}

impl BadInput {
    /// The handling of component `receiver`: drops are counted in `dropped`, a lockstep
    /// failure goes to `failed` (the node's loop).
    pub(crate) fn new(
        receiver: &str,
        dropped: &Dropped,
        failed: &mpsc::Sender<Event>,
    ) -> Arc<Self> {
        Arc::new(Self {
            receiver: receiver.to_owned(),
            dropped: dropped.clone(),
            lockstep: AtomicBool::new(false),
            failed: Mutex::new(failed.clone()),
        })
    }

    /// The run started with `protocol`: in lockstep, an undecodable input fails the node.
    pub(crate) fn start(&self, protocol: &Protocol) {
        self.lockstep
            .store(protocol.free_run.is_none(), Ordering::Relaxed);
    }

    /// A payload that did not decode on a built-in component's key: a stranger's, counted.
    pub(crate) fn stranger(&self, error: MessageError) {
        self.dropped.count(error);
    }

    /// A payload from the external component's output `from` did not decode.
    pub(crate) fn on(&self, from: &PortRef, error: MessageError) {
        if !self.lockstep.load(Ordering::Relaxed) {
            return self.dropped.count(error);
        }
        let failure = NodeError::Undecodable {
            receiver: self.receiver.clone(),
            sender: from.component.clone(),
            port: from.port.clone(),
            reason: error.to_string(),
        };
        if let Ok(tx) = self.failed.lock() {
            let _ = tx.send(Event::Failed(failure));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lida_graph::MessageType;

    fn bad_coalition() -> MessageError {
        crate::message::decode(MessageType::Coalition, "lida/r/attention/coalition", b"{}")
            .expect_err("no fields")
    }

    #[test]
    fn lockstep_fails_naming_sender_port_field_and_receiver_free_run_counts() {
        let (tx, rx) = mpsc::channel();
        let dropped = Dropped::default();
        let bad = BadInput::new("global_workspace", &dropped, &tx);
        let from = PortRef {
            component: "attention".into(),
            port: "coalition".into(),
        };
        bad.on(&from, bad_coalition());
        assert_eq!(
            dropped.total(),
            1,
            "before the start: a stranger's, dropped"
        );
        assert!(rx.try_recv().is_err());
        bad.start(&Protocol::default());
        bad.on(&from, bad_coalition());
        let Ok(Event::Failed(e)) = rx.try_recv() else {
            panic!("lockstep: the node fails")
        };
        let text = e.to_string();
        for word in [
            "global_workspace",
            "`attention`",
            "`coalition`",
            "missing field",
        ] {
            assert!(text.contains(word), "{word} in {text}");
        }
        bad.start(&Protocol {
            free_run: Some(1.0),
            ..Protocol::default()
        });
        bad.on(&from, bad_coalition());
        assert_eq!(dropped.total(), 2, "free-run: dropped and counted");
        assert!(rx.try_recv().is_err());
    }
}
