//! Bus messages between processes on one host over iceoryx2 shared memory: the fast path of
//! a port whose publisher and subscriber share a host but not a process.
//!
//! A port `lida/<run>/<component>/<port>` is, besides its Zenoh key, an iceoryx2
//! publish-subscribe service of the same name carrying the message's encoded bytes (`[u8]`, the
//! same JSON as on Zenoh). Each consuming component owns one **inbox**: an event service
//! `lida/<run>/<component>/inbox` whose listener wakes it when any of its ports has a message,
//! and a subscriber per input port. A [`ShmPublisher`] sends the bytes, then notifies the inbox
//! of every consumer it was created for.
//!
//! One hop costs at most one kernel wake-up (a unix datagram), instead of Zenoh's TCP write,
//! reactor wake and task hand-offs (`lida bench` times both; docs/performance.md has the
//! numbers). A publisher can wake its consumers ahead of a message ([`ShmPublisher::wake`]),
//! when it starts computing one: their wake-up then overlaps the computation and they poll
//! for the message ([`crate::shm::DEFAULT_SPIN`], 100 µs).
//!
//! # Delivery guarantees
//!
//! The frame service's (see [`crate::frames`]): no safe overflow, history 0, a subscriber
//! buffer of [`PORT_BUFFER`] messages; a full buffer blocks the publisher (never drops) for at
//! most [`DEFAULT_BLOCK_TIMEOUT`], then [`FrameError::Backpressure`]. Messages sent before a
//! subscriber exists are lost, so an [`ShmInbox`] must be opened before its component announces
//! itself, and publishers publish only once every component is visible. One publisher per
//! port: no other process can put anything on it.
//!
//! Messages may be of any size: a publisher starts with slots of [`INITIAL_SLOT`] bytes and
//! grows them (to the next power of two) when a message does not fit.

