//! A solver re-used across solves (IPOPT's `ReOptimizeTNLP`, with what it keeps between
//! solves of one structure) answers as a fresh IPOPT does: the same status, iteration
//! count and primal-dual point, bit for bit, on validation draws of every built-in
//! problem, cold and warm solves interleaved as in the loop (warm from the previous
//! draw's answer).

use toast_planner::problems::Rendezvous;
use toast_planner::{Ocp, Pdg, Rover, Sampler};
use toast_solver::{Solution, Solver, SolverOptions, WarmStart};

/// What must agree: status, iterations, and the bits of the point.
fn key(s: &Solution) -> (String, usize, Vec<u64>) {
    let bits = s.w.iter().chain(&s.lambda).chain(&s.nu).map(|x| x.to_bits()).collect();
    (s.status.name().to_string(), s.iterations, bits)
}

fn agrees_with_fresh<P: Ocp + Clone>(problem: P, options: SolverOptions) {
    let reused = Solver::new(problem.clone(), options.clone()).unwrap();
    agrees_with_fresh_after(problem, options, reused);
}

fn agrees_with_fresh_after<P: Ocp + Clone>(problem: P, options: SolverOptions, mut reused: Solver<P>) {
    let name = problem.name();
    let thetas: Vec<Vec<f64>> = (0..8).map(|i| problem.sample_theta(&mut Sampler::for_sample(9_001, i))).collect();
    let mut last: Option<Solution> = None;
    let mut kept = 0;
    for (i, theta) in thetas.iter().enumerate() {
        let warm = last.as_ref().filter(|_| i % 2 == 1);
        let solve = |s: &mut Solver<P>| match warm {
            Some(w) => key(s.solve_warm(theta, WarmStart::from_solution(w)).unwrap()),
            None => key(s.solve_cold(theta).unwrap()),
        };
        let fresh = solve(&mut Solver::new(problem.clone(), options.clone()).unwrap());
        let again = solve(&mut reused);
        assert_eq!(again.0, fresh.0, "{name}, draw {i}: status");
        assert_eq!(again.1, fresh.1, "{name}, draw {i}: iterations");
        assert!(again.2 == fresh.2, "{name}, draw {i}: the point differs from a fresh solver's");
        last = Some(reused.solution().clone());
        kept += usize::from(reused.kept_structure());
    }
    // The kept structure is exercised, not only the set-up (a solver stopped at iteration
    // 0 never factors, so never has a structure to keep).
    if options.max_iter > 0 && options.keep_structure {
        assert!(kept >= thetas.len() / 2, "{name}: {kept} of {} solves on a kept structure", thetas.len());
    }
}

#[test]
fn a_reused_solver_answers_as_a_fresh_one() {
    let options = SolverOptions::default();
    agrees_with_fresh(Rover::default(), options.clone());
    agrees_with_fresh(Pdg::default(), options.clone());
    agrees_with_fresh(Rendezvous::default(), options);
}

/// The other way round: a solver that sets IPOPT up for every solve never keeps.
#[test]
fn fresh_setup_keeps_nothing() {
    let rover = Rover::default();
    let mut s =
        Solver::new(rover.clone(), SolverOptions { keep_structure: false, ..SolverOptions::default() }).unwrap();
    for i in 0..3 {
        s.solve_cold(&rover.sample_theta(&mut Sampler::for_sample(9_002, i))).unwrap();
        assert!(!s.kept_structure());
    }
}

#[test]
fn a_reused_solver_stopped_early_answers_as_a_fresh_one() {
    for max_iter in [0, 1, 3] {
        let options = SolverOptions { max_iter, ..SolverOptions::default() };
        agrees_with_fresh(Rover::default(), options.clone());
        agrees_with_fresh(Rendezvous::default(), options);
    }
}

#[test]
fn a_reused_mumps_solver_answers_as_a_fresh_one() {
    let options = SolverOptions { linear_solver: "mumps".into(), ..SolverOptions::default() };
    agrees_with_fresh(Rover::default(), options.clone());
    agrees_with_fresh(Pdg::default(), options.clone());
    agrees_with_fresh(Rendezvous::default(), options);
}
