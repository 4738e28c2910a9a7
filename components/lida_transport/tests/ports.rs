//! Bus messages over iceoryx2 shared memory, with real iceoryx2 services: order per port,
//! messages larger than the initial slot, a sleeping inbox fed from another thread, a polling reader
//! beside the consumer, and nothing left once every side is dropped.

use iceoryx2::config::Config;
use iceoryx2::prelude::{MessagingPattern, ServiceName, ipc_threadsafe};
use iceoryx2::service::Service;
use lida_transport::ports::{INITIAL_SLOT, ShmInbox, ShmPublisher, inbox_event, port_service};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

fn run_id(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "ports-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

fn exists(name: &str, pattern: MessagingPattern) -> bool {
    let name = ServiceName::new(name).unwrap();
    ipc_threadsafe::Service::does_exist(&name, &Config::default(), pattern).unwrap()
}

/// Receives until `n` messages came (or 5 s passed): (input index, bytes).
fn collect(inbox: &ShmInbox, n: usize) -> Vec<(usize, Vec<u8>)> {
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    while got.len() < n && Instant::now() < deadline {
        inbox
            .receive_timeout(Duration::from_millis(100), &mut |i, b| {
                got.push((i, b.to_vec()))
            })
            .unwrap();
    }
    got
}

#[test]
fn two_ports_deliver_in_order_to_the_consumer_and_a_polling_reader() {
    let run = run_id("order");
    let inbox = ShmInbox::open(&run, "sms", &[("pam", "percept"), ("csm", "situation")]).unwrap();
    let reader = ShmInbox::open_polling(&run, &[("pam", "percept")]).unwrap();
    let percept = ShmPublisher::create(&run, "pam", "percept", &["sms"]).unwrap();
    let situation = ShmPublisher::create(&run, "csm", "situation", &["sms"]).unwrap();
    let big = vec![b'x'; 10 * INITIAL_SLOT + 3];
    for i in 0..20u8 {
        percept.publish(&[i]).unwrap();
        situation.publish(&[100 + i]).unwrap();
    }
    situation.publish(&big).unwrap();
    let got = collect(&inbox, 41);
    let on = |port: usize| -> Vec<Vec<u8>> {
        got.iter()
            .filter(|(i, _)| *i == port)
            .map(|(_, b)| b.clone())
            .collect()
    };
    let expected: Vec<Vec<u8>> = (0..20u8).map(|i| vec![i]).collect();
    assert_eq!(on(0), expected, "port 0 in order");
    let mut expected: Vec<Vec<u8>> = (0..20u8).map(|i| vec![100 + i]).collect();
    expected.push(big);
    assert_eq!(on(1), expected, "port 1 in order, the large message whole");
    // The polling reader got its own copy of every message on its port.
    let mut polled = Vec::new();
    reader
        .drain(&mut |i, b| polled.push((i, b.to_vec())))
        .unwrap();
    assert_eq!(polled.len(), 20);
    assert!(polled.iter().all(|(i, _)| *i == 0));
}

#[test]
fn a_sleeping_inbox_receives_a_message_from_another_thread() {
    let run = run_id("wake");
    let inbox = ShmInbox::open(&run, "environment", &[("sms", "output")]).unwrap();
    let sender = {
        let run = run.clone();
        std::thread::spawn(move || {
            let publisher = ShmPublisher::create(&run, "sms", "output", &["environment"]).unwrap();
            // Long enough for the receiver to be asleep on the event, not polling.
            std::thread::sleep(Duration::from_millis(200));
            publisher.publish(b"{\"step\":1}").unwrap();
            std::thread::sleep(Duration::from_millis(200));
        })
    };
    let mut got = Vec::new();
    let t = Instant::now();
    let n = inbox
        .receive_timeout(Duration::from_secs(10), &mut |_, b| got.push(b.to_vec()))
        .unwrap();
    assert_eq!(n, 1, "returned with the message");
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "returned before its timeout"
    );
    assert_eq!(got, vec![b"{\"step\":1}".to_vec()]);
    // Nothing more: a timeout reports zero.
    assert_eq!(
        inbox
            .receive_timeout(Duration::from_millis(30), &mut |_, _| {})
            .unwrap(),
        0
    );
    sender.join().unwrap();
}

#[test]
fn nothing_of_a_run_is_left_once_both_sides_are_dropped() {
    let run = run_id("leftovers");
    let port = port_service(&run, "pam", "percept");
    let inbox_name = inbox_event(&run, "csm");
    {
        let inbox = ShmInbox::open(&run, "csm", &[("pam", "percept")]).unwrap();
        let publisher = ShmPublisher::create(&run, "pam", "percept", &["csm"]).unwrap();
        publisher.publish(b"{}").unwrap();
        assert_eq!(collect(&inbox, 1).len(), 1);
        assert!(exists(&port, MessagingPattern::PublishSubscribe));
        assert!(exists(&inbox_name, MessagingPattern::Event));
        drop(inbox);
        drop(publisher);
    }
    assert!(
        !exists(&port, MessagingPattern::PublishSubscribe),
        "{port} left"
    );
    assert!(
        !exists(&inbox_name, MessagingPattern::Event),
        "{inbox_name} left"
    );
}

#[test]
fn bad_run_ids_are_refused_with_a_reason() {
    let err = ShmPublisher::create("a/b", "pam", "percept", &[]).unwrap_err();
    assert!(err.to_string().contains("invalid run id"), "{err}");
    let err = ShmInbox::open("", "pam", &[]).unwrap_err();
    assert!(err.to_string().contains("empty"), "{err}");
    // The same rule as Zenoh keys: a wildcard or `@` cannot name a run here either.
    for bad in ["run*", "run#1", "@run"] {
        let err = ShmPublisher::create(bad, "pam", "percept", &[]).unwrap_err();
        assert!(lida_transport::keys::check_run_id(bad).is_err());
        assert!(
            err.to_string().contains(&format!("invalid run id {bad:?}")),
            "{err}"
        );
        assert!(ShmInbox::open_polling(bad, &[("pam", "percept")]).is_err());
    }
    assert!(ShmInbox::open_polling("run-ok.1", &[]).is_ok());
}
