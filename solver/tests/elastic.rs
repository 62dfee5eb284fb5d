//! The elastic problem (`SolverOptions::elastic`: the rows of a mission's soft blocks
//! get slacks with an exact L1 penalty). Where the hard problem is feasible it keeps the
//! hard plan (the exact penalty); where an obstacle leaves no feasible plan it converges
//! to the plan of least violation and says how far it violates, where the hard problem
//! ends in IPOPT's proof of infeasibility; a problem without soft blocks is solved as
//! before, bit for bit.

mod common;

use common::RoverWith;
use toast_planner::{Ocp, Pdg, Rover, Sampler, SoftBlock, SolveStatus};
use toast_solver::{Solution, Solver, SolverError, SolverOptions, WarmStart};

fn elastic() -> SolverOptions {
    SolverOptions { elastic: true, ..SolverOptions::default() }
}

/// Validation draws (sampling seed 9_002: in no dataset, bench or report).
fn thetas(n: u64) -> Vec<Vec<f64>> {
    (0..n).map(|i| Rover::default().sample_theta(&mut Sampler::for_sample(9_002, i))).collect()
}

fn largest_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// From the hard optimum the elastic solve stays there: the same plan, no slack.
fn keeps_the_hard_plans<P: Ocp + Clone>(problem: P) -> Result<(), String> {
    let mut hard = Solver::new(problem.clone(), SolverOptions::default()).unwrap();
    let mut soft = Solver::new(problem, elastic()).unwrap();
    let mut compared = 0;
    for (i, theta) in thetas(12).iter().enumerate() {
        let h: Solution = hard.solve_cold(theta).unwrap().clone();
        if !h.status.is_success() {
            continue;
        }
        let s = soft.solve_warm(theta, WarmStart::from_solution(&h)).unwrap();
        if !s.status.is_success() {
            return Err(format!("draw {i}: the elastic solve ended {}", s.status.name()));
        }
        let (dw, dcost) = (largest_difference(&s.w, &h.w), (s.cost - h.cost).abs() / h.cost.abs().max(1.0));
        // IPOPT's tolerance leaves flat directions of the plan free by about 1e-5 (the hard
        // solver re-solved from its own optimum moves as far).
        if dw > 1e-4 || dcost > 1e-7 || s.slack > 1e-7 {
            return Err(format!(
                "draw {i}: the plan moved by {dw:.1e}, the cost by {dcost:.1e}, slack {:.1e}",
                s.slack
            ));
        }
        compared += 1;
    }
    assert!(compared >= 10, "only {compared} of 12 draws converged hard");
    Ok(())
}

#[test]
fn where_the_hard_problem_is_feasible_the_elastic_plan_is_the_hard_one() {
    keeps_the_hard_plans(Rover::default()).unwrap();
}

/// The test above can fail: below the obstacles' multipliers the penalty is not exact,
/// and from the hard optimum the elastic solve leaves it, through the obstacles (by
/// about the whole clearance `r_dist^2`, 5.6e-3, on 5 of the 12 draws) or to another
/// feasible optimum.
#[test]
fn a_penalty_below_the_multipliers_moves_the_plan() {
    let cheap = RoverWith::soft(vec![SoftBlock { block: "obstacles", weight: 1e-2 }]);
    assert!(keeps_the_hard_plans(cheap.clone()).is_err());
    let mut hard = Solver::new(Rover::default(), SolverOptions::default()).unwrap();
    let mut soft = Solver::new(cheap, elastic()).unwrap();
    let through = thetas(12)
        .iter()
        .filter(|theta| {
            let h = hard.solve_cold(theta).unwrap().clone();
            let s = soft.solve_warm(theta, WarmStart::from_solution(&h)).unwrap();
            s.status.is_success() && s.slack > 1e-3
        })
        .count();
    assert!(through >= 3, "{through} of 12 plans through an obstacle");
}