use crate::shm::{
    DEFAULT_BLOCK_TIMEOUT, DEFAULT_SPIN, EventService, FrameError, Ipc, MAX_SUBSCRIBERS,
    create_node, enter, notify_all, open_event, poll_then_wait, retry_until, send_err, setup_err,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::fmt;
use std::time::Duration;

/// Depth of a consumer's buffer per port, in messages. Lockstep holds at most a couple per
/// port in flight; the rest is headroom for free-run bursts.
pub const PORT_BUFFER: usize = 64;
/// Depth of a polling reader's buffer per port (a recorder draining on a timer): it may fall
/// this far behind before the publisher waits for it.
pub const POLLING_BUFFER: usize = 1024;
/// Bytes a publisher's sample slots start with (the paper's agent's messages are under 1 KiB);
/// larger messages grow them.
pub const INITIAL_SLOT: usize = 1024;
/// Most publishers that may notify one inbox (a component's input ports).
const MAX_NOTIFIERS: usize = 8;

/// The iceoryx2 service of a port: `lida/<run>/<component>/<port>`, as its Zenoh key.
pub fn port_service(run: &str, component: &str, port: &str) -> String {
    format!("lida/{run}/{component}/{port}")
}

/// The event service that wakes `component`: `lida/<run>/<component>/inbox`.
pub fn inbox_event(run: &str, component: &str) -> String {
    format!("lida/{run}/{component}/inbox")
}

type PortService = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [u8], ()>;

/// Opens or creates a port's service with the settings both sides must agree on.
fn open_port(node: &Node<Ipc>, service: &str) -> Result<PortService, FrameError> {
    let name = ServiceName::new(service).map_err(|e| setup_err(service, "name the service", e))?;
    node.service_builder(&name)
        .publish_subscribe::<[u8]>()
        .enable_safe_overflow(false)
        .history_size(0)
        .subscriber_max_buffer_size(POLLING_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .max_publishers(1)
        .max_subscribers(MAX_SUBSCRIBERS)
        .open_or_create()
        .map_err(|e| setup_err(service, "open or create the publish-subscribe service", e))
}

/// Opens or creates an inbox's event service.
fn open_inbox(node: &Node<Ipc>, event: &str) -> Result<EventService, FrameError> {
    open_event(node, event, MAX_NOTIFIERS, 2)
}

/// The sending side of one port.
pub struct ShmPublisher {
    // Fields drop in order: ports first, then services, then the node.
    publisher: Publisher<Ipc, [u8], ()>,
    notifiers: Vec<Notifier<Ipc>>,
    _port: PortService,
    _inboxes: Vec<EventService>,
    _node: Node<Ipc>,
    service: String,
    block_timeout: Duration,
}

impl fmt::Debug for ShmPublisher {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ShmPublisher")
            .field("service", &self.service)
            .field("consumers", &self.notifiers.len())
            .finish_non_exhaustive()
    }
}

impl ShmPublisher {
    /// Creates the publisher of `component`'s `port` in `run`, waking the inboxes of
    /// `consumers` after each message.
    pub fn create(
        run: &str,
        component: &str,
        port: &str,
        consumers: &[&str],
    ) -> Result<Self, FrameError> {
        enter(run)?;
        let service = port_service(run, component, port);
        let node = create_node(&format!("lida-{component}-{port}"), run, &service)?;
        let port_factory = open_port(&node, &service)?;
        let mut inboxes = Vec::with_capacity(consumers.len());
        let mut notifiers = Vec::with_capacity(consumers.len());
        for consumer in consumers {
            let event = inbox_event(run, consumer);
            let inbox = open_inbox(&node, &event)?;
            notifiers.push(
                inbox
                    .notifier_builder()
                    .create()
                    .map_err(|e| setup_err(&event, "create the inbox notifier", e))?,
            );
            inboxes.push(inbox);
        }
        let block_timeout = DEFAULT_BLOCK_TIMEOUT;
        let publisher = port_factory
            .publisher_builder()
            .initial_max_slice_len(INITIAL_SLOT)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
            .set_backpressure_handler(retry_until(block_timeout))
            .create()
            .map_err(|e| setup_err(&service, "create the publisher", e))?;
        Ok(Self {
            publisher,
            notifiers,
            _port: port_factory,
            _inboxes: inboxes,
            _node: node,
            service,
            block_timeout,
        })
    }

    /// The iceoryx2 service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// Wakes the consumers' inboxes without a message, so that they poll when the next one
    /// comes: call it when one is about to be computed, and their wake-up overlaps the work.
    pub fn wake(&self) {
        notify_all(&self.notifiers, &self.service);
    }

    /// Sends `bytes` to every subscriber of the port, then wakes the consumers' inboxes.
    /// Blocks while a subscriber's buffer is full (see the module docs).
    pub fn publish(&self, bytes: &[u8]) -> Result<(), FrameError> {
        let sample =
            self.publisher
                .loan_slice_uninit(bytes.len())
                .map_err(|e| FrameError::Send {
                    service: self.service.clone(),
                    detail: format!("cannot loan {} bytes: {e:?}", bytes.len()),
                })?;
        sample
            .write_from_slice(bytes)
            .send()
            .map_err(|e| send_err(&self.service, self.block_timeout, e))?;
        // Delivered already; a lost wake-up costs a waiting inbox one wait slice at most.
        notify_all(&self.notifiers, &self.service);
        Ok(())
    }
}

/// The receiving side of a component: its inbox event and a subscriber per input port.
pub struct ShmInbox {
    // Fields drop in order: ports first, then services, then the node.
    subscribers: Vec<Subscriber<Ipc, [u8], ()>>,
    /// `None` for a polling reader: no publisher wakes it.
    listener: Option<Listener<Ipc>>,
    _ports: Vec<PortService>,
    _inbox: Option<EventService>,
    _node: Node<Ipc>,
    event: String,
    spin: Duration,
}

impl fmt::Debug for ShmInbox {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ShmInbox")
            .field("event", &self.event)
            .field("ports", &self.subscribers.len())
            .finish_non_exhaustive()
    }
}

