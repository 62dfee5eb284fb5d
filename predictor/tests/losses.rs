//! Every loss's gradient (the "custom backward" the trainer feeds into the graph) against
//! central finite differences, on both problems.

use toast_planner::dataset::LayoutInfo;
use toast_planner::{Nlp, Ocp, Pdg, Rover, Sampler};
use toast_predictor::losses::{LossKind, LossSettings, LossWorkspace};
use toast_predictor::normalize::Normalization;
use toast_predictor::outputs::OutputMap;

/// A synthetic optimum (rolled-out random controls, multipliers away from zero) and a
/// prediction near it: the losses need no true optimum to be differentiated.
fn case<P: Ocp + Clone>(
    problem: P,
    seed: u64,
) -> (LossWorkspace<P>, OutputMap, Normalization, Vec<f64>, toast_predictor::losses::Target, Vec<f64>) {
    let mut nlp = Nlp::new(problem).unwrap();
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(seed, 0));
    nlp.set_theta(&theta).unwrap();
    let layout = nlp.layout();
    let map = OutputMap::new(&nlp);
    let info = LayoutInfo::of(&nlp);
    let mut rng = Sampler::for_sample(seed, 1);
    let (lo, hi) = nlp.w_bounds();
    let controls: Vec<f64> =
        (0..layout.intervals()).flat_map(|t| layout.controls(t)).map(|j| 0.3 * rng.uniform(lo[j], hi[j])).collect();
    let mut w = vec![0.0; nlp.n_w()];
    nlp.rollout(&controls, &mut w);
    let mut away = |s: f64| {
        let m = rng.uniform(0.2, 1.0) * s;
        if rng.uniform(0.0, 1.0) < 0.5 { -m } else { m }
    };
    let lambda: Vec<f64> = (0..nlp.n_g()).map(|_| away(1.0)).collect();
    let nu: Vec<f64> = (0..nlp.n_w()).map(|_| away(0.3)).collect();
    let norm = Normalization::fit(&info, &map, std::iter::once((&theta[..], &w[..], &lambda[..], &nu[..])), None);
    let mut ws = LossWorkspace::new(nlp);
    let target = ws.target(&map, &theta, &w, &lambda, &nu, None);
    // The prediction: every element moved a little, multipliers keeping their signs.
    let pred: Vec<f64> =
        target
            .pred
            .iter()
            .enumerate()
            .map(|(k, &x)| {
                if k < map.n_controls() { x * (1.0 + 0.2 * rng.uniform(-1.0, 1.0)) } else { x * rng.uniform(0.5, 1.5) }
            })
            .collect();
    (ws, map, norm, theta, target, pred)
}

fn check<P: Ocp + Clone>(problem: P, kind: LossKind) {
    let (mut ws, map, norm, theta, target, pred) = case(problem, 41);
    let settings = LossSettings { kind, beta_l: 0.1, beta_grad: 0.01, l_unit: 1.0 };
    let mut grad = vec![0.0; map.n_pred()];
    let value = ws.loss(&settings, &norm, &map, &theta, &pred, &target, &mut grad);
    assert!(value.is_finite() && value > 0.0, "{kind}: loss {value}");
    let scale = grad.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
    let mut p = pred.clone();
    let mut scratch = vec![0.0; map.n_pred()];
    // Every control, and every 7th multiplier (all of them would take long on the rover).
    let checked: Vec<usize> = (0..map.n_pred()).filter(|&k| k < map.n_controls() || k % 7 == 0).collect();
    let name = ws.nlp.problem().name();
    for &k in &checked {
        let h = 1e-5 * pred[k].abs().max(1e-3);
        p[k] = pred[k] + h;
        let lp = ws.loss(&settings, &norm, &map, &theta, &p, &target, &mut scratch);
        p[k] = pred[k] - h;
        let lm = ws.loss(&settings, &norm, &map, &theta, &p, &target, &mut scratch);
        p[k] = pred[k];
        let fd = (lp - lm) / (2.0 * h);
        let rounding = 8.0 * f64::EPSILON * lp.abs().max(lm.abs()) / h;
        let tol = 1e-5 * scale + 1e-5 * grad[k].abs() + rounding;
        assert!(
            (grad[k] - fd).abs() <= tol,
            "{name} {kind}: dloss/dp[{k}] exact {:e} fd {fd:e} (tol {tol:e})",
            grad[k]
        );
    }
}

#[test]
fn loss_gradients_match_finite_differences_on_the_rover() {
    for kind in LossKind::ALL {
        check(Rover::default(), kind);
    }
}

#[test]
fn loss_gradients_match_finite_differences_on_pdg() {
    for kind in LossKind::ALL {
        check(Pdg::default(), kind);
    }
}

#[test]
fn a_perfect_prediction_has_zero_mse_and_lagrangian_loss() {
    let (mut ws, map, norm, theta, target, _) = case(Rover::default(), 42);
    let mut grad = vec![0.0; map.n_pred()];
    for kind in [LossKind::Mse, LossKind::PrimalMse, LossKind::Lagrangian, LossKind::LagrangianMse] {
        let settings = LossSettings { kind, beta_l: 0.1, beta_grad: 0.01, l_unit: 1.0 };
        let v = ws.loss(&settings, &norm, &map, &theta, &target.pred, &target, &mut grad);
        assert!(v.abs() < 1e-20, "{kind}: {v}");
    }
}