/// A cold elastic solve converges where the hard one does, to a feasible plan (not
/// always the same one: the rover has many local optima, and the slacks change IPOPT's
/// path from a cold start; on these draws 8 of 12 end at the hard optimum, 2 at a lower
/// cost, 2 at a higher).
#[test]
fn cold_elastic_solves_converge_where_hard_ones_do() {
    let mut hard = Solver::new(Rover::default(), SolverOptions::default()).unwrap();
    let mut soft = Solver::new(Rover::default(), elastic()).unwrap();
    let mut both = 0;
    for (i, theta) in thetas(12).iter().enumerate() {
        let h = hard.solve_cold(theta).unwrap().clone();
        let s = soft.solve_cold(theta).unwrap();
        if h.status.is_success() {
            assert!(s.status.is_success(), "draw {i}: hard converged, elastic ended {}", s.status.name());
            assert!(s.slack <= 1e-6, "draw {i}: slack {:.1e} on a feasible instance", s.slack);
            both += 1;
        }
    }
    assert!(both >= 10, "{both} of 12 draws converged hard");
}

/// An obstacle on the goal: no plan can meet both. The hard solve fails; the elastic one
/// converges to a plan that reaches the goal through the obstacle, and says by how much
/// (the whole clearance, `r_dist^2`, at the last node), within tolerance everywhere else.
#[test]
fn an_obstacle_on_the_goal_gives_the_least_violation_plan_instead_of_a_failure() {
    let rover = Rover::default();
    let mut theta = thetas(1).remove(0);
    (theta[9], theta[10]) = (theta[6], theta[7]);
    let hard = Solver::new(rover.clone(), SolverOptions::default()).unwrap().solve_cold(&theta).unwrap().clone();
    assert!(!hard.status.is_success(), "the hard problem converged: {}", hard.status.name());
    let mut soft = Solver::new(rover.clone(), elastic()).unwrap();
    let s = soft.solve_cold(&theta).unwrap().clone();
    assert_eq!(s.status, SolveStatus::SolveSucceeded);
    let r2 = rover.params.r_dist * rover.params.r_dist;
    assert!((s.slack - r2).abs() <= 1e-6, "slack {:.3e}, the clearance {r2:.3e}", s.slack);
    assert!(s.violation <= 1e-6, "violation beyond the slacks {:.1e}", s.violation);
    // Its penalty is at least that of its largest slack; the hard problem has none.
    let weight = toast_planner::problems::ROVER_OBSTACLE_WEIGHT;
    assert!(s.penalty >= 0.999 * weight * s.slack, "penalty {} for slack {}", s.penalty, s.slack);
    assert_eq!(hard.penalty, 0.0);
    // Warm from its own answer it stays (a steady cycle of an infeasible mission).
    let again = soft.solve_warm(&theta, WarmStart::from_solution(&s)).unwrap();
    assert!(again.status.is_success() && again.iterations <= 5, "{} in {}", again.status.name(), again.iterations);
}

/// Without soft blocks the elastic option changes nothing, bit for bit.
#[test]
fn a_problem_without_soft_blocks_is_solved_as_before() {
    let pdg = Pdg::default();
    let mut hard = Solver::new(pdg.clone(), SolverOptions::default()).unwrap();
    let mut soft = Solver::new(pdg.clone(), elastic()).unwrap();
    for i in 0..3 {
        let theta = pdg.sample_theta(&mut Sampler::for_sample(9_002, i));
        let h = hard.solve_cold(&theta).unwrap().clone();
        let s = soft.solve_cold(&theta).unwrap();
        let bits = |s: &Solution| s.w.iter().chain(&s.lambda).chain(&s.nu).map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!((s.status, s.iterations, s.slack), (h.status, h.iterations, 0.0));
        assert!(bits(s) == bits(&h), "draw {i}: the point differs");
    }
}

#[test]
fn soft_blocks_that_do_not_fit_are_refused() {
    let unknown = RoverWith::soft(vec![SoftBlock { block: "walls", weight: 1.0 }]);
    let e = Solver::new(unknown, elastic()).err().expect("refused");
    assert!(matches!(e, SolverError::Elastic(_)));
    assert!(
        e.to_string().contains("`walls` is not one of its constraint blocks (initial, dynamics, obstacles, goal)"),
        "{e}"
    );
    for weight in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let bad = RoverWith::soft(vec![SoftBlock { block: "obstacles", weight }]);
        let e = Solver::new(bad, elastic()).err().expect("refused");
        assert!(e.to_string().contains("must be finite and > 0"), "{e}");
    }
    // Hard, the soft blocks are not looked at.
    let unknown = RoverWith::soft(vec![SoftBlock { block: "walls", weight: 1.0 }]);
    assert!(Solver::new(unknown, SolverOptions::default()).is_ok());
}
