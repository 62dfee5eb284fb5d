//! The derivatives the TOAST losses need, against central finite differences: the
//! rollout's vector-Jacobian product, the exact gradient of the SPEC Lagrangian, and the
//! Hessian- and Jacobian-vector products.

#![allow(clippy::needless_range_loop)] // finite differences walk indices

use toast_planner::{Nlp, Ocp, Pdg, Rover, Sampler};

fn setup<P: Ocp>(problem: P, seed: u64) -> (Nlp<P>, Sampler) {
    let mut nlp = Nlp::new(problem).unwrap();
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(seed, 0));
    nlp.set_theta(&theta).unwrap();
    (nlp, Sampler::for_sample(seed, 1))
}

fn close(exact: f64, fd: f64, scale: f64) -> bool {
    (exact - fd).abs() <= 1e-6 * scale.max(1.0) + 1e-6 * exact.abs()
}

fn check_rollout_vjp<P: Ocp>(problem: P) {
    let (nlp, mut rng) = setup(problem, 21);
    let layout = nlp.layout();
    let (lo, hi) = nlp.w_bounds();
    // Controls mostly inside their bounds, a few beyond (clipped: zero gradient).
    let controls: Vec<f64> = (0..layout.intervals())
        .flat_map(|t| layout.controls(t))
        .map(|j| {
            let span = hi[j] - lo[j];
            let x = rng.uniform(lo[j] + 0.05 * span, hi[j] - 0.05 * span) * 0.5;
            if rng.uniform(0.0, 1.0) < 0.05 { hi[j] + 0.1 * span } else { x }
        })
        .collect();
    let weights: Vec<f64> = (0..nlp.n_w()).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let objective = |u: &[f64]| {
        let mut w = vec![0.0; nlp.n_w()];
        nlp.rollout(u, &mut w);
        w.iter().zip(&weights).map(|(a, b)| a * b).sum::<f64>()
    };
    let mut w = vec![0.0; nlp.n_w()];
    nlp.rollout(&controls, &mut w);
    let mut grad = vec![0.0; controls.len()];
    nlp.rollout_vjp(&w, &controls, &weights, &mut grad);
    let scale = grad.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
    let mut u = controls.clone();
    for k in 0..u.len() {
        let h = 1e-6 * u[k].abs().max(1.0);
        u[k] = controls[k] + h;
        let p = objective(&u);
        u[k] = controls[k] - h;
        let m = objective(&u);
        u[k] = controls[k];
        let fd = (p - m) / (2.0 * h);
        assert!(close(grad[k], fd, scale), "{}: d/du[{k}] exact {:e} fd {:e}", nlp.problem().name(), grad[k], fd);
    }
    assert!(grad.contains(&0.0), "no clipped control had a zero gradient");
}

#[test]
fn rollout_vjp_matches_finite_differences() {
    check_rollout_vjp(Rover::default());
    check_rollout_vjp(Pdg::default());
}

fn random_primal_dual<P: Ocp>(nlp: &Nlp<P>, rng: &mut Sampler) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    for x in &mut w {
        *x += 0.05 * x.abs().max(1.0) * rng.uniform(-1.0, 1.0);
    }
    // Multipliers away from zero, where the Lagrangian's bound choice switches.
    let mut away = |s: f64| {
        let m = rng.uniform(0.1, 1.0) * s;
        if rng.uniform(0.0, 1.0) < 0.5 { -m } else { m }
    };
    let lambda = (0..nlp.n_g()).map(|_| away(2.0)).collect();
    let nu = (0..nlp.n_w()).map(|_| away(0.5)).collect();
    (w, lambda, nu)
}

