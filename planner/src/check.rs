//! Checks of a problem's exact derivatives: the checklist of docs/your-problem.md, in one
//! call from a test of your own crate.
//!
//! ```ignore
//! #[test]
//! fn derivatives() {
//!     toast_planner::check::derivatives(my_crate::MyProblem::default()).unwrap();
//! }
//! ```
//!
//! [`derivatives`] compares the gradient of the objective, the Jacobian of the
//! constraints and the Hessian of the Lagrangian that [`Nlp`] computes (dual numbers on
//! the detected sparsity) with central finite differences of the functions themselves,
//! entry by entry over the dense matrices, at random points near the cold start of
//! random instances: an entry missing from the detected sparsity (a branch in a function,
//! a block reading outside its node's window) shows up as a mismatch as much as a wrong
//! value does. It returns what it compared, or an error that names the worst mismatch:
//! the row (block, row, node) and the variable (state or control, node).
//! `toast-lab check --problem NAME` runs it with the rest of the checklist.

use crate::{BuildError, Layout, Nlp, Ocp, Sampler, ThetaError};
use std::fmt;

/// The sampling seeds of the points [`derivatives`] checks (one point per seed).
pub const DEFAULT_SEEDS: [u64; 3] = [1, 2, 3];

/// The relative tolerance of an entry: `|exact - fd| <= TOLERANCE * (max(scale, 1) +
/// |exact|)`, the scale being the largest exact entry of its row (of the gradient, for
/// the gradient).
pub const TOLERANCE: f64 = 1e-6;

/// One compared entry: the worst of a check.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Which derivative, with its row and variable named
    /// (`dg[12]/dw[40]: block obstacle row 0 at node 4, by x at node 4`).
    pub what: String,
    /// The seed of the point it was compared at.
    pub seed: u64,
    /// The exact value ([`Nlp`]'s).
    pub exact: f64,
    /// The central finite difference.
    pub finite_difference: f64,
    /// What the difference may be.
    pub tolerance: f64,
}

impl Entry {
    /// `|exact - finite difference| / tolerance`: above 1 is a mismatch (infinite where a
    /// value is not finite).
    pub fn ratio(&self) -> f64 {
        let r = (self.exact - self.finite_difference).abs() / self.tolerance;
        if r.is_nan() { f64::INFINITY } else { r }
    }
}

impl fmt::Display for Entry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: exact {:e} vs finite difference {:e} (tolerance {:.1e}, {:.3} of it) at the point of seed {}",
            self.what,
            self.exact,
            self.finite_difference,
            self.tolerance,
            self.ratio(),
            self.seed
        )
    }
}

/// What [`derivatives`] compared.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivativeReport {
    /// The problem's name.
    pub problem: &'static str,
    /// The seeds of the points compared at.
    pub seeds: Vec<u64>,
    /// Entries compared (gradient, Jacobian and Hessian, dense, over every point).
    pub compared: usize,
    /// Entries beyond their tolerance.
    pub mismatches: usize,
    /// The entry of largest [`Entry::ratio`] (none where nothing was compared).
    pub worst: Option<Entry>,
}

impl fmt::Display for DerivativeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let points = self.seeds.len();
        if self.mismatches == 0 {
            write!(
                f,
                "{}: {} derivative entries at {points} points match central finite differences",
                self.problem, self.compared
            )?;
            if let Some(w) = &self.worst {
                write!(f, " (the nearest to its tolerance at {:.3} of it: {})", w.ratio(), w.what)?;
            }
            Ok(())
        } else {
            write!(
                f,
                "{}: {} of {} derivative entries at {points} points differ from central finite differences",
                self.problem, self.mismatches, self.compared
            )?;
            if let Some(w) = &self.worst {
                write!(f, "; the worst: {w}")?;
            }
            Ok(())
        }
    }
}

/// Why a derivative check failed.
///
/// Its `Debug` is its message, so that `check::derivatives(p).unwrap()` in a test, or a
/// test returning `Result<_, CheckError>`, prints the worst mismatch in words.
#[derive(thiserror::Error)]
pub enum CheckError {
    /// The problem cannot be transcribed.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// A parameter vector the problem's own sampler drew is refused.
    #[error("the sample of seed {seed}: {source}")]
    Theta {
        /// Its seed.
        seed: u64,
        /// Why.
        source: ThetaError,
    },
    /// The detected Hessian structure is not a lower triangle.
    #[error("{0}")]
    Structure(String),
    /// Some entries differ from their finite differences; the report names the worst.
    #[error("{0}")]
    Mismatch(Box<DerivativeReport>),
}

