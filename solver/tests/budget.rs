//! A solve stopped by its budget (here its iteration limit, the same path as its time)
//! answers with its best feasible iterate: of IPOPT's iterates whose constraint violation
//! is within the problem's tolerance (`Mission::iterate_tolerance`), the one of the lowest
//! objective; with none, its last iterate, unmarked. IPOPT is deterministic, so iterate
//! `k` of a long solve is the final point of the same solve stopped at `max_iter k`: the
//! tests compute every iterate that way and hold the answer to them.

mod common;

use common::RoverWith;
use toast_planner::{ITERATE_TOLERANCE, Nlp, Ocp, Rover, Sampler, SolveStatus};
use toast_solver::{Solution, Solver, SolverOptions, WarmStart};

fn theta() -> Vec<f64> {
    Rover::default().sample_theta(&mut Sampler::for_sample(41, 2))
}

/// The violation of `s.w`, evaluated here.
fn violation<P: Ocp>(problem: P, theta: &[f64], s: &Solution) -> f64 {
    let mut nlp = Nlp::new(problem).unwrap();
    nlp.set_theta(theta).unwrap();
    let mut g = vec![0.0; nlp.n_g()];
    nlp.constraints(&s.w, &mut g);
    nlp.constraint_violation(&s.w, &g)
}

/// Iterates 0..=last of the rover's cold solve of `theta`: each the final point of the
/// solve stopped at that iteration (status, point, objective, violation), under a
/// tolerance no iterate meets (so that IPOPT's final point is what each answers).
fn cold_iterates(theta: &[f64], last: u32) -> Vec<Solution> {
    let mut solver = Solver::new(RoverWith::tolerance(-1.0), SolverOptions::default()).unwrap();
    (0..=last)
        .map(|k| {
            solver.set_max_iter(k).unwrap();
            let s = solver.solve_cold(theta).unwrap().clone();
            assert_eq!((s.status, s.iterations), (SolveStatus::MaximumIterationsExceeded, k as usize));
            assert_eq!(s.feasible_iterate, None, "below zero, no iterate is feasible enough");
            s
        })
        .collect()
}

/// The iterate of `iterates` a budget stop answers with under `tolerance`: the lowest
/// objective of those within it, the later of equal ones.
fn expected(iterates: &[Solution], tolerance: f64, v: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (k, s) in iterates.iter().enumerate() {
        if v[k] <= tolerance && best.is_none_or(|b| s.cost <= iterates[b].cost) {
            best = Some(k);
        }
    }
    best
}

#[test]
fn a_warm_solve_stopped_at_once_answers_its_start_marked_as_a_feasible_iterate() {
    let theta = theta();
    let mut solver = Solver::new(Rover::default(), SolverOptions::default()).unwrap();
    let optimum = solver.solve_cold(&theta).unwrap().clone();
    assert!(optimum.status.is_success() && optimum.feasible_iterate.is_none());
    assert!(optimum.violation <= ITERATE_TOLERANCE, "{}", optimum.violation);
    // Stopped at iteration 0 from the optimum: the start, feasible, is the answer.
    solver.set_max_iter(0).unwrap();
    let s = solver.solve_warm(&theta, WarmStart::from_solution(&optimum)).unwrap().clone();
    assert_eq!(s.status, SolveStatus::MaximumIterationsExceeded);
    assert_eq!(s.feasible_iterate, Some(0));
    let v = violation(Rover::default(), &theta, &s);
    assert!(v <= ITERATE_TOLERANCE && v == s.violation, "{v} against {}", s.violation);
    assert!((s.cost - optimum.cost).abs() <= 1e-6 * optimum.cost.abs(), "{} against {}", s.cost, optimum.cost);
}

#[test]
fn a_cold_solve_stopped_early_is_no_feasible_iterate_and_says_how_far_it_is() {
    let theta = theta();
    let mut solver = Solver::new(Rover::default(), SolverOptions::default()).unwrap();
    for k in 0..=2 {
        solver.set_max_iter(k).unwrap();
        let s = solver.solve_cold(&theta).unwrap().clone();
        assert_eq!(s.status, SolveStatus::MaximumIterationsExceeded);
        let v = violation(Rover::default(), &theta, &s);
        assert_eq!(v, s.violation, "iterate {k}");
        // The cold start is far from the dynamics: no early iterate is feasible.
        assert!(v > ITERATE_TOLERANCE, "iterate {k}: {v}");
        assert_eq!(s.feasible_iterate, None, "iterate {k}");
    }
}

#[test]
fn a_budget_stop_answers_the_iterate_of_least_objective_within_the_problems_tolerance() {
    let theta = theta();
    let last = 12;
    let iterates = cold_iterates(&theta, last);
    let v: Vec<f64> = iterates.iter().map(|s| violation(Rover::default(), &theta, s)).collect();
    // Tolerances that take none, some and all of the iterates, and the rover's own: the
    // answer of the long solve is the iterate the rule picks, its number and point; with
    // none, the last iterate unmarked.
    let mut sorted = v.clone();
    sorted.sort_by(f64::total_cmp);
    let picks: Vec<f64> = vec![sorted[0] / 2.0, sorted[sorted.len() / 2], ITERATE_TOLERANCE, f64::INFINITY];
    let mut seen_earlier = false;
    for tolerance in picks {
        let problem = RoverWith::tolerance(tolerance);
        let mut solver = Solver::new(problem.clone(), SolverOptions::default()).unwrap();
        solver.set_max_iter(last).unwrap();
        let s = solver.solve_cold(&theta).unwrap().clone();
        assert_eq!((s.status, s.iterations), (SolveStatus::MaximumIterationsExceeded, last as usize));
        match expected(&iterates, tolerance, &v) {
            Some(k) => {
                assert_eq!(s.feasible_iterate, Some(k), "tolerance {tolerance}: {v:?}");
                assert!(s.w == iterates[k].w, "tolerance {tolerance}: the point of iterate {k}");
                assert_eq!(s.violation, v[k]);
                assert!(s.violation <= tolerance && violation(problem.clone(), &theta, &s) == s.violation);
                seen_earlier |= k < last as usize;
            }
            None => {
                assert_eq!(s.feasible_iterate, None, "tolerance {tolerance}");
                assert!(s.w == iterates[last as usize].w, "the last iterate");
                assert!(s.violation > tolerance);
            }
        }
    }
    // The objective is not monotone over a cold solve's iterates: the rule picked an
    // earlier iterate than the last somewhere (else the test would not tell the best
    // iterate from the last).
    assert!(seen_earlier, "objectives {:?}", iterates.iter().map(|s| s.cost).collect::<Vec<_>>());
}

#[test]
fn a_converged_solve_is_no_iterate_whatever_the_tolerance() {
    let theta = theta();
    let mut loose = Solver::new(RoverWith::tolerance(f64::INFINITY), SolverOptions::default()).unwrap();
    let mut plain = Solver::new(Rover::default(), SolverOptions::default()).unwrap();
    let (a, b) = (loose.solve_cold(&theta).unwrap().clone(), plain.solve_cold(&theta).unwrap().clone());
    assert!(a.status.is_success() && a.feasible_iterate.is_none());
    assert_eq!((a.status, a.iterations), (b.status, b.iterations));
    assert!(a.w == b.w && a.lambda == b.lambda && a.nu == b.nu, "the same optimum");
}
