//! Checks of received messages, names, and an in-process round trip over iceoryx2.

use std::time::Duration;
use toast_shared::ipc::{Receiver, Sender, Wait, node};
use toast_shared::msg::{Malformed, Owned, ProblemRef, TrajectoryRef};
use toast_shared::*;

fn dims() -> Dims {
    Dims::new("pdg", [], 7, 207, 150)
}

fn problem(d: &Dims) -> Owned<ProblemHeader> {
    let mut p: Owned<ProblemHeader> = Owned::default();
    let v = p.view_mut(d);
    (v.header.run, v.header.seq) = (0xabc, 5);
    v.theta.copy_from_slice(&[1.0, 2.0, 1500.0, 0.0, 0.0, -50.0, 4000.0]);
    p
}

fn answer(p: &ProblemRef<'_>, d: &Dims) -> Owned<WarmStartHeader> {
    let mut w: Owned<WarmStartHeader> = Owned::default();
    let v = w.view_mut(d);
    (v.header.run, v.header.seq) = (p.header.run, p.header.seq);
    v.header.source = WarmSource::Shift as u32;
    v.theta.copy_from_slice(p.theta);
    w
}

#[test]
fn malformed_messages_are_refused_with_the_reason() {
    let d = dims();
    let p = problem(&d);
    let pv = p.view(&d).unwrap();
    let mut bad = p.clone();
    bad.header.n_theta = 1_000_000;
    assert!(matches!(bad.view(&d), Err(Malformed::Length { field: "n_theta", .. })));
    let mut bad = p.clone();
    bad.numbers.push(0.0);
    assert!(matches!(bad.view(&d), Err(Malformed::Length { field: "numbers", .. })));
    let mut bad = p.clone();
    bad.numbers[3] = f64::NAN;
    assert_eq!(bad.view(&d).unwrap_err(), Malformed::NotFinite { field: "theta", index: 3 });
    // Another problem (other settings, other sizes) has another fingerprint.
    let rover = Dims::new("rover", [("r_dist", 0.075)], 19, 486, 669);
    assert_ne!(rover.problem, Dims::new("rover", [("r_dist", 0.1)], 19, 486, 669).problem);
    assert!(matches!(p.view(&rover), Err(Malformed::Problem { .. })));

    assert!(answer(&pv, &d).view(&pv, &d).is_ok());
    let mut w = answer(&pv, &d);
    w.header.seq = 4;
    assert_eq!(w.view(&pv, &d).unwrap_err(), Malformed::Sequence { got: 4, expected: 5 });
    let mut w = answer(&pv, &d);
    w.header.run = 7;
    assert!(matches!(w.view(&pv, &d), Err(Malformed::Run { got: 7, expected: 0xabc })));
    let mut w = answer(&pv, &d);
    w.view_mut(&d).lambda[149] = f64::INFINITY;
    assert_eq!(w.view(&pv, &d).unwrap_err(), Malformed::NotFinite { field: "lambda", index: 149 });
    let mut w = answer(&pv, &d);
    w.view_mut(&d).theta[6] = 4000.5;
    assert_eq!(w.view(&pv, &d).unwrap_err(), Malformed::Theta(6));
    let mut w = answer(&pv, &d);
    w.header.source = 77;
    assert_eq!(w.view(&pv, &d).unwrap_err(), Malformed::Code { field: "source", code: 77 });
    let mut w = answer(&pv, &d);
    w.header.n_w = 486;
    assert!(matches!(w.view(&pv, &d), Err(Malformed::Length { field: "n_w", got: 486, expected: 207 })));
    let mut w = answer(&pv, &d);
    w.numbers.truncate(100);
    assert!(matches!(w.view(&pv, &d), Err(Malformed::Length { field: "numbers", .. })));

    let mut t: Owned<TrajectoryHeader> = Owned::default();
    t.view_mut(&d);
    assert_eq!(t.view(&d).unwrap_err(), Malformed::Code { field: "warm", code: 0 });
    t.header.warm = WarmUsed::FallbackLate as u32;
    assert!(t.view(&d).is_ok());
    assert!(TrajectoryRef::new(&t.header, &t.numbers[1..], &d).is_err());
    // The point's kind is a known code, its violation at least 0 (infinite: no point).
    t.header.point = PointKind::FeasibleIterate as u32;
    assert!(t.view(&d).is_ok());
    t.header.point = 2;
    assert_eq!(t.view(&d).unwrap_err(), Malformed::Code { field: "point", code: 2 });
    t.header.point = PointKind::Final as u32;
    for ok in [0.0, 1e-9, f64::INFINITY] {
        t.header.violation = ok;
        assert!(t.view(&d).is_ok(), "{ok}");
    }
    for bad in [f64::NAN, -1e-12, f64::NEG_INFINITY] {
        t.header.violation = bad;
        let e = t.view(&d).unwrap_err();
        assert!(matches!(e, Malformed::Range { field: "violation", .. }), "{bad}: {e}");
        assert!(!e.to_string().contains('\n'));
    }
    t.header.violation = 0.0;
    // So is the slack of the soft blocks (0 for a hard solve).
    for ok in [0.0, 5.6e-3, f64::INFINITY] {
        t.header.slack = ok;
        assert!(t.view(&d).is_ok(), "{ok}");
    }
    for bad in [f64::NAN, -1e-12, f64::NEG_INFINITY] {
        t.header.slack = bad;
        let e = t.view(&d).unwrap_err();
        assert!(matches!(e, Malformed::Range { field: "slack", .. }), "{bad}: {e}");
    }
}

