//! Checks of received messages, names, and an in-process round trip over iceoryx2.

use bytemuck::Zeroable;
use std::time::Duration;
use toast_shared::ipc::{Receiver, Sender, node};
use toast_shared::msg::{Dims, Malformed};
use toast_shared::*;

const DIMS: Dims = Dims { problem: problem_id::PDG, n_theta: 7, n_w: 207, n_g: 150 };

fn problem() -> ProblemMsg {
    let mut p = ProblemMsg::zeroed();
    p.seq = 5;
    p.problem = problem_id::PDG;
    p.n_theta = 7;
    p.theta[..7].copy_from_slice(&[1.0, 2.0, 1500.0, 0.0, 0.0, -50.0, 4000.0]);
    p
}

fn answer(p: &ProblemMsg) -> Box<WarmStartMsg> {
    let mut w: Box<WarmStartMsg> = bytemuck::zeroed_box();
    w.seq = p.seq;
    w.problem = p.problem;
    (w.n_theta, w.n_w, w.n_g) = (7, 207, 150);
    w.source = WarmSource::Shift as u32;
    w.theta = p.theta;
    w
}

#[test]
fn malformed_messages_are_refused_with_the_reason() {
    let p = problem();
    assert_eq!(p.check(&DIMS), Ok(()));
    let mut bad = p;
    bad.n_theta = 1_000_000;
    assert!(matches!(bad.check(&DIMS), Err(Malformed::Length { field: "n_theta", .. })));
    assert!(bad.theta().is_empty(), "an out-of-range length reads as no theta, not a panic");
    bad = p;
    bad.theta[3] = f64::NAN;
    assert_eq!(bad.check(&DIMS), Err(Malformed::NotFinite { field: "theta", index: 3 }));

    assert_eq!(answer(&p).check(&p, &DIMS), Ok(()));
    let mut w = answer(&p);
    w.seq = 4;
    assert_eq!(w.check(&p, &DIMS), Err(Malformed::Sequence { got: 4, expected: 5 }));
    let mut w = answer(&p);
    w.lambda[149] = f64::INFINITY;
    assert_eq!(w.check(&p, &DIMS), Err(Malformed::NotFinite { field: "lambda", index: 149 }));
    let mut w = answer(&p);
    w.lambda[150] = f64::NAN; // past n_g: not part of the message
    assert_eq!(w.check(&p, &DIMS), Ok(()));
    let mut w = answer(&p);
    w.theta[6] = 4000.5;
    assert_eq!(w.check(&p, &DIMS), Err(Malformed::Theta(6)));
    let mut w = answer(&p);
    w.source = 77;
    assert_eq!(w.check(&p, &DIMS), Err(Malformed::Code { field: "source", code: 77 }));
    let mut w = answer(&p);
    w.n_w = 486;
    assert!(matches!(w.check(&p, &DIMS), Err(Malformed::Length { field: "n_w", got: 486, expected: 207 })));

    let mut t: Box<TrajectoryMsg> = bytemuck::zeroed_box();
    (t.problem, t.n_w, t.n_g) = (problem_id::PDG, 207, 150);
    assert_eq!(t.check(&DIMS), Err(Malformed::Code { field: "warm", code: 0 }));
    t.warm = WarmUsed::FallbackLate as u32;
    assert_eq!(t.check(&DIMS), Ok(()));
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
fn a_message_written_in_place_arrives_whole() {
    let prefix = format!("toast-test-{}", std::process::id());
    let services = Services::new(&prefix).unwrap();
    let node = node("shared-test").unwrap();
    let rx = Receiver::<WarmStartMsg>::open(&node, &services.warm_start, false).unwrap();
    let tx = Sender::<WarmStartMsg>::open(&node, &services.warm_start).unwrap();
    assert!(rx.receive_within(Duration::from_millis(20)).unwrap().is_none(), "nothing sent yet");
    let p = problem();
    tx.send(|m| {
        m.seq = p.seq;
        m.w[206] = 42.0;
        m.nu[485] = -1.0;
        write_name(&mut m.predictor, "shift");
    })
    .unwrap();
    let got = rx.receive_within(Duration::from_secs(5)).unwrap().expect("sent");
    assert_eq!((got.seq, got.w[206], got.nu[485], got.lambda[0]), (5, 42.0, -1.0, 0.0));
    assert_eq!(read_name(&got.predictor), "shift");
    // A second sample reuses shared memory that held the first: it must be zeroed again.
    drop(got);
    tx.send(|m| m.seq = 6).unwrap();
    let got = rx.receive_within(Duration::from_secs(5)).unwrap().expect("sent");
    assert_eq!((got.seq, got.w[206], got.nu[485]), (6, 0.0, 0.0));
}