#[test]
fn a_lagrangian_unit_s_weighs_the_term_as_beta_over_s_squared() {
    let (mut ws, map, norm, theta, target, pred) = case(Pdg::default(), 43);
    let kind = LossKind::LagrangianMse;
    let s = 3.7e4;
    let scaled = LossSettings { kind, beta_l: 0.1, beta_grad: 0.0, l_unit: s };
    let raw = LossSettings { kind, beta_l: 0.1 / (s * s), beta_grad: 0.0, l_unit: 1.0 };
    let (mut g1, mut g2) = (vec![0.0; map.n_pred()], vec![0.0; map.n_pred()]);
    let v1 = ws.loss(&scaled, &norm, &map, &theta, &pred, &target, &mut g1);
    let v2 = ws.loss(&raw, &norm, &map, &theta, &pred, &target, &mut g2);
    assert!((v1 - v2).abs() <= 1e-12 * v1.abs(), "{v1} vs {v2}");
    for (a, b) in g1.iter().zip(&g2) {
        assert!((a - b).abs() <= 1e-10 * (a.abs() + b.abs()) + 1e-300, "{a} vs {b}");
    }
    // And the Lagrangian part does count: without it the loss is smaller.
    let mse = LossSettings { kind: LossKind::Mse, beta_l: 0.0, beta_grad: 0.0, l_unit: 1.0 };
    assert!(ws.loss(&mse, &norm, &map, &theta, &pred, &target, &mut g2) < v1);
}

/// Several plans, winner takes all: each sample's loss is its best plan's (weighed
/// `1 - relax`, the others sharing `relax`), and so are the gradients, plan by plan.
#[test]
fn several_plans_take_the_best_plans_loss_and_share_the_relaxed_rest() {
    use toast_predictor::losses::{batch_loss, batch_loss_plans};
    let (mut ws, map, norm, theta, target, pred) = case(Rover::default(), 43);
    let settings = LossSettings { kind: LossKind::LagrangianMse, beta_l: 0.1, beta_grad: 0.01, l_unit: 1.0 };
    let n = map.n_pred();
    // Three plans: the prediction moved away from the optimum by 3x, 1x and 2x.
    let target_pred = target.pred.clone();
    let moved = |f: f64| -> Vec<f64> { pred.iter().zip(&target_pred).map(|(p, t)| t + f * (p - t)).collect() };
    let plans: Vec<Vec<f64>> = [3.0, 1.0, 2.0].into_iter().map(moved).collect();
    let one = |p: &[f64], ws: &mut LossWorkspace<Rover>| {
        let mut g = vec![0.0; n];
        let v = batch_loss(ws, &settings, &norm, &map, std::iter::once((&theta[..], &target)), p, Some(&mut g));
        (v, g)
    };
    let each: Vec<(f64, Vec<f64>)> = plans.iter().map(|p| one(p, &mut ws)).collect();
    assert!(each[1].0 < each[2].0 && each[2].0 < each[0].0, "plan 1 is the nearest: {:?}", [each[0].0, each[1].0]);
    let all: Vec<f64> = plans.concat();
    for relax in [0.0, 0.1] {
        let mut g = vec![0.0; 3 * n];
        let samples = std::iter::once((&theta[..], &target));
        let v = batch_loss_plans(&mut ws, &settings, &norm, &map, samples, &all, 3, relax, Some(&mut g));
        let weight = |k: usize| if k == 1 { 1.0 - relax } else { relax / 2.0 };
        let expected: f64 = (0..3).map(|k| weight(k) * each[k].0).sum();
        assert!((v - expected).abs() <= 1e-12 * expected, "relax {relax}: {v} vs {expected}");
        for k in 0..3 {
            for (a, b) in g[k * n..(k + 1) * n].iter().zip(&each[k].1) {
                assert!((a - weight(k) * b).abs() <= 1e-12 * b.abs().max(1e-300), "relax {relax}, plan {k}");
            }
        }
    }
    // Validation (relax 0) without gradients: the best plan's loss.
    let samples = std::iter::once((&theta[..], &target));
    let v = batch_loss_plans(&mut ws, &settings, &norm, &map, samples, &all, 3, 0.0, None);
    assert_eq!(v, each[1].0);
}

/// A diverged plan (NaN outputs) never wins and adds nothing: the loss and every gradient
/// stay finite, the loss the other plans' alone, the diverged plan's gradient zero.
#[test]
fn a_diverged_plan_adds_nothing_to_the_several_plans_loss() {
    use toast_predictor::losses::{batch_loss, batch_loss_plans};
    let (mut ws, map, norm, theta, target, pred) = case(Rover::default(), 44);
    let settings = LossSettings { kind: LossKind::LagrangianMse, beta_l: 0.1, beta_grad: 0.01, l_unit: 1.0 };
    let n = map.n_pred();
    let mut g1 = vec![0.0; n];
    let alone =
        batch_loss(&mut ws, &settings, &norm, &map, std::iter::once((&theta[..], &target)), &pred, Some(&mut g1));
    assert!(alone.is_finite());
    let diverged = vec![f64::NAN; n];
    for (all, good) in [([diverged.clone(), pred.clone()].concat(), 1), ([pred.clone(), diverged].concat(), 0)] {
        for relax in [0.0, 0.2] {
            let mut g = vec![0.0; 2 * n];
            let samples = std::iter::once((&theta[..], &target));
            let v = batch_loss_plans(&mut ws, &settings, &norm, &map, samples, &all, 2, relax, Some(&mut g));
            assert!(
                (v - (1.0 - relax) * alone).abs() <= 1e-12 * alone,
                "plan {good} good, relax {relax}: {v} vs {alone}"
            );
            assert!(g.iter().all(|x| x.is_finite()), "plan {good} good, relax {relax}: a gradient is not finite");
            assert!(g[(1 - good) * n..(2 - good) * n].iter().all(|&x| x == 0.0), "the diverged plan has a gradient");
        }
    }
}
