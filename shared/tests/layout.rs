//! The wire layout is a contract between separately built processes: pin it.

use std::mem::{align_of, offset_of, size_of};
use toast_shared::*;

#[test]
fn problem_msg_layout() {
    assert_eq!((size_of::<ProblemMsg>(), align_of::<ProblemMsg>()), (184, 8));
    assert_eq!(offset_of!(ProblemMsg, seq), 0);
    assert_eq!(offset_of!(ProblemMsg, sent_ns), 8);
    assert_eq!(offset_of!(ProblemMsg, problem), 16);
    assert_eq!(offset_of!(ProblemMsg, n_theta), 20);
    assert_eq!(offset_of!(ProblemMsg, mpc_step), 24);
    assert_eq!(offset_of!(ProblemMsg, scenario), 28);
    assert_eq!(offset_of!(ProblemMsg, theta), 32);
}

#[test]
fn warm_start_msg_layout() {
    assert_eq!((size_of::<WarmStartMsg>(), align_of::<WarmStartMsg>()), (13_408, 8));
    assert_eq!(offset_of!(WarmStartMsg, seq), 0);
    assert_eq!(offset_of!(WarmStartMsg, compute_ns), 32);
    assert_eq!(offset_of!(WarmStartMsg, problem), 40);
    assert_eq!(offset_of!(WarmStartMsg, n_g), 52);
    assert_eq!(offset_of!(WarmStartMsg, source), 56);
    assert_eq!(offset_of!(WarmStartMsg, predictor), 64);
    assert_eq!(offset_of!(WarmStartMsg, theta), 128);
    assert_eq!(offset_of!(WarmStartMsg, w), 280);
    assert_eq!(offset_of!(WarmStartMsg, lambda), 280 + 8 * MAX_W);
    assert_eq!(offset_of!(WarmStartMsg, nu), 280 + 8 * (MAX_W + MAX_G));
}

#[test]
fn trajectory_msg_layout() {
    assert_eq!((size_of::<TrajectoryMsg>(), align_of::<TrajectoryMsg>()), (13_304, 8));
    assert_eq!(offset_of!(TrajectoryMsg, seq), 0);
    assert_eq!(offset_of!(TrajectoryMsg, ipopt_ns), 56);
    assert_eq!(offset_of!(TrajectoryMsg, cost), 72);
    assert_eq!(offset_of!(TrajectoryMsg, status), 80);
    assert_eq!(offset_of!(TrajectoryMsg, warm), 100);
    assert_eq!(offset_of!(TrajectoryMsg, predictor), 112);
    assert_eq!(offset_of!(TrajectoryMsg, w), 176);
    assert_eq!(offset_of!(TrajectoryMsg, lambda), 176 + 8 * MAX_W);
    assert_eq!(offset_of!(TrajectoryMsg, nu), 176 + 8 * (MAX_W + MAX_G));
}

#[test]
fn maxima_fit_both_problems() {
    // rover: 19 parameters, 61 x 6 states + 60 x 2 controls, 669 rows; pdg: 7, 21 x 7 + 20 x 3.
    assert!(MAX_THETA >= 19 && MAX_W >= 61 * 6 + 60 * 2 && MAX_G >= 669);
    assert!(MAX_W >= 21 * 7 + 20 * 3);
}
