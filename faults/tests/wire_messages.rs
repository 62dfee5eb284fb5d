//! Property tests of the wire: malformed problems, warm starts and trajectories (any
//! header field set to any value, the numbers cut, grown or made NaN, infinite or huge,
//! headers of random bytes) are refused by the checks every reader runs
//! ([`ProblemRef::new`], [`WarmStartRef::new`], [`TrajectoryRef::new`]) with a one-line
//! reason, never a panic, and nothing that breaks a check is accepted. The predictor's
//! algorithm ([`WarmStarter`], shift and select) is then fed what passes: it answers or
//! refuses, never panics, and what it sends passes the solver's check.
//!
//! Cases per property: `PROPTEST_CASES`, default 4,000 (2,000 for the predictor's), of a
//! fixed seed unless `PROPTEST_RNG_SEED` says otherwise; failures are kept in
//! `tests/regressions/wire_messages.txt` and replayed first (`common`). The cases found
//! so far (by the properties, or by reading the code) are also plain tests at the end.

mod common;

use proptest::prelude::*;
use std::sync::OnceLock;
use toast_planner::{Ocp, ProblemSettings, Rover, Sampler};
use toast_predictor::infer::Predictor;
use toast_predictor::serving::{Source, WarmStarter};
use toast_shared::msg::{Dims, Owned, ProblemRef, TrajectoryRef, WarmStartRef};
use toast_shared::{PointKind, ProblemHeader, TrajectoryHeader, WarmSource, WarmStartHeader, WarmUsed};

fn cases(default: u32) -> ProptestConfig {
    common::config(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/regressions/wire_messages.txt"), default)
}

fn settings() -> ProblemSettings {
    ProblemSettings::new()
}

fn dims() -> Dims {
    static DIMS: OnceLock<Dims> = OnceLock::new();
    *DIMS.get_or_init(|| {
        let s = WarmStarter::new(Rover::default(), &settings(), Source::Cold, "cold").expect("the rover's starter");
        *s.dims()
    })
}

/// One damage to a message: a header word set to a value, or the numbers changed.
#[derive(Debug, Clone)]
enum Damage {
    /// Header byte offset `at` (rounded to the word) set to `value` (its low bytes for a
    /// narrower field).
    Word { at: usize, value: u64 },
    /// The numbers cut to `len` (mod their length + 1) or grown by `len % 8`.
    Len { grow: bool, len: usize },
    /// Number `at` (mod the length) set to `value`.
    Number { at: usize, value: f64 },
    /// The whole header replaced by these bytes (repeated to its size).
    Bytes(Vec<u8>),
}

fn nasty_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-f64::MAX),
        Just(1e300),
        Just(f64::MIN_POSITIVE),
        Just(-0.0),
        any::<f64>(),
        -1e6..1e6f64,
    ]
}

fn nasty_u64() -> impl Strategy<Value = u64> {
    prop_oneof![
        Just(0u64),
        Just(1),
        Just(u64::MAX),
        Just(u32::MAX as u64),
        Just(u32::MAX as u64 + 1),
        0..64u64,
        any::<u64>()
    ]
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        4 => (0..512usize, nasty_u64()).prop_map(|(at, value)| Damage::Word { at, value }),
        2 => (any::<bool>(), any::<usize>()).prop_map(|(grow, len)| Damage::Len { grow, len }),
        3 => (any::<usize>(), nasty_f64()).prop_map(|(at, value)| Damage::Number { at, value }),
        1 => proptest::collection::vec(any::<u8>(), 1..64).prop_map(Damage::Bytes),
    ]
}

