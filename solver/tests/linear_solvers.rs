//! The two linear solvers give IPOPT the same answers: `faer` (toast-kkt, the default
//! where this build has it) against IPOPT's MUMPS on sampled instances of both problems.

use toast_planner::{Ocp, Pdg, Rover, Sampler};
use toast_solver::{OptionsError, Solver, SolverError, SolverOptions};

fn solver<P: Ocp>(problem: P, linear_solver: &str) -> Solver<P> {
    Solver::new(problem, SolverOptions { linear_solver: linear_solver.into(), ..SolverOptions::default() }).unwrap()
}

/// Cold solves of `count` draws with both solvers: (statuses equal, costs equal where both
/// converged, converged by both).
fn agreement<P: Ocp + Clone>(problem: P, seed: u64, count: u64) -> (usize, usize, usize) {
    let mut faer = solver(problem.clone(), "faer");
    let mut mumps = solver(problem.clone(), "mumps");
    let (mut same_status, mut same_cost, mut both) = (0, 0, 0);
    for i in 0..count {
        let theta = problem.sample_theta(&mut Sampler::for_sample(seed, i));
        let f = faer.solve_cold(&theta).unwrap().clone();
        let m = mumps.solve_cold(&theta).unwrap().clone();
        // The route taken: faer's factorizations are counted, MUMPS's are not.
        assert!(f.work.kkt.factorizations > 0 && f.work.kkt.solves > 0, "{i}: faer did no work: {:?}", f.work);
        assert_eq!(m.work.kkt.factorizations, 0, "{i}: MUMPS solve went through faer");
        same_status += usize::from(f.status == m.status);
        if f.status.is_success() && m.status.is_success() {
            both += 1;
            same_cost += usize::from((f.cost - m.cost).abs() <= 1e-4 * m.cost.abs());
        }
    }
    (same_status, same_cost, both)
}

#[test]
fn faer_and_mumps_agree_on_rover_instances() {
    let (same_status, same_cost, both) = agreement(Rover::default(), 11, 8);
    assert_eq!(same_status, 8);
    // The rover is nonconvex: one instance in eight may end in a neighbouring optimum.
    assert!(both >= 7 && same_cost + 1 >= both, "same cost {same_cost} of {both}");
}

#[test]
fn faer_and_mumps_agree_on_pdg_instances_feasible_or_not() {
    let (same_status, same_cost, both) = agreement(Pdg::default(), 12, 12);
    // An infeasible draw's restoration phase can end differently (seen once in 12 here
    // under the test profile's optimization level; 40 of 40 and 60 of 60 in release,
    // docs/linear-solver.md).
    assert!(same_status >= 11, "statuses differ on {} of 12", 12 - same_status);
    assert!(both >= 3 && same_cost == both, "same cost {same_cost} of {both}");
}

#[test]
fn an_unknown_linear_solver_is_refused_before_ipopt_sees_it() {
    let options = SolverOptions { linear_solver: "ma27".into(), ..SolverOptions::default() };
    match Solver::new(Rover::default(), options) {
        Err(SolverError::Options(OptionsError::LinearSolver { name, available })) => {
            assert_eq!(name, "ma27");
            assert!(available.contains("mumps"), "{available}");
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("ma27 accepted"),
    }
}

#[test]
fn pdg_infeasible_draws_end_as_with_mumps_under_pdgs_regularization() {
    // Validation draws of seed 6 that MUMPS declares infeasible and that cycled to
    // max_iter with the rover's regularization (1e-10) on one machine.
    let problem = Pdg::default();
    let mut faer = solver(problem.clone(), "faer");
    let mut mumps = solver(problem.clone(), "mumps");
    for i in [43, 7] {
        let theta = problem.sample_theta(&mut Sampler::for_sample(6, i));
        let m = mumps.solve_cold(&theta).unwrap().status;
        let f = faer.solve_cold(&theta).unwrap().clone();
        assert_eq!(m, toast_solver::SolveStatus::InfeasibleProblemDetected, "draw {i}");
        assert_eq!(f.status, m, "draw {i}: faer took {} iterations", f.iterations);
    }
}

#[test]
fn a_kkt_regularization_out_of_range_is_refused() {
    for bad in [0.0, -1e-8, 1e-3, f64::NAN] {
        let options = SolverOptions { kkt_static_regularization: Some(bad), ..SolverOptions::default() };
        assert!(
            matches!(Solver::new(Pdg::default(), options), Err(SolverError::Options(OptionsError::OutOfRange { .. }))),
            "{bad} accepted"
        );
    }
}
