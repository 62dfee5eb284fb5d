//! The wire layout is a contract between separately built processes: pin it.

use std::mem::{align_of, offset_of, size_of};
use toast_shared::*;

#[test]
fn problem_header_layout() {
    assert_eq!((size_of::<ProblemHeader>(), align_of::<ProblemHeader>()), (56, 8));
    assert_eq!(offset_of!(ProblemHeader, run), 0);
    assert_eq!(offset_of!(ProblemHeader, seq), 8);
    assert_eq!(offset_of!(ProblemHeader, sent_ns), 16);
    assert_eq!(offset_of!(ProblemHeader, deadline_ns), 24);
    assert_eq!(offset_of!(ProblemHeader, problem), 32);
    assert_eq!(offset_of!(ProblemHeader, n_theta), 40);
    assert_eq!(offset_of!(ProblemHeader, mpc_step), 44);
    assert_eq!(offset_of!(ProblemHeader, scenario), 48);
}

#[test]
fn warm_start_header_layout() {
    assert_eq!((size_of::<WarmStartHeader>(), align_of::<WarmStartHeader>()), (144, 8));
    assert_eq!(offset_of!(WarmStartHeader, run), 0);
    assert_eq!(offset_of!(WarmStartHeader, seq), 8);
    assert_eq!(offset_of!(WarmStartHeader, compute_ns), 40);
    assert_eq!(offset_of!(WarmStartHeader, problem), 48);
    assert_eq!(offset_of!(WarmStartHeader, n_theta), 56);
    assert_eq!(offset_of!(WarmStartHeader, source), 68);
    assert_eq!(offset_of!(WarmStartHeader, flags), 72);
    assert_eq!(offset_of!(WarmStartHeader, predictor), 80);
}

#[test]
fn trajectory_header_layout() {
    assert_eq!((size_of::<TrajectoryHeader>(), align_of::<TrajectoryHeader>()), (280, 8));
    assert_eq!(offset_of!(TrajectoryHeader, run), 0);
    assert_eq!(offset_of!(TrajectoryHeader, ipopt_ns), 64);
    assert_eq!(offset_of!(TrajectoryHeader, cost), 80);
    assert_eq!(offset_of!(TrajectoryHeader, problem), 88);
    assert_eq!(offset_of!(TrajectoryHeader, status), 96);
    assert_eq!(offset_of!(TrajectoryHeader, budget_us), 120);
    assert_eq!(offset_of!(TrajectoryHeader, lane), 124);
    assert_eq!(offset_of!(TrajectoryHeader, predictor), 128);
    assert_eq!(offset_of!(TrajectoryHeader, lanes), 192);
    assert_eq!(offset_of!(TrajectoryHeader, violation), 256);
    assert_eq!(offset_of!(TrajectoryHeader, point), 264);
    assert_eq!(offset_of!(TrajectoryHeader, slack), 272);
}

#[test]
fn message_lengths_follow_the_problem() {
    let d = Dims::new("rover", [("r_dist", 0.075)], 19, 486, 669);
    assert_eq!((d.problem_len(), d.warm_len(), d.trajectory_len()), (19, 19 + 2 * 486 + 669, 2 * 486 + 669));
    // The fingerprint is a pure function of name, settings and sizes.
    assert_eq!(d, Dims::new("rover", [("r_dist", 0.075)], 19, 486, 669));
    assert_ne!(d.problem, Dims::new("rover", [("r_dist", 0.075)], 19, 486, 670).problem);
    assert_ne!(d.problem, Dims::new("rover", [], 19, 486, 669).problem);
}