#[test]
fn names_round_trip_and_garbage_reads_safely() {
    let mut field = [0u8; NAME_LEN];
    write_name(&mut field, "rover-lstm-lagrangian-mse");
    assert_eq!(read_name(&field), "rover-lstm-lagrangian-mse");
    write_name(&mut field, &"é".repeat(40)); // 80 bytes: cut at a character boundary
    assert_eq!(read_name(&field), "é".repeat(32));
    field = [0xff; NAME_LEN];
    assert_eq!(read_name(&field), "?");
    assert!(Services::new("bad name").is_err() && Services::new("").is_err());
}

#[test]
fn a_message_written_in_place_arrives_whole_at_the_problem_s_size() {
    let prefix = format!("toast-test-{}", std::process::id());
    let services = Services::new(&prefix).unwrap();
    let node = node("shared-test").unwrap();
    // Sizes no fixed maximum would hold: a 1000-node problem.
    let d = Dims::new("big", [], 8, 9_000, 7_000);
    let rx = Receiver::<WarmStartHeader>::open(&node, &services.warm_start, Wait::Block).unwrap();
    let tx = Sender::<WarmStartHeader>::open(&node, &services.warm_start, d.warm_len()).unwrap();
    assert!(rx.receive_within(Duration::from_millis(20)).unwrap().is_none(), "nothing sent yet");
    tx.send(|h, numbers| {
        let m = msg::WarmStartMut::new(h, numbers, &d);
        m.header.seq = 5;
        m.w[8_999] = 42.0;
        m.nu[8_999] = -1.0;
        write_name(&mut m.header.predictor, "shift");
    })
    .unwrap();
    let got = rx.receive_within(Duration::from_secs(5)).unwrap().expect("sent");
    assert_eq!(got.payload().len(), d.warm_len());
    let (h, n) = (got.user_header(), got.payload());
    assert_eq!((h.seq, h.n_w, h.problem), (5, 9_000, d.problem));
    assert_eq!((n[8 + 8_999], n[d.warm_len() - 1], n[8 + 9_000]), (42.0, -1.0, 0.0));
    assert_eq!(read_name(&h.predictor), "shift");
    // A second sample reuses shared memory that held the first: it must be zeroed again.
    drop(got);
    tx.send(|h, _| h.seq = 6).unwrap();
    let got = rx.receive_within(Duration::from_secs(5)).unwrap().expect("sent");
    let n = got.payload();
    assert_eq!((got.user_header().seq, n[8 + 8_999], n[d.warm_len() - 1]), (6, 0.0, 0.0));
    assert_eq!(read_name(&got.user_header().predictor), "");
}

/// Every way of waiting takes a message sent before the wait, during it (from another
/// thread) and, for the bounded spin, after its spin, when it has blocked; and gives
/// `None` at the timeout.
#[test]
fn every_wait_takes_messages_sent_before_during_and_after_its_spin() {
    let prefix = format!("toast-test-wait-{}", std::process::id());
    let services = Services::new(&prefix).unwrap();
    let node = node("shared-test-wait").unwrap();
    let d = dims();
    let tx = Sender::<WarmStartHeader>::open(&node, &services.warm_start, d.warm_len()).unwrap();
    let send = |seq: u64| tx.send(|h, _| h.seq = seq).unwrap();
    for wait in [Wait::Block, Wait::Spin, Wait::SpinThenBlock(Duration::from_micros(200))] {
        let rx = Receiver::<WarmStartHeader>::open(&node, &services.warm_start, wait).unwrap();
        assert!(rx.receive_within(Duration::from_millis(5)).unwrap().is_none(), "{wait:?}: nothing sent yet");
        send(1);
        assert_eq!(rx.receive_within(Duration::from_secs(5)).unwrap().expect("sent").user_header().seq, 1);
        // Sent during the wait: at once (within a spin), then 20 ms later (after it).
        for (seq, after) in [(2, Duration::ZERO), (3, Duration::from_millis(20))] {
            std::thread::scope(|s| {
                s.spawn(|| {
                    std::thread::sleep(after);
                    send(seq);
                });
                let got = rx.receive_within(Duration::from_secs(5)).unwrap().expect("sent during the wait");
                assert_eq!(got.user_header().seq, seq, "{wait:?}");
            });
        }
    }
}
