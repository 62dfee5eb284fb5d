//! `toast_rt.Problem` and `toast_rt.Solution`.

use crate::arrays::{In, flat, out_rows, out1, refuse, rows, vector};
use crate::data::PyNormalization;
use crate::problem::{self, Batch, DynProblem, PrimalDual};
use numpy::{PyArray1, PyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyInt, PyString};
use std::collections::HashMap;
use std::sync::{Mutex, MutexGuard};
use toast_planner::ProblemSettings;
use toast_predictor::losses::{LossKind, LossSettings};
use toast_solver::{SolverOptions, WarmOptions};

/// A problem of the registry, built with its settings: its sizes and names, its NLP's
/// functions with exact derivatives, the losses, and IPOPT. Every method that takes
/// `theta` first checks it and retargets the problem at it.
#[pyclass(module = "toast_rt", name = "Problem", frozen)]
pub struct PyProblem {
    inner: Mutex<Box<dyn DynProblem>>,
    info: problem::Info,
}

/// The settings `NAME=VALUE` as the command line's `--set` takes them.
pub fn settings_of(given: Option<&Bound<'_, PyDict>>) -> PyResult<ProblemSettings> {
    let mut items = Vec::new();
    if let Some(d) = given {
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let v: f64 = v.extract().map_err(|_| refuse(format!("setting `{k}` is not a number")))?;
            items.push(format!("{k}={v:?}"));
        }
    }
    ProblemSettings::parse(&items).map_err(|e| refuse(e.to_string()))
}

impl PyProblem {
    /// The problem `name` with `settings`.
    pub fn build(name: &str, settings: &ProblemSettings) -> PyResult<Self> {
        let inner = problem::build(name, settings).map_err(refuse)?;
        Ok(Self::from_inner(inner))
    }

    fn from_inner(inner: Box<dyn DynProblem>) -> Self {
        let info = inner.info().clone();
        Self { inner: Mutex::new(inner), info }
    }

    /// The problem's working state, for one call.
    pub fn lock(&self) -> PyResult<MutexGuard<'_, Box<dyn DynProblem>>> {
        // A poisoned lock means a panic inside a call: a bug, reported as one.
        self.inner.lock().map_err(|_| refuse("an earlier call on this problem panicked (a bug in toast-rt)"))
    }

    /// A copy with working memory of its own (for a call that releases the GIL).
    pub fn fork(&self) -> PyResult<Box<dyn DynProblem>> {
        Ok(self.lock()?.boxed_clone())
    }

    /// The problem's description.
    pub fn info(&self) -> &problem::Info {
        &self.info
    }

    fn name(&self) -> &'static str {
        self.info.name
    }

    fn theta(&self, a: &In<'_>) -> PyResult<Vec<f64>> {
        vector(a, self.name(), "theta", self.info.layout.n_theta)
    }

    fn w(&self, a: &In<'_>) -> PyResult<Vec<f64>> {
        vector(a, self.name(), "w", self.info.layout.n_w)
    }

    /// The controls `u_0 .. u_{N-2}`, checked before they are copied.
    fn controls(&self, a: &In<'_>) -> PyResult<Vec<f64>> {
        vector(a, self.name(), "controls", self.info.map.n_controls())
    }

    /// A vector of w's length, checked before it is copied.
    fn w_sized(&self, a: &In<'_>, what: &str) -> PyResult<Vec<f64>> {
        vector(a, self.name(), what, self.info.layout.n_w)
    }

    /// A vector of g's length, checked before it is copied.
    fn g_sized(&self, a: &In<'_>, what: &str) -> PyResult<Vec<f64>> {
        vector(a, self.name(), what, self.info.layout.n_g)
    }

    fn point(&self, w: &In<'_>, lam: &In<'_>, nu: &In<'_>) -> PyResult<PrimalDual> {
        let n = &self.info.layout;
        Ok((self.w(w)?, vector(lam, self.name(), "lam", n.n_g)?, vector(nu, self.name(), "nu", n.n_w)?))
    }
}

fn ref3(p: &PrimalDual) -> (&[f64], &[f64], &[f64]) {
    (&p.0, &p.1, &p.2)
}

type Arr<'py> = Bound<'py, PyArray1<f64>>;

