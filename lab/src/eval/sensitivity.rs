//! The loss-sensitivity study of the paper (Section "Loss Function Sensitivity", Fig. 3):
//! a small rover problem (N = 4, two obstacles) is solved, its optimum `(x*, u*,
//! lambda*)` with `lambda* <= 1` is perturbed in the states, the controls, the
//! multipliers or all of them, at 100 log-spaced scales from 1e-6 to 1e-2, and each of
//! the five losses is divided by the scale (by the summed norms of the differences when
//! everything is perturbed).
//!
//! The losses are those of SPEC section 6 evaluated directly on the perturbed point (no
//! network, no rollout: the states are perturbed on their own, as in the paper), in raw
//! units.

use serde::{Deserialize, Serialize};
use toast_planner::{Nlp, Ocp, Rover, RoverParams, Sampler};
use toast_predictor::losses::LossKind;
use toast_solver::{Solver, SolverOptions};

/// The perturbed groups, in the paper's panel order.
pub const GROUPS: [&str; 4] = ["x", "u", "lambda", "all"];

/// One loss's sensitivity curve for one group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Perturbed group.
    pub group: String,
    /// Loss name.
    pub loss: String,
    /// `(scale, loss / denominator)`.
    pub points: Vec<(f64, f64)>,
}

/// The study's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    /// Parameters of the solved instance.
    pub theta: Vec<f64>,
    /// IPOPT iterations of its solve.
    pub iterations: usize,
    /// Its optimal cost.
    pub cost: f64,
    /// Every (group, loss) curve.
    pub curves: Vec<Curve>,
}

fn loss_value<P: Ocp>(
    nlp: &Nlp<P>,
    kind: LossKind,
    star: (&[f64], &[f64], &[f64]),
    hat: (&[f64], &[f64], &[f64]),
    l_star: f64,
) -> f64 {
    let sq = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
    let n_w = star.0.len() as f64;
    let primal = sq(hat.0, star.0) / n_w;
    let all = (sq(hat.0, star.0) + sq(hat.1, star.1) + sq(hat.2, star.2)) / (2.0 * n_w + star.1.len() as f64);
    let mut scratch = nlp.scratch();
    let l_hat = nlp.lagrangian(hat.0, hat.1, hat.2, &mut scratch);
    let gap = (l_star - l_hat).powi(2);
    match kind {
        LossKind::Mse => all,
        LossKind::PrimalMse => primal,
        LossKind::Lagrangian => gap,
        LossKind::LagrangianGrad => {
            let mut g = vec![0.0; hat.0.len()];
            nlp.lagrangian_gradient(hat.0, hat.1, hat.2, &mut scratch, &mut g);
            0.1 * gap + 0.01 * g.iter().map(|x| x * x).sum::<f64>()
        }
        LossKind::LagrangianMse => 0.1 * gap + all,
    }
}

/// Runs the study with instances drawn from `seed` (the first that IPOPT solves).
pub fn run(seed: u64, scales: usize) -> Result<Sensitivity, String> {
    let rover = Rover::new(RoverParams { nodes: 4, n_obstacles: 2, ..RoverParams::default() });
    let mut solver = Solver::new(rover.clone(), SolverOptions::default()).map_err(|e| e.to_string())?;
    let mut nlp = Nlp::new(rover.clone()).map_err(|e| e.to_string())?;
    let mut found = None;
    for k in 0..50 {
        let theta = rover.sample_theta(&mut Sampler::for_sample(seed, k));
        let s = solver.solve_cold(&theta).map_err(|e| e.to_string())?;
        if s.status.is_success() {
            found = Some((theta, s.clone()));
            break;
        }
    }
    let (theta, sol) = found.ok_or("no N = 4 rover instance of 50 converged")?;
    nlp.set_theta(&theta).map_err(|e| e.to_string())?;
    // The paper clips lambda* <= 1.
    let lambda: Vec<f64> = sol.lambda.iter().map(|x| x.clamp(-1.0, 1.0)).collect();
    let nu: Vec<f64> = sol.nu.iter().map(|x| x.clamp(-1.0, 1.0)).collect();
    let star = (&sol.w[..], &lambda[..], &nu[..]);
    let mut scratch = nlp.scratch();
    let l_star = nlp.lagrangian(star.0, star.1, star.2, &mut scratch);
    let layout = nlp.layout();
    let is_control: Vec<bool> =
        (0..nlp.n_w()).map(|j| (0..layout.intervals()).any(|t| layout.controls(t).contains(&j))).collect();
    // One fixed random direction per group, entries of unit size.
    let mut rng = Sampler::for_sample(seed, 0x5E45);
    let dir_w: Vec<f64> = (0..nlp.n_w()).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let dir_l: Vec<f64> = (0..nlp.n_g()).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let mut curves = Vec::new();
    for group in GROUPS {
        for kind in LossKind::ALL {
            let mut points = Vec::with_capacity(scales);
            for s in 0..scales {
                let scale = 10f64.powf(-6.0 + 4.0 * s as f64 / (scales - 1).max(1) as f64);
                let mut w = sol.w.clone();
                let mut l = lambda.clone();
                for j in 0..w.len() {
                    let hit = match group {
                        "x" => !is_control[j],
                        "u" => is_control[j],
                        "lambda" => false,
                        _ => true,
                    };
                    if hit {
                        w[j] += scale * dir_w[j];
                    }
                }
                if group == "lambda" || group == "all" {
                    for (x, d) in l.iter_mut().zip(&dir_l) {
                        *x += scale * d;
                    }
                }
                let value = loss_value(&nlp, kind, star, (&w, &l, &nu), l_star);
                let norm = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
                let denominator = if group == "all" { norm(&w, star.0) + norm(&l, star.1) } else { scale };
                points.push((scale, value / denominator));
            }
            curves.push(Curve { group: group.into(), loss: kind.name().into(), points });
        }
    }
    Ok(Sensitivity { theta, iterations: sol.iterations, cost: sol.cost, curves })
}
