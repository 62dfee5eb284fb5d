//! The wire layout is a contract between separately built processes: pin it.

use std::mem::{align_of, offset_of, size_of};
use toast_shared::*;

#[test]
fn problem_msg_layout() {
    assert_eq!((size_of::<ProblemMsg>(), align_of::<ProblemMsg>()), (192, 8));
    assert_eq!(offset_of!(ProblemMsg, seq), 0);
    assert_eq!(offset_of!(ProblemMsg, sent_ns), 8);
    assert_eq!(offset_of!(ProblemMsg, deadline_ns), 16);
    assert_eq!(offset_of!(ProblemMsg, problem), 24);
    assert_eq!(offset_of!(ProblemMsg, n_theta), 28);
    assert_eq!(offset_of!(ProblemMsg, mpc_step), 32);
    assert_eq!(offset_of!(ProblemMsg, scenario), 36);
    assert_eq!(offset_of!(ProblemMsg, theta), 40);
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
fn maxima_fit_both_problems_exactly_the_largest() {
    let rover = toast_planner::Nlp::new(toast_planner::Rover::default()).unwrap();
    let pdg = toast_planner::Nlp::new(toast_planner::Pdg::default()).unwrap();
    let most = |f: &dyn Fn(usize) -> usize| f(0).max(f(1));
    let sizes = [(rover.n_theta(), rover.n_w(), rover.n_g()), (pdg.n_theta(), pdg.n_w(), pdg.n_g())];
    assert_eq!(most(&|i| sizes[i].0), MAX_THETA);
    assert_eq!(most(&|i| sizes[i].1), MAX_W);
    assert_eq!(most(&|i| sizes[i].2), MAX_G);
    assert_eq!(problem_id::of("rover"), Some(problem_id::ROVER));
    assert_eq!(problem_id::of("pdg"), Some(problem_id::PDG));
}