impl fmt::Debug for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// Checks every exact derivative of `problem` against central finite differences at the
/// points of [`DEFAULT_SEEDS`] ([`derivatives_at`]).
pub fn derivatives<P: Ocp>(problem: P) -> Result<DerivativeReport, CheckError> {
    derivatives_at(problem, &DEFAULT_SEEDS)
}

/// Checks every exact derivative of `problem` against central finite differences at one
/// point per seed: the problem's sample of the seed, and near its cold start every
/// variable moved at random by up to 30% of its bounds' range (kept 5% inside them) or
/// 5% of its magnitude where it has no two bounds. Compares the dense gradient, Jacobian
/// and Hessian of the Lagrangian (random objective factor and multipliers), entry by
/// entry, each within [`TOLERANCE`]. Costs `2 n_w` evaluations of the objective, of the
/// constraints and of the Lagrangian's gradient per point (the three shipped problems,
/// up to 906 variables, take 0.35 s together in the test profile).
pub fn derivatives_at<P: Ocp>(problem: P, seeds: &[u64]) -> Result<DerivativeReport, CheckError> {
    let mut nlp = Nlp::new(problem)?;
    let mut check = Compare { names: Names::of(&nlp), compared: 0, mismatches: 0, worst: None, seed: 0 };
    for &seed in seeds {
        check.seed = seed;
        let w = random_point(&mut nlp, seed)?;
        check_gradient(&nlp, &w, &mut check);
        check_jacobian(&nlp, &w, &mut check);
        check_hessian(&nlp, &w, seed, &mut check)?;
    }
    let report = DerivativeReport {
        problem: nlp.problem().name(),
        seeds: seeds.to_vec(),
        compared: check.compared,
        mismatches: check.mismatches,
        worst: check.worst,
    };
    if report.mismatches > 0 { Err(CheckError::Mismatch(Box::new(report))) } else { Ok(report) }
}

/// The names of the rows and variables, for the report.
struct Names {
    layout: Layout,
    states: Vec<String>,
    controls: Vec<String>,
    /// `(first row, rows a node, first node, name)` of each block, in row order.
    blocks: Vec<(usize, usize, usize, &'static str)>,
}

impl Names {
    fn of<P: Ocp>(nlp: &Nlp<P>) -> Self {
        let p = nlp.problem();
        let layout = nlp.layout();
        let name = |names: &[&str], i: usize, kind: &str| names.get(i).map_or(format!("{kind} {i}"), |s| s.to_string());
        Self {
            layout,
            states: (0..layout.nx).map(|i| name(p.state_names(), i, "state")).collect(),
            controls: (0..layout.nu).map(|i| name(p.control_names(), i, "control")).collect(),
            blocks: nlp.blocks().iter().map(|b| (b.row_offset, b.rows, b.nodes.start, b.name)).collect(),
        }
    }

    /// `x at node 3`.
    fn variable(&self, j: usize) -> String {
        let stride = self.layout.nx + self.layout.nu;
        let (t, k) = (j / stride, j % stride);
        if k < self.layout.nx {
            format!("{} at node {t}", self.states[k])
        } else {
            format!("{} at node {t}", self.controls[k - self.layout.nx])
        }
    }

