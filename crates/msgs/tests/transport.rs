//! Publishing and receiving through liblcm: in one process over `memq://`, and between two
//! processes over UDP multicast on a test-specific port.

mod support;

use std::cell::RefCell;
use std::process::{Command, Stdio};
use std::rc::Rc;
use std::time::{Duration, Instant};

use dcm_msgs::*;

fn collector<M: 'static>() -> (Rc<RefCell<Vec<M>>>, impl FnMut(M) + 'static) {
    let store: Rc<RefCell<Vec<M>>> = Rc::default();
    let sink = Rc::clone(&store);
    (store, move |m| sink.borrow_mut().push(m))
}

#[test]
fn memq_delivers_typed_messages_in_order() {
    let mut lcm = Transport::open("memq://").expect("memq opens");
    let (states, on_state) = collector::<ObjectState>();
    let (stops, on_stop) = collector::<HilStop>();
    lcm.subscribe(OBJECT_STATE, on_state).expect("subscribes");
    lcm.subscribe(HIL_STOP, on_stop).expect("subscribes");

    let mut first = support::sample_object_state();
    lcm.publish(OBJECT_STATE, &first).expect("publishes");
    first.utime += 1;
    lcm.publish(OBJECT_STATE, &first).expect("publishes");
    lcm.publish(HIL_STOP, &support::sample_hil_stop())
        .expect("publishes");

    let done = lcm
        .handle_until(Duration::from_secs(2), || {
            states.borrow().len() == 2 && stops.borrow().len() == 1
        })
        .expect("handles");
    assert!(done, "all three messages arrive");
    let got = states.borrow();
    assert_eq!(got[0], support::sample_object_state());
    assert_eq!(got[1].utime, support::sample_object_state().utime + 1);
    assert_eq!(stops.borrow()[0], support::sample_hil_stop());
}

#[test]
fn handle_timeout_times_out_and_unsubscribe_stops_delivery() {
    let mut lcm = Transport::open("memq://").expect("memq opens");
    let (got, on_msg) = collector::<PartnerWrench>();
    let id = lcm.subscribe(PARTNER_WRENCH, on_msg).expect("subscribes");

    let t0 = Instant::now();
    let dispatched = lcm
        .handle_timeout(Duration::from_millis(50))
        .expect("handles");
    let waited = t0.elapsed();
    assert!(!dispatched, "nothing was published");
    assert!(waited >= Duration::from_millis(45), "waited {waited:?}");
    assert!(waited < Duration::from_secs(1), "waited {waited:?}");

    lcm.unsubscribe(id).expect("unsubscribes");
    lcm.publish(PARTNER_WRENCH, &support::sample_partner_wrench())
        .expect("publishes");
    // memq queues the message even without subscribers; nothing may reach the old handler.
    let _ = lcm.handle_timeout(Duration::from_millis(50));
    assert!(got.borrow().is_empty());
    assert!(matches!(
        lcm.unsubscribe(id),
        Err(TransportError::UnknownSubscription(_))
    ));
}

#[test]
fn a_message_of_another_type_is_reported_not_dropped() {
    let mut lcm = Transport::open("memq://").expect("memq opens");
    let (got, on_msg) = collector::<RobotState>();
    lcm.subscribe("MIXED", on_msg).expect("subscribes");
    lcm.publish("MIXED", &support::sample_hil_stop())
        .expect("publishes");
    match lcm.handle_timeout(Duration::from_secs(2)) {
        Err(TransportError::Decode {
            channel,
            source: DecodeError::Fingerprint { found, .. },
        }) => {
            assert_eq!(channel, "MIXED");
            assert_eq!(found, HilStop::FINGERPRINT);
        }
        other => panic!("expected a decode error, got {other:?}"),
    }
    assert!(got.borrow().is_empty());
}

#[test]
fn a_raw_subscription_hears_every_matching_channel_undecoded() {
    let mut lcm = Transport::open("memq://").expect("memq opens");
    // Channel, bytes and receive time of each message.
    type Heard = Vec<(String, Vec<u8>, i64)>;
    let heard: Rc<RefCell<Heard>> = Rc::default();
    let sink = Rc::clone(&heard);
    lcm.subscribe_raw(".*", move |m: Received<'_>| {
        sink.borrow_mut()
            .push((m.channel.to_owned(), m.data.to_vec(), m.recv_utime))
    })
    .expect("subscribes");
    lcm.publish(HIL_STOP, &support::sample_hil_stop())
        .expect("publishes");
    lcm.publish_bytes("ANY_CHANNEL", &[1, 2, 3])
        .expect("publishes");
    let done = lcm
        .handle_until(Duration::from_secs(2), || heard.borrow().len() == 2)
        .expect("no decode error on raw bytes");
    assert!(done, "both messages arrive");
    let heard = heard.borrow();
    assert_eq!(heard[0].0, "HIL_STOP");
    assert_eq!(heard[0].1, encode(&support::sample_hil_stop()).unwrap());
    assert_eq!(
        (heard[1].0.as_str(), heard[1].1.as_slice()),
        ("ANY_CHANNEL", &[1u8, 2, 3][..])
    );
    // Received now, by the wall clock.
    let now_us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_micros() as i64;
    for (_, _, t) in heard.iter() {
        assert!((now_us - t).abs() < 10_000_000, "{t} vs {now_us}");
    }
}