/// `header` and `numbers` with `damage` applied.
fn apply<H: bytemuck::Pod>(header: &mut H, numbers: &mut Vec<f64>, damage: &Damage) {
    let bytes = bytemuck::bytes_of_mut(header);
    match damage {
        Damage::Word { at, value } => {
            // A u32 field at 4-byte boundaries, a u64 at 8: write 4 bytes at a 4-aligned
            // place, or 8 at an 8-aligned one.
            let at = at % bytes.len();
            let (start, width) = if at % 8 == 0 && at + 8 <= bytes.len() { (at, 8) } else { (at - at % 4, 4) };
            let end = (start + width).min(bytes.len());
            bytes[start..end].copy_from_slice(&value.to_le_bytes()[..end - start]);
        }
        Damage::Len { grow: true, len } => numbers.extend(std::iter::repeat_n(0.5, len % 8 + 1)),
        Damage::Len { grow: false, len } => {
            let n = numbers.len();
            numbers.truncate(len % (n + 1));
        }
        Damage::Number { at, value } => {
            if !numbers.is_empty() {
                let i = at % numbers.len();
                numbers[i] = *value;
            }
        }
        Damage::Bytes(junk) => {
            for (b, j) in bytes.iter_mut().zip(junk.iter().cycle()) {
                *b = *j;
            }
        }
    }
}