    /// `block obstacle row 0 at node 4`.
    fn row(&self, i: usize) -> String {
        match self.blocks.iter().rev().find(|b| b.0 <= i) {
            Some(&(offset, rows, first, name)) if rows > 0 => {
                let k = i - offset;
                format!("block {name} row {} at node {}", k % rows, first + k / rows)
            }
            _ => format!("row {i}"),
        }
    }
}

/// The running comparison.
struct Compare {
    names: Names,
    compared: usize,
    mismatches: usize,
    worst: Option<Entry>,
    seed: u64,
}

impl Compare {
    /// Compares one entry; `what` is only called for the worst so far.
    fn entry(&mut self, exact: f64, fd: f64, scale: f64, what: impl FnOnce(&Names) -> String) {
        let tolerance = TOLERANCE * scale.max(1.0) + TOLERANCE * exact.abs();
        let diff = (exact - fd).abs();
        self.compared += 1;
        // NaN compares false: a value that is not finite is a mismatch.
        let within = diff <= tolerance;
        if !within {
            self.mismatches += 1;
        }
        let ratio = if diff.is_nan() { f64::INFINITY } else { diff / tolerance };
        if self.worst.as_ref().is_none_or(|w| ratio > w.ratio()) {
            let what = what(&self.names);
            self.worst = Some(Entry { what, seed: self.seed, exact, finite_difference: fd, tolerance });
        }
    }
}

/// A random point near the cold start of the problem's sample of `seed`.
fn random_point<P: Ocp>(nlp: &mut Nlp<P>, seed: u64) -> Result<Vec<f64>, CheckError> {
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(seed, 0));
    nlp.set_theta(&theta).map_err(|source| CheckError::Theta { seed, source })?;
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    let mut rng = Sampler::for_sample(seed, 1);
    let (lo, hi) = nlp.w_bounds();
    for j in 0..w.len() {
        let two = lo[j].is_finite() && hi[j].is_finite();
        let scale = if two { 0.3 * (hi[j] - lo[j]) } else { 0.05 * w[j].abs().max(1.0) };
        w[j] += rng.uniform(-scale, scale);
        if two {
            let margin = 0.05 * (hi[j] - lo[j]);
            w[j] = w[j].clamp(lo[j] + margin, hi[j] - margin);
        }
    }
    Ok(w)
}

/// The finite-difference step of a variable at `x`.
fn step(x: f64) -> f64 {
    1e-6 * x.abs().max(1.0)
}

