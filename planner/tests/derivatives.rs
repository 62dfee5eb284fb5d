//! Every exact derivative against central finite differences, for both problems, at
//! random points: the dense Jacobian and Hessian are compared entry by entry, so an entry
//! missing from the detected sparsity shows up as a mismatch.

use toast_planner::{Nlp, Ocp, Pdg, Rover, Sampler};

/// A random point near the cold start of a random instance: every variable perturbed by
/// a few percent of its scale, the rover's steering kept away from the tan() poles.
fn random_point<P: Ocp>(nlp: &mut Nlp<P>, seed: u64) -> Vec<f64> {
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(seed, 0));
    nlp.set_theta(&theta).unwrap();
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    let mut rng = Sampler::for_sample(seed, 1);
    let (lo, hi) = nlp.w_bounds();
    for j in 0..w.len() {
        let scale =
            if lo[j].is_finite() && hi[j].is_finite() { 0.3 * (hi[j] - lo[j]) } else { 0.05 * w[j].abs().max(1.0) };
        w[j] += rng.uniform(-scale, scale);
        if lo[j].is_finite() && hi[j].is_finite() {
            let margin = 0.05 * (hi[j] - lo[j]);
            w[j] = w[j].clamp(lo[j] + margin, hi[j] - margin);
        }
    }
    w
}

fn step(x: f64) -> f64 {
    1e-6 * x.abs().max(1.0)
}

fn assert_close(what: &str, exact: f64, fd: f64, scale: f64) {
    let tol = 1e-6 * scale.max(1.0) + 1e-6 * exact.abs();
    assert!((exact - fd).abs() <= tol, "{what}: exact {exact:e} vs finite difference {fd:e} (tol {tol:e})");
}

fn check_gradient<P: Ocp>(nlp: &Nlp<P>, w: &[f64]) {
    let mut grad = vec![0.0; nlp.n_w()];
    nlp.objective_gradient(w, &mut grad);
    let scale = grad.iter().fold(0.0_f64, |m, g| m.max(g.abs()));
    let mut x = w.to_vec();
    for j in 0..w.len() {
        let h = step(w[j]);
        x[j] = w[j] + h;
        let fp = nlp.objective(&x);
        x[j] = w[j] - h;
        let fm = nlp.objective(&x);
        x[j] = w[j];
        assert_close(&format!("df/dw[{j}]"), grad[j], (fp - fm) / (2.0 * h), scale);
    }
}

fn dense_jacobian<P: Ocp>(nlp: &Nlp<P>, w: &[f64]) -> Vec<Vec<f64>> {
    let mut values = vec![0.0; nlp.jacobian_nnz()];
    nlp.jacobian_values(w, &mut values);
    let mut dense = vec![vec![0.0; nlp.n_w()]; nlp.n_g()];
    let (rows, cols) = nlp.jacobian_structure();
    for k in 0..values.len() {
        dense[rows[k]][cols[k]] += values[k];
    }
    dense
}

fn check_jacobian<P: Ocp>(nlp: &Nlp<P>, w: &[f64]) {
    let jac = dense_jacobian(nlp, w);
    let (mut gp, mut gm) = (vec![0.0; nlp.n_g()], vec![0.0; nlp.n_g()]);
    let mut x = w.to_vec();
    for j in 0..w.len() {
        let h = step(w[j]);
        x[j] = w[j] + h;
        nlp.constraints(&x, &mut gp);
        x[j] = w[j] - h;
        nlp.constraints(&x, &mut gm);
        x[j] = w[j];
        for i in 0..nlp.n_g() {
            let row_scale = jac[i].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            assert_close(&format!("dg[{i}]/dw[{j}]"), jac[i][j], (gp[i] - gm[i]) / (2.0 * h), row_scale);
        }
    }
}

