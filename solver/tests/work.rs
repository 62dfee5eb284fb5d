//! Where a solve's time went ([`toast_solver::SolveWork`]): the set-up before IPOPT's
//! first iterate is part of the solve, and the iterations after it take the rest. (How
//! large a part is for the benches: `toast-solver bench --breakdown`, the main job's
//! `set-up %`.)

use toast_planner::{Ocp, Rover, Sampler};
use toast_solver::{Solver, SolverOptions};

#[test]
fn the_set_up_is_the_part_of_a_solve_before_its_first_iterate() {
    let rover = Rover::default();
    let mut solver = Solver::new(rover.clone(), SolverOptions::default()).unwrap();
    for i in 0..3 {
        // The first solve analyses the KKT structure; the others reuse it.
        let s = solver.solve_cold(&rover.sample_theta(&mut Sampler::for_sample(5, i))).unwrap();
        assert!(s.iterations > 5, "draw {i}: {} iterations", s.iterations);
        let (setup, total) = (s.work.setup, s.solve_time);
        assert!(!setup.is_zero() && setup < total, "draw {i}: set-up {setup:?} of {total:?}");
        assert_eq!(s.work.kkt.analyses, u64::from(i == 0), "draw {i}: symbolic analyses");
    }
}