fn largest(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

fn check_gradient<P: Ocp>(nlp: &Nlp<P>, w: &[f64], check: &mut Compare) {
    let mut grad = vec![0.0; nlp.n_w()];
    nlp.objective_gradient(w, &mut grad);
    let scale = largest(&grad);
    let mut x = w.to_vec();
    for j in 0..w.len() {
        let h = step(w[j]);
        x[j] = w[j] + h;
        let fp = nlp.objective(&x);
        x[j] = w[j] - h;
        let fm = nlp.objective(&x);
        x[j] = w[j];
        check.entry(grad[j], (fp - fm) / (2.0 * h), scale, |n| format!("df/dw[{j}], by {}", n.variable(j)));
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

fn check_jacobian<P: Ocp>(nlp: &Nlp<P>, w: &[f64], check: &mut Compare) {
    let jac = dense_jacobian(nlp, w);
    let row_scale: Vec<f64> = jac.iter().map(|r| largest(r)).collect();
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
            check.entry(jac[i][j], (gp[i] - gm[i]) / (2.0 * h), row_scale[i], |n| {
                format!("dg[{i}]/dw[{j}]: {}, by {}", n.row(i), n.variable(j))
            });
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

fn check_hessian<P: Ocp>(nlp: &Nlp<P>, w: &[f64], seed: u64, check: &mut Compare) -> Result<(), CheckError> {
    let mut rng = Sampler::for_sample(seed, 2);
    let sigma = rng.uniform(0.5, 2.0);
    let lambda: Vec<f64> = (0..nlp.n_g()).map(|_| rng.uniform(-3.0, 3.0)).collect();
    let mut values = vec![0.0; nlp.hessian_nnz()];
    nlp.hessian_values(w, sigma, &lambda, &mut values);
    let n = nlp.n_w();
    let mut dense = vec![vec![0.0; n]; n];
    let (rows, cols) = nlp.hessian_structure();
    for k in 0..values.len() {
        if rows[k] < cols[k] {
            return Err(CheckError::Structure(format!(
                "{}: Hessian entry ({}, {}) is above the diagonal",
                nlp.problem().name(),
                rows[k],
                cols[k]
            )));
        }
        dense[rows[k]][cols[k]] += values[k];
        if rows[k] != cols[k] {
            dense[cols[k]][rows[k]] += values[k];
        }
    }
    let row_scale: Vec<f64> = dense.iter().map(|r| largest(r)).collect();
    let mut x = w.to_vec();
    for j in 0..n {
        let h = step(w[j]);
        x[j] = w[j] + h;
        let gp = lagrangian_gradient(nlp, &x, sigma, &lambda);
        x[j] = w[j] - h;
        let gm = lagrangian_gradient(nlp, &x, sigma, &lambda);
        x[j] = w[j];
        for i in 0..n {
            check.entry(dense[i][j], (gp[i] - gm[i]) / (2.0 * h), row_scale[i], |nm| {
                format!("d2L/dw[{i}]dw[{j}], by {} and {}", nm.variable(i), nm.variable(j))
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Rover, Stage};

    #[test]
    fn rows_and_variables_are_named() {
        let nlp = Nlp::new(Rover::default()).unwrap();
        let names = Names::of(&nlp);
        let (nx, nu) = (nlp.layout().nx, nlp.layout().nu);
        assert_eq!(names.variable(0), format!("{} at node 0", nlp.problem().state_names()[0]));
        assert_eq!(names.variable(nx), format!("{} at node 0", nlp.problem().control_names()[0]));
        assert_eq!(names.variable(nx + nu + 1), format!("{} at node 1", nlp.problem().state_names()[1]));
        assert_eq!(names.row(0), "block initial row 0 at node 0");
        assert_eq!(names.row(nx + nx + 2), "block dynamics row 2 at node 1");
        let third = &nlp.blocks()[2];
        assert_eq!(
            names.row(third.row_offset + third.rows),
            format!("block {} row 0 at node {}", third.name, third.nodes.start + 1)
        );
    }

    /// The rover with a stage cost whose exact derivative is wrong: `|x|` evaluated as
    /// `x` (a branch on the variable's value, which dual numbers follow on one side).
    #[derive(Clone)]
    struct Broken(Rover);

    impl Ocp for Broken {
        fn name(&self) -> &'static str {
            "broken"
        }
        fn layout(&self) -> Layout {
            self.0.layout()
        }
        fn final_time(&self) -> f64 {
            self.0.final_time()
        }
        fn theta_names(&self) -> Vec<String> {
            self.0.theta_names()
        }
        fn state_names(&self) -> &'static [&'static str] {
            self.0.state_names()
        }
        fn control_names(&self) -> &'static [&'static str] {
            self.0.control_names()
        }
        fn dynamics<D: crate::Scalar>(&self, z: &[D], u: &[D], theta: &[f64], dz: &mut [D]) {
            self.0.dynamics(z, u, theta, dz)
        }
        fn stage_cost<D: crate::Scalar>(&self, stage: &Stage<'_, D>, theta: &[f64]) -> D {
            // The value of z[0] at the point, with the derivative of a constant: what a
            // cost that leaves its variable through `f64` looks like.
            let x = D::from(stage.z[0].re());
            self.0.stage_cost(stage, theta) + x * x
        }
        fn blocks(&self) -> Vec<crate::BlockSpec> {
            self.0.blocks()
        }
        fn constraint<D: crate::Scalar>(&self, block: usize, stage: &Stage<'_, D>, theta: &[f64], out: &mut [D]) {
            self.0.constraint(block, stage, theta, out)
        }
        fn state_bounds(&self, t: usize, lower: &mut [f64], upper: &mut [f64]) {
            self.0.state_bounds(t, lower, upper)
        }
        fn control_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
            self.0.control_bounds(lower, upper)
        }
        fn sample_theta(&self, rng: &mut Sampler) -> Vec<f64> {
            self.0.sample_theta(rng)
        }
        fn cold_start(&self, theta: &[f64], w: &mut [f64]) {
            self.0.cold_start(theta, w)
        }
    }

    #[test]
    fn a_wrong_derivative_is_named_in_one_line() {
        let e = derivatives_at(Broken(Rover::default()), &[1]).unwrap_err();
        let CheckError::Mismatch(report) = &e else { panic!("{e}") };
        assert!(report.mismatches > 0 && report.mismatches < report.compared, "{report}");
        let worst = report.worst.as_ref().unwrap();
        assert!(worst.ratio() > 1.0, "{worst}");
        let text = format!("{e:?}");
        assert!(text.starts_with("broken: ") && text.contains("the worst: df/dw[") && !text.contains('\n'), "{text}");
        assert!(text.contains(&format!("by {} at node", Rover::default().state_names()[0])), "{text}");
    }
}
