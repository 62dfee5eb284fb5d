//! IPOPT, MUMPS and BLAS solve on the calling thread: a solve starts no thread.
//! (Its own test binary, so that no other test's threads are counted.)

use toast_planner::{Ocp, Pdg, Rover, Sampler};
use toast_solver::{Solver, SolverOptions};

fn threads() -> usize {
    std::fs::read_dir("/proc/self/task").expect("Linux /proc").count()
}

#[test]
fn solving_starts_no_thread() {
    let before = threads();
    let rover = Rover::default();
    let mut solver = Solver::new(rover.clone(), SolverOptions::default()).unwrap();
    for i in 0..2 {
        let theta = rover.sample_theta(&mut Sampler::for_sample(1, i));
        assert!(solver.solve_cold(&theta).unwrap().status.is_success());
    }
    let pdg = Pdg::default();
    let mut solver = Solver::new(pdg.clone(), SolverOptions::default()).unwrap();
    solver.solve_cold(&pdg.sample_theta(&mut Sampler::for_sample(1, 0))).unwrap();
    assert_eq!(threads(), before, "a solve started threads (a multi-threaded BLAS?)");
}