#[pymethods]
impl PyProblem {
    /// `Problem(name, **settings)`: the registry's problem `name` with its settings (the
    /// command line's `--set NAME=VALUE`; any not given at their defaults).
    #[new]
    #[pyo3(signature = (name, **settings))]
    fn new(name: &str, settings: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self::build(name, &settings_of(settings)?)
    }

    fn __repr__(&self) -> String {
        let l = &self.info.layout;
        format!(
            "Problem('{}', {}: nx {}, nu {}, N {}; theta {}, w {}, g {})",
            self.info.name, self.info.settings, l.nx, l.nu, l.nodes, l.n_theta, l.n_w, l.n_g
        )
    }

    /// Its registry name.
    #[getter]
    fn get_name(&self) -> &'static str {
        self.info.name
    }
    /// Its settings, every declared one (defaults included).
    #[getter]
    fn settings(&self) -> HashMap<String, f64> {
        self.info.settings.iter().map(|(k, v)| (k.to_owned(), v)).collect()
    }
    /// States per node.
    #[getter]
    fn nx(&self) -> usize {
        self.info.layout.nx
    }
    /// Controls per interval.
    #[getter]
    fn nu(&self) -> usize {
        self.info.layout.nu
    }
    /// Nodes N (N - 1 control intervals).
    #[getter]
    fn nodes(&self) -> usize {
        self.info.layout.nodes
    }
    /// Length of theta.
    #[getter]
    fn n_theta(&self) -> usize {
        self.info.layout.n_theta
    }
    /// Length of w (and nu).
    #[getter]
    fn n_w(&self) -> usize {
        self.info.layout.n_w
    }
    /// Length of g (and lambda).
    #[getter]
    fn n_g(&self) -> usize {
        self.info.layout.n_g
    }
    /// Length of the controls `u_0 .. u_{N-2}`.
    #[getter]
    fn n_controls(&self) -> usize {
        self.info.map.n_controls()
    }
    /// Length of a prediction vector: controls, lambda, nu.
    #[getter]
    fn n_pred(&self) -> usize {
        self.info.map.n_pred()
    }
    /// Names of theta's elements.
    #[getter]
    fn theta_names(&self) -> Vec<String> {
        self.info.layout.theta_names.clone()
    }
    /// Names of a node's states.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.info.layout.state_names.clone()
    }
    /// Names of an interval's controls.
    #[getter]
    fn control_names(&self) -> Vec<String> {
        self.info.layout.control_names.clone()
    }
    /// The constraint blocks: `(name, first row, rows, ...)` as in a dataset's layout.
    #[getter]
    fn blocks(&self) -> Vec<(String, usize, usize, usize, usize)> {
        self.info.layout.blocks.clone()
    }
    /// The network output layout: `(steps, width)`; output `s * width + j` is slot `j` of step `s`.
    #[getter]
    fn output_shape(&self) -> (usize, usize) {
        (self.info.map.steps, self.info.map.width)
    }
    /// For each prediction element, the network output it is read from.
    #[getter]
    fn slot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        out1(py, self.info.map.slot.iter().map(|&s| s as u64).collect())
    }
    /// For each prediction element, the sign a dual-feasible multiplier has (+1, -1; 0: free).
    #[getter]
    fn dual_signs<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.info.dual_signs.clone())
    }
    /// `(w_L, w_U, g_L, g_U)`: the simple bounds and the constraint rows' bounds.
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> (Arr<'py>, Arr<'py>, Arr<'py>, Arr<'py>) {
        let [a, b, c, d] = self.info.bounds.clone();
        (out1(py, a), out1(py, b), out1(py, c), out1(py, d))
    }

    /// `n` parameter vectors, rows `first .. first + n` of the seed's draws (what
    /// `toast-solver sample --seed SEED --first FIRST --count n` writes), shape `[n, n_theta]`.
    #[pyo3(signature = (seed, n, first = 0))]
    fn sample<'py>(&self, py: Python<'py>, seed: u64, n: usize, first: u64) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let width = self.info.layout.n_theta;
        if n.checked_mul(width).is_none_or(|k| k > MAX_SAMPLED_NUMBERS) {
            return Err(refuse(format!("sample: {n} draws of {width} numbers are too many at once")));
        }
        let v = self.lock()?.sample(seed, first, n);
        out_rows(py, v, width, false)
    }

    /// The problem's cold start `w` for theta (the SPEC's straight line).
    fn cold_start<'py>(&self, py: Python<'py>, theta: In<'py>) -> PyResult<Arr<'py>> {
        let t = self.theta(&theta)?;
        Ok(out1(py, self.lock()?.cold_start(&t).map_err(refuse)?))
    }

    /// `w` rolled out from theta's initial state with `controls` (clipped to their bounds).
    fn rollout<'py>(&self, py: Python<'py>, theta: In<'py>, controls: In<'py>) -> PyResult<Arr<'py>> {
        let (t, u) = (self.theta(&theta)?, self.controls(&controls)?);
        Ok(out1(py, self.lock()?.rollout(&t, &u).map_err(refuse)?))
    }

    /// The gradient with respect to `controls` of a function of their rollout whose
    /// gradient with respect to `w` is `grad_w` (zero where a control is clipped).
    fn rollout_vjp<'py>(
        &self,
        py: Python<'py>,
        theta: In<'py>,
        controls: In<'py>,
        grad_w: In<'py>,
    ) -> PyResult<Arr<'py>> {
        let (t, u, g) = (self.theta(&theta)?, self.controls(&controls)?, self.w_sized(&grad_w, "grad_w")?);
        Ok(out1(py, self.lock()?.rollout_vjp(&t, &u, &g).map_err(refuse)?))
    }

    /// The objective `f(w)`.
    fn objective(&self, theta: In<'_>, w: In<'_>) -> PyResult<f64> {
        let (t, w) = (self.theta(&theta)?, self.w(&w)?);
        Ok(self.lock()?.objective(&t, &w).map_err(refuse)?.0)
    }

    /// The gradient of the objective, `grad f(w)` (its vector-Jacobian product with 1).
    fn objective_gradient<'py>(&self, py: Python<'py>, theta: In<'py>, w: In<'py>) -> PyResult<Arr<'py>> {
        let (t, w) = (self.theta(&theta)?, self.w(&w)?);
        Ok(out1(py, self.lock()?.objective(&t, &w).map_err(refuse)?.1))
    }

    /// The constraint residuals `g(w)` (rows in SPEC order; bounds in `bounds`).
    fn constraints<'py>(&self, py: Python<'py>, theta: In<'py>, w: In<'py>) -> PyResult<Arr<'py>> {
        let (t, w) = (self.theta(&theta)?, self.w(&w)?);
        Ok(out1(py, self.lock()?.constraints(&t, &w).map_err(refuse)?))
    }

    /// The vector-Jacobian product `J(w)^T v` of the constraints (`v` of length n_g).
    fn constraints_vjp<'py>(&self, py: Python<'py>, theta: In<'py>, w: In<'py>, v: In<'py>) -> PyResult<Arr<'py>> {
        let (t, w, v) = (self.theta(&theta)?, self.w(&w)?, self.g_sized(&v, "v")?);
        Ok(out1(py, self.lock()?.constraints_vjp(&t, &w, &v).map_err(refuse)?))
    }

    /// The Jacobian-vector product `J(w) v` of the constraints (`v` of length n_w).
    fn constraints_jvp<'py>(&self, py: Python<'py>, theta: In<'py>, w: In<'py>, v: In<'py>) -> PyResult<Arr<'py>> {
        let (t, w, v) = (self.theta(&theta)?, self.w(&w)?, self.w_sized(&v, "v")?);
        Ok(out1(py, self.lock()?.constraints_jvp(&t, &w, &v).map_err(refuse)?))
    }

    /// The largest excess of any constraint row or variable over its bounds.
    fn violation(&self, theta: In<'_>, w: In<'_>) -> PyResult<f64> {
        let (t, w) = (self.theta(&theta)?, self.w(&w)?);
        self.lock()?.violation(&t, &w).map_err(refuse)
    }

    /// `L(w, lam, nu) = f + sum lam_i (g_i - b_i) + sum nu_j (w_j - c_j)`, each bound
    /// chosen by the multiplier's sign (the losses' Lagrangian, SPEC section 1).
    fn lagrangian(&self, theta: In<'_>, w: In<'_>, lam: In<'_>, nu: In<'_>) -> PyResult<f64> {
        let (t, p) = (self.theta(&theta)?, self.point(&w, &lam, &nu)?);
        self.lock()?.lagrangian(&t, ref3(&p)).map_err(refuse)
    }

    /// `(dL/dw, dL/dlam, dL/dnu)`: the exact gradient of `lagrangian`, as the Lagrangian
    /// losses differentiate it.
    fn lagrangian_derivatives<'py>(
        &self,
        py: Python<'py>,
        theta: In<'py>,
        w: In<'py>,
        lam: In<'py>,
        nu: In<'py>,
    ) -> PyResult<(Arr<'py>, Arr<'py>, Arr<'py>)> {
        let (t, p) = (self.theta(&theta)?, self.point(&w, &lam, &nu)?);
        let (a, b, c) = self.lock()?.lagrangian_derivatives(&t, ref3(&p)).map_err(refuse)?;
        Ok((out1(py, a), out1(py, b), out1(py, c)))
    }

    /// `grad_w L = grad f + J^T lam + nu`, the stationarity residual (zero at an
    /// optimum; the `lagrangian-grad` loss's term).
    fn lagrangian_gradient<'py>(
        &self,
        py: Python<'py>,
        theta: In<'py>,
        w: In<'py>,
        lam: In<'py>,
        nu: In<'py>,
    ) -> PyResult<Arr<'py>> {
        let (t, p) = (self.theta(&theta)?, self.point(&w, &lam, &nu)?);
        Ok(out1(py, self.lock()?.lagrangian_gradient(&t, ref3(&p)).map_err(refuse)?))
    }

    /// `H v`, `H` the Hessian of `sigma f + lam^T g` at w.
    #[pyo3(signature = (theta, w, lam, v, sigma = 1.0))]
    fn hessian_vector_product<'py>(
        &self,
        py: Python<'py>,
        theta: In<'py>,
        w: In<'py>,
        lam: In<'py>,
        v: In<'py>,
        sigma: f64,
    ) -> PyResult<Arr<'py>> {
        let (t, w, l, v) = (self.theta(&theta)?, self.w(&w)?, self.g_sized(&lam, "lam")?, self.w_sized(&v, "v")?);
        Ok(out1(py, self.lock()?.hessian_vector_product(&t, &w, sigma, &l, &v).map_err(refuse)?))
    }

    /// `(theta, w, lam, nu)` moved into theta's canonical frame (the problem's symmetry;
    /// what a model with `frame` true is trained on). theta is the world's.
    fn to_frame<'py>(
        &self,
        py: Python<'py>,
        theta: In<'py>,
        w: In<'py>,
        lam: In<'py>,
        nu: In<'py>,
    ) -> PyResult<(Arr<'py>, Arr<'py>, Arr<'py>, Arr<'py>)> {
        let (t, p) = (self.theta(&theta)?, self.point(&w, &lam, &nu)?);
        let (t, (w, l, n)) = self.lock()?.move_to_frame(&t, ref3(&p), true).map_err(refuse)?;
        Ok((out1(py, t), out1(py, w), out1(py, l), out1(py, n)))
    }

    /// `(w, lam, nu)` moved from the canonical frame of the world's theta back to the world.
    #[allow(clippy::wrong_self_convention)] // Python's name, the inverse of `to_frame`
    fn from_frame<'py>(
        &self,
        py: Python<'py>,
        theta: In<'py>,
        w: In<'py>,
        lam: In<'py>,
        nu: In<'py>,
    ) -> PyResult<(Arr<'py>, Arr<'py>, Arr<'py>)> {
        let (t, p) = (self.theta(&theta)?, self.point(&w, &lam, &nu)?);
        let (_, (w, l, n)) = self.lock()?.move_to_frame(&t, ref3(&p), false).map_err(refuse)?;
        Ok((out1(py, w), out1(py, l), out1(py, n)))
    }

    /// A prediction vector (or rows of them) split into `(controls, lam, nu)`.
    fn split_prediction<'py>(&self, py: Python<'py>, pred: In<'py>) -> PyResult<(Rows<'py>, Rows<'py>, Rows<'py>)> {
        let m = &self.info.map;
        let (v, _, one) = rows(&pred, self.name(), "pred", m.n_pred())?;
        let (nc, ng) = (m.n_controls(), m.n_g);
        let (mut u, mut l, mut n) = (Vec::new(), Vec::new(), Vec::new());
        for row in v.chunks(m.n_pred()) {
            u.extend_from_slice(&row[..nc]);
            l.extend_from_slice(&row[nc..nc + ng]);
            n.extend_from_slice(&row[nc + ng..]);
        }
        Ok((out_rows(py, u, nc, one)?, out_rows(py, l, ng, one)?, out_rows(py, n, m.n_pred() - nc - ng, one)?))
    }

    /// The output normalization fit on training samples as the trainer fits it (rows of
    /// theta, w, lam, nu in the frame the network sees; multipliers clipped to
    /// `[-dual_clip, dual_clip]` first when given).
    #[pyo3(signature = (theta, w, lam, nu, dual_clip = None))]
    fn fit_normalization(
        &self,
        theta: In<'_>,
        w: In<'_>,
        lam: In<'_>,
        nu: In<'_>,
        dual_clip: Option<f64>,
    ) -> PyResult<PyNormalization> {
        let l = &self.info.layout;
        let (t, r, _) = rows(&theta, self.name(), "theta", l.n_theta)?;
        let (w, rw, _) = rows(&w, self.name(), "w", l.n_w)?;
        let (lm, rl, _) = rows(&lam, self.name(), "lam", l.n_g)?;
        let (n, rn, _) = rows(&nu, self.name(), "nu", l.n_w)?;
        if r == 0 || [rw, rl, rn] != [r, r, r] {
            return Err(refuse(format!(
                "theta, w, lam and nu need the same number of rows, at least one: {r}, {rw}, {rl}, {rn}"
            )));
        }
        let samples: Vec<_> = (0..r)
            .map(|k| {
                (
                    &t[k * l.n_theta..(k + 1) * l.n_theta],
                    &w[k * l.n_w..(k + 1) * l.n_w],
                    &lm[k * l.n_g..(k + 1) * l.n_g],
                    &n[k * l.n_w..(k + 1) * l.n_w],
                )
            })
            .collect();
        let dual_clip = checked_dual_clip(dual_clip)?;
        Ok(PyNormalization::from(self.lock()?.fit_normalization(&samples, dual_clip)))
    }

    /// The training target of an optimum: `(pred, l_star)`, its controls and
    /// multipliers as a prediction vector (multipliers clipped to `[-dual_clip,
    /// dual_clip]` when given) and `L*`, as the trainer makes them.
    #[pyo3(signature = (theta, w, lam, nu, dual_clip = None))]
    fn target<'py>(
        &self,
        py: Python<'py>,
        theta: In<'py>,
        w: In<'py>,
        lam: In<'py>,
        nu: In<'py>,
        dual_clip: Option<f64>,
    ) -> PyResult<(Arr<'py>, f64)> {
        let (t, p) = (self.theta(&theta)?, self.point(&w, &lam, &nu)?);
        let dual_clip = checked_dual_clip(dual_clip)?;
        let (pred, l_star) = self.lock()?.target(&t, ref3(&p), dual_clip).map_err(refuse)?;
        Ok((out1(py, pred), l_star))
    }

    /// The mean loss of a batch, as `toast-predictor train` computes it, and its exact
    /// gradient with respect to `pred` (the gradient of the mean: each row is the
    /// sample's gradient over the batch size). `kind`: mse, primal-mse, lagrangian,
    /// lagrangian-grad, lagrangian-mse. Rows of theta, pred, target_pred, target_w and
    /// `l_star` per sample (a single sample may be given as vectors and a float).
    #[pyo3(signature = (kind, normalization, theta, pred, target_pred, target_w, l_star, beta_l = 0.1, beta_grad = 0.01, l_unit = 1.0))]
    #[allow(clippy::too_many_arguments)] // the loss's inputs, each of its own kind
    fn loss<'py>(
        &self,
        py: Python<'py>,
        kind: &str,
        normalization: &PyNormalization,
        theta: In<'py>,
        pred: In<'py>,
        target_pred: In<'py>,
        target_w: In<'py>,
        l_star: In<'py>,
        beta_l: f64,
        beta_grad: f64,
        l_unit: f64,
    ) -> PyResult<(f64, Bound<'py, PyArrayDyn<f64>>)> {
        let kind: LossKind = kind.parse().map_err(refuse)?;
        for (name, x) in [("beta_l", beta_l), ("beta_grad", beta_grad), ("l_unit", l_unit)] {
            if !x.is_finite() || x < 0.0 || (name == "l_unit" && x == 0.0) {
                return Err(refuse(format!("{name} = {x} is not a finite number >= 0 (l_unit: > 0)")));
            }
        }
        let settings = LossSettings { kind, beta_l, beta_grad, l_unit };
        let (m, l) = (&self.info.map, &self.info.layout);
        let name = self.name();
        let (theta, r, _) = rows(&theta, name, "theta", l.n_theta)?;
        let (pred, rp, one) = rows(&pred, name, "pred", m.n_pred())?;
        let (target_pred, rt, _) = rows(&target_pred, name, "target_pred", m.n_pred())?;
        let (target_w, rw, _) = rows(&target_w, name, "target_w", l.n_w)?;
        if l_star.ndim() > 1 {
            return Err(refuse(format!(
                "l_star must be a number or one-dimensional, not of shape {:?}",
                l_star.shape()
            )));
        }
        let l_star = flat(&l_star);
        if [rp, rt, rw, l_star.len()] != [r, r, r, r] {
            return Err(refuse(format!(
                "theta, pred, target_pred, target_w and l_star need one row per sample: {r}, {rp}, {rt}, {rw}, {}",
                l_star.len()
            )));
        }
        let norm = normalization.get();
        let batch = Batch {
            settings,
            norm,
            theta: &theta,
            pred: &pred,
            target_pred: &target_pred,
            target_w: &target_w,
            l_star: &l_star,
        };
        // The lock is taken and released without the GIL: a thread holding the GIL and
        // waiting for this problem's lock would otherwise keep this call from ending.
        let inner = &self.inner;
        let (value, grad) = py
            .detach(|| match inner.lock() {
                Ok(mut guard) => guard.batch_loss(&batch),
                Err(_) => Err("an earlier call on this problem panicked (a bug in toast-rt)".to_string()),
            })
            .map_err(refuse)?;
        Ok((value, out_rows(py, grad, m.n_pred(), one)?))
    }

    /// One IPOPT solve of theta, cold or from `warm` = `(w, lam, nu)` (or a `Solution`),
    /// with a solver built for it: the iterations and optimum of `toast-solver solve`
    /// with the same options. `ipopt`: any other IPOPT option by name (a float is set
    /// as a Number, an int as an Integer, a str as a String option). The GIL is released
    /// while IPOPT runs.
    #[pyo3(signature = (theta, warm = None, *, tol = 1e-8, max_iter = 3000, mu_init = None, cold_mu_init = None, linear_solver = None, print_level = 0, max_solve_ms = None, fresh_setup = false, ipopt = None))]
    #[allow(clippy::too_many_arguments)] // `toast-solver solve`'s flags, each of its own kind
    fn solve(
        &self,
        py: Python<'_>,
        theta: In<'_>,
        warm: Option<&Bound<'_, PyAny>>,
        tol: f64,
        max_iter: u32,
        mu_init: Option<f64>,
        cold_mu_init: Option<f64>,
        linear_solver: Option<String>,
        print_level: u8,
        max_solve_ms: Option<f64>,
        fresh_setup: bool,
        ipopt: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PySolution> {
        let t = self.theta(&theta)?;
        let warm = match warm {
            None => None,
            Some(obj) => Some(self.warm_of(obj)?),
        };
        if let Some(ms) = max_solve_ms
            && !(ms.is_finite() && ms > 0.0)
        {
            return Err(refuse(format!("max_solve_ms = {ms} is not a positive number of milliseconds")));
        }
        let defaults = WarmOptions::default();
        let mut options = SolverOptions {
            tol,
            max_iter,
            linear_solver: linear_solver.unwrap_or_else(|| toast_solver::DEFAULT_LINEAR_SOLVER.into()),
            kkt_static_regularization: None,
            print_level,
            cold_mu_init,
            warm: WarmOptions { mu_init: mu_init.unwrap_or(defaults.mu_init), ..defaults },
            max_wall_time_s: max_solve_ms.map(|ms| ms / 1e3),
            extra: ipopt_options(ipopt)?,
            keep_structure: !fresh_setup,
            elastic: false,
        };
        if warm.is_none() {
            // One cold solve: mu_init is its barrier start (as `toast-solver solve`).
            options.cold_mu_init = mu_init.or(cold_mu_init);
        }
        let problem = self.fork()?;
        let solution = py.detach(move || problem.solve(options, &t, warm)).map_err(refuse)?;
        Ok(PySolution { s: solution })
    }
}