/// A refusal's reason: one line, not empty.
fn one_line(e: &impl std::fmt::Display) -> Result<(), TestCaseError> {
    let s = e.to_string();
    prop_assert!(!s.trim().is_empty() && !s.contains('\n'), "reason {s:?}");
    Ok(())
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// A well-formed problem of cycle `seq` with the rover's parameters of sample `seq`.
fn problem(d: &Dims, run: u64, seq: u64, step: u32) -> Owned<ProblemHeader> {
    let theta = Rover::default().sample_theta(&mut Sampler::for_sample(4, seq));
    let mut p: Owned<ProblemHeader> = Owned::default();
    let v = p.view_mut(d);
    (v.header.run, v.header.seq, v.header.mpc_step) = (run, seq, step);
    v.theta.copy_from_slice(&theta[..d.n_theta]);
    p
}

fn warm(d: &Dims, p: &Owned<ProblemHeader>) -> Owned<WarmStartHeader> {
    let mut m: Owned<WarmStartHeader> = Owned::new(bytemuck::Zeroable::zeroed(), 0);
    let v = m.view_mut(d);
    (v.header.run, v.header.seq, v.header.source) = (p.header.run, p.header.seq, WarmSource::Shift as u32);
    v.theta.copy_from_slice(&p.numbers);
    v.w.fill(0.25);
    m
}

fn trajectory(d: &Dims, run: u64, seq: u64) -> Owned<TrajectoryHeader> {
    let mut t: Owned<TrajectoryHeader> = Owned::default();
    let v = t.view_mut(d);
    (v.header.run, v.header.seq, v.header.status) = (run, seq, 0);
    v.header.warm = WarmUsed::Predictor as u32;
    v.w.fill(0.25);
    t
}

proptest! {
    #![proptest_config(cases(4000))]

    #[test]
    fn problems(damages in proptest::collection::vec(damage(), 0..4), seq in 1..1000u64) {
        let d = dims();
        let mut p = problem(&d, 7, seq, 1);
        for x in &damages {
            apply(&mut p.header, &mut p.numbers, x);
        }
        match ProblemRef::new(&p.header, &p.numbers, &d) {
            Ok(v) => {
                prop_assert_eq!(v.header.problem, d.problem);
                prop_assert_eq!(v.header.n_theta as usize, d.n_theta);
                prop_assert_eq!(v.theta.len(), d.n_theta);
                prop_assert!(all_finite(v.theta));
            }
            Err(e) => {
                one_line(&e)?;
                let intact = p.header.problem == d.problem && p.header.n_theta as usize == d.n_theta
                    && p.numbers.len() == d.n_theta && all_finite(&p.numbers);
                prop_assert!(!intact, "an intact problem refused: {e}");
            }
        }
    }

    #[test]
    fn warm_starts(damages in proptest::collection::vec(damage(), 0..4), seq in 1..1000u64) {
        let d = dims();
        let p = problem(&d, 7, seq, 1);
        let pv = p.view(&d).unwrap();
        let mut m = warm(&d, &p);
        for x in &damages {
            apply(&mut m.header, &mut m.numbers, x);
        }
        let h = m.header;
        match WarmStartRef::new(&m.header, &m.numbers, &pv, &d) {
            Ok(v) => {
                prop_assert!((h.run, h.seq, h.problem) == (7, seq, d.problem));
                prop_assert!((h.n_theta as usize, h.n_w as usize, h.n_g as usize) == (d.n_theta, d.n_w, d.n_g));
                prop_assert!(WarmSource::from_code(h.source).is_some());
                prop_assert_eq!(m.numbers.len(), d.warm_len());
                prop_assert!(v.theta.iter().zip(pv.theta).all(|(a, b)| a.to_bits() == b.to_bits()));
                prop_assert!(all_finite(v.w) && all_finite(v.lambda) && all_finite(v.nu));
                prop_assert_eq!((v.w.len(), v.lambda.len(), v.nu.len()), (d.n_w, d.n_g, d.n_w));
            }
            Err(e) => {
                one_line(&e)?;
                let intact = (h.run, h.seq, h.problem) == (7, seq, d.problem)
                    && (h.n_theta as usize, h.n_w as usize, h.n_g as usize) == (d.n_theta, d.n_w, d.n_g)
                    && WarmSource::from_code(h.source).is_some()
                    && m.numbers.len() == d.warm_len()
                    && m.numbers[..d.n_theta].iter().zip(pv.theta).all(|(a, b)| a.to_bits() == b.to_bits())
                    && all_finite(&m.numbers[d.n_theta..]);
                prop_assert!(!intact, "an intact warm start refused: {e}");
            }
        }
    }

    #[test]
    fn trajectories(damages in proptest::collection::vec(damage(), 0..4), seq in 1..1000u64) {
        let d = dims();
        let mut t = trajectory(&d, 7, seq);
        for x in &damages {
            apply(&mut t.header, &mut t.numbers, x);
        }
        let h = t.header;
        match TrajectoryRef::new(&t.header, &t.numbers, &d) {
            Ok(v) => {
                prop_assert_eq!(h.problem, d.problem);
                prop_assert!((h.n_w as usize, h.n_g as usize) == (d.n_w, d.n_g));
                prop_assert!(WarmUsed::from_code(h.warm).is_some());
                prop_assert!(PointKind::from_code(h.point).is_some());
                prop_assert!(h.violation >= 0.0, "violation {}", h.violation);
                prop_assert!(h.slack >= 0.0, "slack {}", h.slack);
                prop_assert!(all_finite(v.w) && all_finite(v.lambda) && all_finite(v.nu));
                prop_assert_eq!((v.w.len(), v.lambda.len(), v.nu.len()), (d.n_w, d.n_g, d.n_w));
            }
            Err(e) => {
                one_line(&e)?;
                let intact = h.problem == d.problem
                    && (h.n_w as usize, h.n_g as usize) == (d.n_w, d.n_g)
                    && WarmUsed::from_code(h.warm).is_some()
                    && PointKind::from_code(h.point).is_some()
                    && h.violation >= 0.0
                    && h.slack >= 0.0
                    && t.numbers.len() == d.trajectory_len()
                    && all_finite(&t.numbers);
                prop_assert!(!intact, "an intact trajectory refused: {e}");
            }
        }
    }
}

/// The predictor's starters: shift, and select over the shipped rover model (network,
/// shift, shift-rollout).
fn starters() -> Vec<WarmStarter<Rover>> {
    let stem = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse");
    let model = Predictor::load(&stem, Rover::default()).expect("the shipped rover model");
    vec![
        WarmStarter::new(Rover::default(), &settings(), Source::Shift, "shift").unwrap(),
        WarmStarter::new(Rover::default(), &settings(), Source::Select(Box::new(model)), "select").unwrap(),
    ]
}

proptest! {
    #![proptest_config(cases(2000))]

    /// A cycle as the predictor sees it: a (damaged) trajectory of the cycle before, of
    /// this run or another, then a (damaged) problem. The starter answers what passes
    /// the problem check or refuses it in one line; an answer passes the solver's check.
    #[test]
    fn the_predictor_on_damaged_cycles(
        plan in proptest::collection::vec(damage(), 0..3),
        cycle in proptest::collection::vec(damage(), 0..3),
        foreign in any::<bool>(),
        seq in 2..1000u64,
        step in 0..3u32,
        scale in prop_oneof![Just(1.0), Just(1e6), Just(1e150), Just(-1e300)],
    ) {
        thread_local! {
            static STARTERS: std::cell::RefCell<Vec<WarmStarter<Rover>>> = std::cell::RefCell::new(starters());
        }
        let d = dims();
        let mut t = trajectory(&d, if foreign { 99 } else { 7 }, seq - 1);
        t.numbers.iter_mut().for_each(|x| *x *= scale);
        for x in &plan {
            apply(&mut t.header, &mut t.numbers, x);
        }
        let mut p = problem(&d, 7, seq, step);
        for x in &cycle {
            apply(&mut p.header, &mut p.numbers, x);
        }
        STARTERS.with(|s| -> Result<(), TestCaseError> {
            for starter in s.borrow_mut().iter_mut() {
                starter.observe(&t.header, &t.numbers);
                let Ok(pv) = ProblemRef::new(&p.header, &p.numbers, &d) else { continue };
                let mut m: Owned<WarmStartHeader> = Owned::new(bytemuck::Zeroable::zeroed(), 0);
                match starter.answer(&pv, m.view_mut(&d)) {
                    Ok(_) => {
                        if let Err(e) = m.view(&pv, &d) {
                            prop_assert!(false, "{} sent a warm start the solver refuses: {e}", starter.name());
                        }
                    }
                    Err(e) => one_line(&e)?,
                }
            }
            Ok(())
        })?;
    }
}

/// The cases found so far (by the properties, or by reading the code), as plain tests.
mod found {
    use super::*;

    /// A converged trajectory of this run numbered `u64::MAX` (any header word can be
    /// any value), then a problem of a later step: the shift's test for the cycle just
    /// before added 1 to the wire's seq (a panic in a debug build). Now no cycle follows
    /// it, and the starter sends a start the solver takes.
    #[test]
    fn a_trajectory_of_the_last_seq_has_no_next_cycle() {
        let d = dims();
        let mut s = WarmStarter::new(Rover::default(), &settings(), Source::Shift, "shift").unwrap();
        let p = problem(&d, 7, 5, 1);
        let mut m: Owned<WarmStartHeader> = Owned::new(bytemuck::Zeroable::zeroed(), 0);
        s.answer(&p.view(&d).unwrap(), m.view_mut(&d)).unwrap();
        let last = trajectory(&d, 7, u64::MAX);
        s.observe(&last.header, &last.numbers);
        for seq in [0, 1, u64::MAX] {
            let p = problem(&d, 7, seq, 1);
            let source = s.answer(&p.view(&d).unwrap(), m.view_mut(&d)).unwrap();
            assert_eq!(source, WarmSource::Cold, "seq {seq}: the shift of another cycle's plan");
            m.view(&p.view(&d).unwrap(), &d).unwrap();
        }
    }

    /// The header's last word set to all ones: a NaN slack (the trajectory property's
    /// oracle knew no slack field when the field was added, and called the refusal of an
    /// intact trajectory a fault). Refused with the field named, in one line.
    #[test]
    fn a_nan_slack_is_refused_by_name() {
        let d = dims();
        let mut t = trajectory(&d, 7, 1);
        assert!(TrajectoryRef::new(&t.header, &t.numbers, &d).is_ok());
        t.header.slack = f64::from_bits(u64::MAX);
        let e = TrajectoryRef::new(&t.header, &t.numbers, &d).unwrap_err();
        assert_eq!(e.to_string().lines().count(), 1);
        assert!(e.to_string().contains("slack"), "{e}");
    }
}
