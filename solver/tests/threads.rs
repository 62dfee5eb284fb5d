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

/// Two solvers (faer) on two threads at once give the answers one thread gives, bit for
/// bit: the portfolio's lanes solve concurrently in one process (invariant 5 of the FFI).
#[test]
fn two_solvers_on_two_threads_answer_as_one_does() {
    let rover = Rover::default();
    let thetas: Vec<Vec<f64>> = (0..12).map(|i| rover.sample_theta(&mut Sampler::for_sample(31, i))).collect();
    let solve_all = |order: Vec<usize>| {
        let mut solver = Solver::new(rover.clone(), SolverOptions::default()).unwrap();
        order
            .into_iter()
            .map(|i| {
                let s = solver.solve_cold(&thetas[i]).unwrap();
                (i, s.status, s.iterations, s.w.iter().map(|x| x.to_bits()).collect::<Vec<u64>>())
            })
            .collect::<Vec<_>>()
    };
    let alone = solve_all((0..12).collect());
    let (a, b) = std::thread::scope(|scope| {
        let a = scope.spawn(|| solve_all((0..12).collect()));
        let b = scope.spawn(|| solve_all((0..12).rev().collect()));
        (a.join().unwrap(), b.join().unwrap())
    });
    assert_eq!(a, alone);
    let mut b = b;
    b.sort_by_key(|r| r.0);
    assert_eq!(b, alone);
}

/// Another thread stops a solve at its next iteration: the solve ends as
/// `Outrun_By_Another_Start`, and the next job of the same solver runs to the end.
#[test]
fn an_interrupt_stops_the_running_job_only() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};
    use toast_solver::{Interrupt, SolveStatus};
    let rover = Rover::default();
    let theta = rover.sample_theta(&mut Sampler::for_sample(31, 2));
    let flag = Arc::new(AtomicU64::new(0));
    let mut solver = Solver::new(rover.clone(), SolverOptions::default()).unwrap();
    let full = solver.solve_cold(&theta).unwrap().iterations;
    assert!(full > 5);
    // Job 7 stops at once where the flag says jobs below 8 stop.
    flag.store(8, Ordering::Release);
    solver.set_interrupt(Some(Interrupt { flag: flag.clone(), job: 7 }));
    let s = solver.solve_cold(&theta).unwrap();
    assert_eq!(s.status, SolveStatus::Outrun);
    assert!(s.iterations <= 1, "{}", s.iterations);
    // Job 8 runs.
    solver.set_interrupt(Some(Interrupt { flag, job: 8 }));
    let s = solver.solve_cold(&theta).unwrap();
    assert!(s.status.is_success() && s.iterations == full);
}