/// Rows of a result: a vector or a `[rows, width]` array.
type Rows<'py> = Bound<'py, PyArrayDyn<f64>>;

/// The most numbers `sample` draws in one call (2 GB of them).
const MAX_SAMPLED_NUMBERS: usize = 1 << 28;

/// A clip of the multipliers: a finite number >= 0, or none.
fn checked_dual_clip(dual_clip: Option<f64>) -> PyResult<Option<f64>> {
    match dual_clip {
        Some(c) if !(c.is_finite() && c >= 0.0) => {
            Err(refuse(format!("dual_clip must be a finite number >= 0 or None, not {c}")))
        }
        c => Ok(c),
    }
}

impl PyProblem {
    /// A warm start from `(w, lam, nu)` or a `Solution`.
    fn warm_of(&self, obj: &Bound<'_, PyAny>) -> PyResult<PrimalDual> {
        if let Ok(s) = obj.cast::<PySolution>() {
            let s = &s.get().s;
            return Ok((s.w.clone(), s.lambda.clone(), s.nu.clone()));
        }
        let (w, lam, nu): (In<'_>, In<'_>, In<'_>) =
            obj.extract().map_err(|_| refuse("warm must be a Solution or a tuple (w, lam, nu) of arrays"))?;
        let p = self.point(&w, &lam, &nu);
        // The refusal's message, without its type's name.
        p.map_err(|e| refuse(format!("warm start: {}", e.value(obj.py()))))
    }
}

/// IPOPT options by name, as `toast-solver --ipopt NAME=VALUE` takes them.
fn ipopt_options(given: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, String)>> {
    let mut out = Vec::new();
    let Some(d) = given else { return Ok(out) };
    for (k, v) in d.iter() {
        let k: String = k.extract()?;
        let value = if v.is_instance_of::<PyString>() {
            v.extract::<String>()?
        } else if v.is_instance_of::<PyInt>() && !v.is_instance_of::<pyo3::types::PyBool>() {
            v.extract::<i64>()?.to_string()
        } else if v.is_instance_of::<PyFloat>() {
            // Debug formatting keeps a decimal point (1.0, 1e-6): a Number option.
            format!("{:?}", v.extract::<f64>()?)
        } else {
            return Err(refuse(format!("IPOPT option `{k}`: give a str, int or float")));
        };
        out.push((k, value));
    }
    Ok(out)
}

/// How an IPOPT solve ended and its primal-dual point.
#[pyclass(module = "toast_rt", name = "Solution", frozen)]
pub struct PySolution {
    s: toast_solver::Solution,
}

#[pymethods]
impl PySolution {
    fn __repr__(&self) -> String {
        format!(
            "Solution({}, {} iterations, cost {:.6e}, {:.3} ms)",
            self.s.status,
            self.s.iterations,
            self.s.cost,
            self.s.solve_time.as_secs_f64() * 1e3
        )
    }
    /// IPOPT's status, as `toast-solver solve` writes it (`Solve_Succeeded`, ...).
    #[getter]
    fn status(&self) -> String {
        self.s.status.to_string()
    }
    /// Whether the status counts as solved (toast-rt's one rule).
    #[getter]
    fn success(&self) -> bool {
        self.s.status.is_success()
    }
    /// The objective at `w`.
    #[getter]
    fn cost(&self) -> f64 {
        self.s.cost
    }
    /// IPOPT iterations.
    #[getter]
    fn iterations(&self) -> usize {
        self.s.iterations
    }
    /// Wall time inside IPOPT, seconds.
    #[getter]
    fn solve_time_s(&self) -> f64 {
        self.s.solve_time.as_secs_f64()
    }
    /// The largest excess of any row or variable over its bounds at `w`.
    #[getter]
    fn violation(&self) -> f64 {
        self.s.violation
    }
    /// The primal point.
    #[getter]
    fn w<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.s.w.clone())
    }
    /// The constraint multipliers.
    #[getter]
    fn lam<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.s.lambda.clone())
    }
    /// The bound multipliers.
    #[getter]
    fn nu<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.s.nu.clone())
    }
    /// The solution file JSON (SPEC.md section 5) `toast-solver solve` prints, usable as
    /// its `--warm`.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.s.to_file()).map_err(|e| refuse(e.to_string()))
    }
}