/// `sigma grad f + J^T lambda`, from the exact first derivatives.
fn lagrangian_gradient<P: Ocp>(nlp: &Nlp<P>, w: &[f64], sigma: f64, lambda: &[f64]) -> Vec<f64> {
    let mut grad = vec![0.0; nlp.n_w()];
    nlp.objective_gradient(w, &mut grad);
    grad.iter_mut().for_each(|g| *g *= sigma);
    let mut values = vec![0.0; nlp.jacobian_nnz()];
    nlp.jacobian_values(w, &mut values);
    let (rows, cols) = nlp.jacobian_structure();
    for k in 0..values.len() {
        grad[cols[k]] += values[k] * lambda[rows[k]];
    }
    grad
}

fn check_hessian<P: Ocp>(nlp: &Nlp<P>, w: &[f64], seed: u64) {
    let mut rng = Sampler::for_sample(seed, 2);
    let sigma = rng.uniform(0.5, 2.0);
    let lambda: Vec<f64> = (0..nlp.n_g()).map(|_| rng.uniform(-3.0, 3.0)).collect();
    let mut values = vec![0.0; nlp.hessian_nnz()];
    nlp.hessian_values(w, sigma, &lambda, &mut values);
    let n = nlp.n_w();
    let mut dense = vec![vec![0.0; n]; n];
    let (rows, cols) = nlp.hessian_structure();
    for k in 0..values.len() {
        assert!(rows[k] >= cols[k], "Hessian entry ({}, {}) is above the diagonal", rows[k], cols[k]);
        dense[rows[k]][cols[k]] += values[k];
        if rows[k] != cols[k] {
            dense[cols[k]][rows[k]] += values[k];
        }
    }
    let mut x = w.to_vec();
    for j in 0..n {
        let h = step(w[j]);
        x[j] = w[j] + h;
        let gp = lagrangian_gradient(nlp, &x, sigma, &lambda);
        x[j] = w[j] - h;
        let gm = lagrangian_gradient(nlp, &x, sigma, &lambda);
        x[j] = w[j];
        for i in 0..n {
            let row_scale = dense[i].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            assert_close(&format!("d2L/dw[{i}]dw[{j}]"), dense[i][j], (gp[i] - gm[i]) / (2.0 * h), row_scale);
        }
    }
}

fn check_all<P: Ocp>(problem: P) {
    let mut nlp = Nlp::new(problem).unwrap();
    for seed in 1..=3 {
        let w = random_point(&mut nlp, seed);
        check_gradient(&nlp, &w);
        check_jacobian(&nlp, &w);
        check_hessian(&nlp, &w, seed);
    }
}

#[test]
fn rover_derivatives_match_finite_differences() {
    check_all(Rover::default());
}

#[test]
fn rendezvous_derivatives_match_finite_differences() {
    check_all(toast_planner::problems::Rendezvous::default());
}

#[test]
fn pdg_derivatives_match_finite_differences() {
    check_all(Pdg::default());
}

#[test]
fn structures_have_no_duplicates_and_grow_linearly() {
    use std::collections::HashSet;
    let nlp = Nlp::new(Rover::default()).unwrap();
    let (r, c) = nlp.jacobian_structure();
    let jac: HashSet<_> = r.iter().zip(c).collect();
    assert_eq!(jac.len(), nlp.jacobian_nnz());
    assert!(r.iter().all(|&i| i < nlp.n_g()) && c.iter().all(|&j| j < nlp.n_w()));
    let (r, c) = nlp.hessian_structure();
    let hess: HashSet<_> = r.iter().zip(c).collect();
    assert_eq!(hess.len(), nlp.hessian_nnz());

    // Half the horizon, about half the nonzeros: the cost is linear in N.
    let short =
        Nlp::new(Rover::new(toast_planner::RoverParams { nodes: 31, final_time: 15.0, ..Default::default() })).unwrap();
    let ratio = nlp.jacobian_nnz() as f64 / short.jacobian_nnz() as f64;
    assert!((1.9..2.1).contains(&ratio), "Jacobian nnz ratio {ratio}");
    let ratio = nlp.hessian_nnz() as f64 / short.hessian_nnz() as f64;
    assert!((1.9..2.1).contains(&ratio), "Hessian nnz ratio {ratio}");
}