#[test]
fn a_subscription_keeps_as_many_undispatched_messages_as_its_queue_capacity() {
    // liblcm's udpm applies the capacity (its memq does not).
    let heard = |capacity: Option<u32>| {
        let url = "udpm://239.255.76.67:7673?ttl=0";
        let mut lcm = Transport::open(url).expect("udpm opens (is there a multicast route?)");
        let count = Rc::new(RefCell::new(0_usize));
        let sink = Rc::clone(&count);
        let id = lcm
            .subscribe_raw("OBJECT_STATE|HIL_STOP", move |_| *sink.borrow_mut() += 1)
            .expect("subscribes");
        if let Some(capacity) = capacity {
            lcm.set_queue_capacity(id, capacity)
                .expect("sets the capacity");
        }
        // 200 messages on two channels before the first is dispatched, in bursts of 20 that
        // the kernel's socket buffer holds until liblcm's thread takes them.
        for k in 0..100 {
            if k % 10 == 9 {
                std::thread::sleep(Duration::from_millis(5));
            }
            let mut state = support::sample_object_state();
            state.utime += k;
            lcm.publish(OBJECT_STATE, &state).expect("publishes");
            lcm.publish(HIL_STOP, &support::sample_hil_stop())
                .expect("publishes");
        }
        // liblcm's receive thread queues what it can before anything is dispatched.
        std::thread::sleep(Duration::from_millis(300));
        while lcm
            .handle_timeout(Duration::from_millis(50))
            .expect("handles")
        {}
        count.take()
    };
    // liblcm's default of 30 (it keeps one more) drops most of them; 500 keeps all.
    let default = heard(None);
    assert!((30..=31).contains(&default), "{default} heard");
    assert_eq!(heard(Some(500)), 200);
    let mut lcm = Transport::open("memq://").expect("memq opens");
    let id = lcm.subscribe_raw(".*", |_| {}).expect("subscribes");
    lcm.unsubscribe(id).expect("unsubscribes");
    assert!(matches!(
        lcm.set_queue_capacity(id, 10),
        Err(TransportError::UnknownSubscription(_))
    ));
}

#[test]
fn a_panicking_handler_panics_in_the_caller() {
    let mut lcm = Transport::open("memq://").expect("memq opens");
    lcm.subscribe(HIL_STOP, |_: HilStop| panic!("handler says no"))
        .expect("subscribes");
    lcm.publish(HIL_STOP, &support::sample_hil_stop())
        .expect("publishes");
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        lcm.handle_timeout(Duration::from_secs(2))
    }));
    let payload = r.expect_err("the handler's panic is resumed");
    assert_eq!(payload.downcast_ref::<&str>(), Some(&"handler says no"));
}

#[test]
fn bad_urls_and_channel_names_are_errors() {
    assert!(matches!(
        Transport::open("nosuchprovider://x"),
        Err(TransportError::Open { .. })
    ));
    assert!(matches!(
        Transport::open("memq://\0"),
        Err(TransportError::Nul { .. })
    ));
    let lcm = Transport::open("memq://").expect("memq opens");
    assert!(matches!(
        lcm.publish("A\0B", &support::sample_hil_stop()),
        Err(TransportError::Nul { .. })
    ));
    let mut bad = support::sample_robot_command();
    bad.num_joints = 5;
    assert!(matches!(
        lcm.publish(ROBOT_COMMAND, &bad),
        Err(TransportError::Encode(_))
    ));
}

/// The child echoes one robot_state_t from PING to PONG. The parent publishes PING every 50 ms
/// (the child may not have subscribed yet) until the echo arrives, all within a bounded time.
#[test]
fn udpm_between_two_processes() {
    let url = "udpm://239.255.76.67:7671?ttl=0";
    let (ping, pong) = ("DCM_MSGS_TEST_PING", "DCM_MSGS_TEST_PONG");
    let mut lcm = Transport::open(url).expect("udpm opens (is there a multicast route?)");
    let (got, on_msg) = collector::<RobotState>();
    lcm.subscribe(pong, on_msg).expect("subscribes");

    let mut child = Command::new(env!("CARGO_BIN_EXE_dcm-msgs-echo"))
        .args([url, ping, pong, "8000"])
        .stdin(Stdio::null())
        .spawn()
        .expect("echo child starts");

    let sent = support::sample_robot_state();
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut echoed = false;
    while Instant::now() < deadline && !echoed {
        lcm.publish(ping, &sent).expect("publishes");
        echoed = lcm
            .handle_until(Duration::from_millis(50), || !got.borrow().is_empty())
            .expect("handles");
    }
    let status = loop {
        if let Some(status) = child.try_wait().expect("child status") {
            break Some(status);
        }
        if Instant::now() >= deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(echoed, "no echo within 10 s");
    let status = status.expect("child exits within the time-out");
    assert!(status.success(), "child exit status {status}");
    assert_eq!(got.borrow()[0], sent);
}