impl ShmInbox {
    /// Opens `component`'s inbox in `run` with a subscriber on each of `inputs`
    /// (`(producer, port)`, in order: [`ShmInbox::receive_timeout`] reports messages by their
    /// index here).
    pub fn open(run: &str, component: &str, inputs: &[(&str, &str)]) -> Result<Self, FrameError> {
        Self::open_with(run, Some(component), inputs)
    }

    /// Subscribers on `inputs` without an inbox, for a reader that drains them on its own timer
    /// (a recorder): publishers wake no one for it. [`ShmInbox::receive_timeout`] then sleeps
    /// 1 ms between checks.
    pub fn open_polling(run: &str, inputs: &[(&str, &str)]) -> Result<Self, FrameError> {
        Self::open_with(run, None, inputs)
    }

    fn open_with(
        run: &str,
        component: Option<&str>,
        inputs: &[(&str, &str)],
    ) -> Result<Self, FrameError> {
        enter(run)?;
        let event = match component {
            Some(c) => inbox_event(run, c),
            None => format!("lida/{run}/polling reader"),
        };
        let node = create_node(
            &format!("lida-{}-inbox", component.unwrap_or("reader")),
            run,
            &event,
        )?;
        let (inbox, listener) = match component {
            Some(_) => {
                let inbox = open_inbox(&node, &event)?;
                // The listener first: once a publisher sees a subscriber, its wake-ups reach
                // us too.
                let listener = inbox
                    .listener_builder()
                    .create()
                    .map_err(|e| setup_err(&event, "create the inbox listener", e))?;
                (Some(inbox), Some(listener))
            }
            None => (None, None),
        };
        let (mut ports, mut subscribers) = (Vec::new(), Vec::new());
        for (producer, port) in inputs {
            let service = port_service(run, producer, port);
            let factory = open_port(&node, &service)?;
            subscribers.push(
                factory
                    .subscriber_builder()
                    .buffer_size(if component.is_some() {
                        PORT_BUFFER
                    } else {
                        POLLING_BUFFER
                    })
                    .create()
                    .map_err(|e| setup_err(&service, "create the subscriber", e))?,
            );
            ports.push(factory);
        }
        Ok(Self {
            subscribers,
            listener,
            _ports: ports,
            _inbox: inbox,
            _node: node,
            event,
            spin: DEFAULT_SPIN,
        })
    }

    /// Sets how long [`ShmInbox::receive_timeout`] polls (yielding the CPU between checks)
    /// when it starts waiting and after each wake-up, before it sleeps on the inbox event;
    /// [`DEFAULT_SPIN`] unless set. Zero sleeps at once: the least CPU, the slowest hops.
    pub fn set_spin(&mut self, spin: Duration) {
        self.spin = spin;
    }

    /// Hands every message waiting on any port to `each(index, bytes)`, oldest first per port;
    /// returns how many there were. Never blocks.
    pub fn drain(&self, each: &mut impl FnMut(usize, &[u8])) -> Result<usize, FrameError> {
        let mut count = 0;
        for (index, subscriber) in self.subscribers.iter().enumerate() {
            loop {
                match subscriber.receive() {
                    Ok(Some(sample)) => {
                        count += 1;
                        each(index, sample.payload());
                    }
                    Ok(None) => break,
                    Err(e) => {
                        return Err(FrameError::Receive {
                            service: self.event.clone(),
                            detail: format!("{e:?}"),
                        });
                    }
                }
            }
        }
        Ok(count)
    }

    /// Waits until a message arrives or `timeout` passes, then drains (see
    /// [`ShmInbox::drain`]); `Ok(0)` on timeout. Polls for the first 100 µs (yielding between
    /// checks; see [`ShmInbox::set_spin`]), then sleeps on the inbox event, at most 20 ms at a
    /// time, polling again after each wake-up.
    pub fn receive_timeout(
        &self,
        timeout: Duration,
        each: &mut impl FnMut(usize, &[u8]),
    ) -> Result<usize, FrameError> {
        let found = poll_then_wait(
            self.spin,
            timeout,
            self.listener.as_ref(),
            &self.event,
            || Ok(Some(self.drain(each)?).filter(|&n| n > 0)),
        )?;
        Ok(found.unwrap_or(0))
    }
}