fn check_lagrangian<P: Ocp>(problem: P) {
    let (nlp, mut rng) = setup(problem, 22);
    let (w, lambda, nu) = random_primal_dual(&nlp, &mut rng);
    let mut s = nlp.scratch();
    let (mut dw, mut dl, mut dn) = (vec![0.0; nlp.n_w()], vec![0.0; nlp.n_g()], vec![0.0; nlp.n_w()]);
    nlp.lagrangian_derivatives(&w, &lambda, &nu, &mut s, &mut dw, &mut dl, &mut dn);
    let name = nlp.problem().name();
    let mut fd = |v: &mut Vec<f64>, k: usize, which: u8, exact: f64, scale: f64| {
        let x0 = v[k];
        // L is of order 1e5 on PDG: a larger step keeps rounding (eps |L| / h) small.
        let h = 1e-5 * x0.abs().max(1.0);
        let mut eval = |x: f64, v: &mut Vec<f64>| {
            v[k] = x;
            let l = match which {
                0 => nlp.lagrangian(v, &lambda, &nu, &mut s),
                1 => nlp.lagrangian(&w, v, &nu, &mut s),
                _ => nlp.lagrangian(&w, &lambda, v, &mut s),
            };
            v[k] = x0;
            l
        };
        let (lp, lm) = (eval(x0 + h, v), eval(x0 - h, v));
        let d = (lp - lm) / (2.0 * h);
        // Rounding of the two evaluations of L, carried into the difference quotient.
        let rounding = 8.0 * f64::EPSILON * lp.abs().max(lm.abs()) / h;
        assert!(
            close(exact, d, scale) || (exact - d).abs() <= rounding,
            "{name}: dL/d{}[{k}] exact {exact:e} fd {d:e}",
            ["w", "lambda", "nu"][which as usize]
        );
    };
    let sw = dw.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
    let mut v = w.clone();
    for k in 0..w.len() {
        fd(&mut v, k, 0, dw[k], sw);
    }
    let mut v = lambda.clone();
    for k in 0..lambda.len() {
        fd(&mut v, k, 1, dl[k], 1.0);
    }
    let mut v = nu.clone();
    for k in 0..nu.len() {
        fd(&mut v, k, 2, dn[k], 1.0);
    }
}

#[test]
fn lagrangian_derivatives_match_finite_differences() {
    check_lagrangian(Rover::default());
    check_lagrangian(Pdg::default());
}

fn check_products<P: Ocp>(problem: P) {
    let (nlp, mut rng) = setup(problem, 23);
    let (w, lambda, nu) = random_primal_dual(&nlp, &mut rng);
    let v: Vec<f64> = (0..nlp.n_w()).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let mut s = nlp.scratch();
    let mut hv = vec![0.0; nlp.n_w()];
    nlp.hessian_vector_product(&w, 1.0, &lambda, &v, &mut s, &mut hv);
    // H v is the directional derivative of the stationarity residual minus nu.
    let h = 1e-6;
    let residual = |x: &[f64], s: &mut toast_planner::Scratch| {
        let mut r = vec![0.0; nlp.n_w()];
        nlp.lagrangian_gradient(x, &lambda, &nu, s, &mut r);
        r
    };
    let wp: Vec<f64> = w.iter().zip(&v).map(|(a, b)| a + h * b).collect();
    let wm: Vec<f64> = w.iter().zip(&v).map(|(a, b)| a - h * b).collect();
    let (rp, rm) = (residual(&wp, &mut s), residual(&wm, &mut s));
    let scale = hv.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
    for k in 0..hv.len() {
        let fd = (rp[k] - rm[k]) / (2.0 * h);
        assert!(close(hv[k], fd, scale), "{}: (Hv)[{k}] exact {:e} fd {fd:e}", nlp.problem().name(), hv[k]);
    }
    let mut jv = vec![0.0; nlp.n_g()];
    nlp.jacobian_vector_product(&w, &v, &mut s, &mut jv);
    let (mut gp, mut gm) = (vec![0.0; nlp.n_g()], vec![0.0; nlp.n_g()]);
    nlp.constraints(&wp, &mut gp);
    nlp.constraints(&wm, &mut gm);
    for k in 0..jv.len() {
        let fd = (gp[k] - gm[k]) / (2.0 * h);
        assert!(close(jv[k], fd, 1.0), "(Jv)[{k}] exact {:e} fd {fd:e}", jv[k]);
    }
}

#[test]
fn hessian_and_jacobian_vector_products_match_finite_differences() {
    check_products(Rover::default());
    check_products(Pdg::default());
}
