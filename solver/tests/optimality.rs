//! At the optimum IPOPT returns: KKT conditions in the SPEC's sign convention, the
//! Lagrangian identity, rollout consistency, and one-to-three-iteration warm starts.

use toast_planner::{LAGRANGIAN_GAP_TOLERANCE, Ocp, Pdg, Rover, Sampler};
use toast_solver::{Solver, SolverOptions, WarmStart};

struct Tally {
    solved: usize,
    warm_iterations: Vec<usize>,
}

fn check_optima<P: Ocp + Clone>(problem: P, seed: u64, count: u64) -> Tally {
    let mut solver = Solver::new(problem.clone(), SolverOptions::default()).unwrap();
    let mut tally = Tally { solved: 0, warm_iterations: Vec::new() };
    for i in 0..count {
        let theta = problem.sample_theta(&mut Sampler::for_sample(seed, i));
        let cold = solver.solve_cold(&theta).unwrap().clone();
        if !cold.status.is_success() {
            continue;
        }
        tally.solved += 1;
        let nlp = solver.nlp();
        let mut scratch = nlp.scratch();
        let kkt = nlp.kkt(&cold.w, &cold.lambda, &cold.nu, &mut scratch);
        let name = problem.name();
        assert!(kkt.stationarity <= 1e-6, "{name} {i}: stationarity {:e}", kkt.stationarity);
        assert!(kkt.primal <= 1e-6, "{name} {i}: primal infeasibility {:e}", kkt.primal);
        // L = f up to IPOPT's bound relaxation (see KktReport::lagrangian_gap).
        assert!(kkt.lagrangian_gap <= LAGRANGIAN_GAP_TOLERANCE, "{name} {i}: L - f gap {:e}", kkt.lagrangian_gap);
        assert_eq!(nlp.dual_signs(&cold.lambda, &cold.nu).wrong, 0, "{name} {i}: wrong-signed multipliers");
        assert!((cold.cost - nlp.objective(&cold.w)).abs() <= 1e-12 * cold.cost.abs().max(1.0));

        // Rolling the optimal controls out reproduces the optimal states.
        let mut rolled = cold.w.clone();
        nlp.rollout_in_place(&mut rolled);
        let scale = cold.w.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
        let gap = rolled.iter().zip(&cold.w).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(gap <= 1e-6 * scale, "{name} {i}: rollout differs from the optimum by {gap:e}");

        // Warm start from the optimum: at most 3 iterations, same optimum.
        let warm = solver.solve_warm(&theta, WarmStart::from_solution(&cold)).unwrap();
        assert!(warm.status.is_success(), "{name} {i}: warm status {}", warm.status);
        assert!(warm.iterations <= 3, "{name} {i}: warm start from the optimum took {} iterations", warm.iterations);
        assert!((warm.cost - cold.cost).abs() <= 1e-6 * cold.cost.abs().max(1.0));
        tally.warm_iterations.push(warm.iterations);
    }
    tally
}

#[test]
fn rover_optima_satisfy_kkt_and_warm_start_in_three_iterations() {
    let tally = check_optima(Rover::default(), 101, 8);
    assert!(tally.solved >= 7, "only {} of 8 rover instances solved", tally.solved);
}

#[test]
fn pdg_optima_satisfy_kkt_and_warm_start_in_three_iterations() {
    let tally = check_optima(Pdg::default(), 202, 16);
    // About half the PDG draws are infeasible (SPEC section 3).
    assert!(tally.solved >= 4, "only {} of 16 PDG instances solved", tally.solved);
}

#[test]
fn a_reused_solver_gives_the_same_answer_as_a_fresh_one() {
    let rover = Rover::default();
    let a = rover.sample_theta(&mut Sampler::for_sample(5, 0));
    let b = rover.sample_theta(&mut Sampler::for_sample(5, 1));
    let mut reused = Solver::new(rover.clone(), SolverOptions::default()).unwrap();
    reused.solve_cold(&a).unwrap();
    let warm_from_a = reused.solution().clone();
    reused.solve_warm(&a, WarmStart::from_solution(&warm_from_a)).unwrap();
    let second = reused.solve_cold(&b).unwrap().clone();
    let fresh = Solver::new(rover, SolverOptions::default()).unwrap().solve_cold(&b).unwrap().clone();
    assert_eq!(second.status, fresh.status);
    assert_eq!(second.iterations, fresh.iterations);
    assert_eq!(second.w, fresh.w);
    assert_eq!(second.lambda, fresh.lambda);
}
