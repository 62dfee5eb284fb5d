//! The NLP transcription of an [`Ocp`] with exact sparse derivatives.

use crate::sparsity::{Func, HessEntry, MAX_ROWS, MAX_WINDOW, Sparsity, Unit, UnitEval};
use crate::{BlockSpec, Layout, Ocp, Sampler, Scalar, Stage};
use num_dual::{Dual64, DualSVec64, HyperDual64};

/// Columns of a unit's Jacobian seeded in one forward-mode evaluation: the unit's
/// primal part (its `sin`, `sqrt`, ...) is computed once per `LANES` columns instead of
/// once per column. Each lane's arithmetic is that of a scalar dual number, so the
/// entries are the same numbers.
const LANES: usize = 8;
type Lanes = DualSVec64<LANES>;
use std::ops::Range;

/// IPOPT's `acceptable_constr_viol_tol` (0.01), taken relative to a bound's size: a
/// violation within it could still end a solve as a success.
const ACCEPTABLE_VIOLATION: f64 = 0.01;

/// What a block of rows of `g` is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlockKind {
    /// `z_0 - z_init(theta) = 0`.
    InitialState,
    /// `z_{t+1} - z_t - dt F(z_t, u_t) = 0`.
    Dynamics,
    /// The problem's block with this index in [`Ocp::blocks`].
    Problem(usize),
}

/// A block of rows of `g` and where it sits.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockInfo {
    /// Name (`"initial"`, `"dynamics"`, or the problem's).
    pub name: &'static str,
    /// Kind of block.
    pub kind: BlockKind,
    /// Rows per node.
    pub rows: usize,
    /// Nodes the block applies to.
    pub nodes: Range<usize>,
    /// First row of the block in `g`.
    pub row_offset: usize,
}

impl BlockInfo {
    /// All rows of the block in `g`.
    pub fn row_range(&self) -> Range<usize> {
        self.row_offset..self.row_offset + self.rows * self.nodes.len()
    }
}

/// Why an [`Ocp`] cannot be transcribed.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// Fewer than two nodes, or no states.
    #[error("{problem}: needs at least one state and two nodes, got nx = {nx}, N = {nodes}")]
    TooSmall {
        /// Problem name.
        problem: &'static str,
        /// States per node.
        nx: usize,
        /// Nodes.
        nodes: usize,
    },
    /// A stage window or a block is larger than the fixed-size evaluation buffers.
    #[error("{problem}: {what} is {size}, more than the supported {max}")]
    TooLarge {
        /// Problem name.
        problem: &'static str,
        /// What is too large.
        what: &'static str,
        /// Its size.
        size: usize,
        /// The limit.
        max: usize,
    },
    /// A block's nodes or bounds do not fit the layout.
    #[error("{problem}: constraint block `{block}` is malformed: {reason}")]
    BadBlock {
        /// Problem name.
        problem: &'static str,
        /// Block name.
        block: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// Why a parameter vector is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ThetaError {
    /// Wrong number of parameters.
    #[error("{problem} needs {expected} parameters in theta, got {got}")]
    Length {
        /// Problem name.
        problem: &'static str,
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A NaN or infinite parameter.
    #[error("{problem}: theta[{index}] ({name}) is {value}, not a finite number")]
    NonFinite {
        /// Problem name.
        problem: &'static str,
        /// Position in theta.
        index: usize,
        /// Parameter name.
        name: String,
        /// The value.
        value: f64,
    },
}

/// Scratch buffers for the functions that combine several evaluations (Lagrangian,
/// violation metrics); allocate once with [`Nlp::scratch`] and reuse.
#[derive(Debug, Clone)]
pub struct Scratch {
    pub(crate) g: Vec<f64>,
    pub(crate) jac: Vec<f64>,
    pub(crate) grad: Vec<f64>,
    pub(crate) hess: Vec<f64>,
}

/// The NLP of `SPEC.md` section 1 for one [`Ocp`], with exact sparse derivatives.
///
/// Built once per problem (structure detection, bounds, tables), then re-targeted at
/// each new parameter vector with [`set_theta`](Nlp::set_theta); no evaluation
/// allocates. Derivative cost is linear in the number of nodes: each unit (one cost term,
/// or one constraint block at one node) is differentiated on its own stage window with
/// `num-dual` dual numbers (first derivatives) and hyper-dual numbers (second).
#[derive(Debug, Clone)]
pub struct Nlp<P: Ocp> {
    problem: P,
    layout: Layout,
    dt: f64,
    blocks: Vec<BlockInfo>,
    g_lower: Vec<f64>,
    g_upper: Vec<f64>,
    w_lower: Vec<f64>,
    w_upper: Vec<f64>,
    sparsity: Sparsity,
    theta: Vec<f64>,
    theta_names: Vec<String>,
    /// Jacobian entries that depend on `theta` only; zero at the varying entries.
    jac_const: Vec<f64>,
    /// Gradient terms of the objective that depend on `theta` only.
    grad_const: Vec<f64>,
    /// Per-row values of the second derivatives that depend on `theta` only.
    hess_coef: Vec<f64>,
    cold: Vec<f64>,
}

/// The unit functions, borrowed from an [`Nlp`]'s fields.
struct Evaluator<'a, P> {
    problem: &'a P,
    layout: Layout,
    dt: f64,
    blocks: &'a [BlockInfo],
    theta: &'a [f64],
}

/// One forward-Euler step `z + dt F(z, u)`: the only discretization of the dynamics,
/// shared by the dynamics rows, the rollout and the simulator's plant.
pub(crate) fn euler_step<P: Ocp, D: Scalar>(problem: &P, dt: f64, z: &[D], u: &[D], theta: &[f64], out: &mut [D]) {
    problem.dynamics(z, u, theta, out);
    for (o, &zi) in out.iter_mut().zip(z) {
        *o = zi + *o * dt;
    }
}

impl<P: Ocp> UnitEval for Evaluator<'_, P> {
    #[inline]
    fn eval<D: Scalar>(&self, unit: &Unit, window: &[D], out: &mut [D]) {
        let stage = Stage::from_window(&self.layout, unit.t, window);
        match unit.func {
            Func::Cost => out[0] = self.problem.stage_cost(&stage, self.theta),
            Func::Block(b) => match self.blocks[b].kind {
                BlockKind::InitialState => {
                    let z_init = self.problem.initial_state(self.theta);
                    for ((o, &z), &z0) in out.iter_mut().zip(stage.z).zip(z_init) {
                        *o = z - z0;
                    }
                }
                BlockKind::Dynamics => {
                    let nx = self.layout.nx;
                    let mut next = [D::from(0.0); MAX_ROWS];
                    euler_step(self.problem, self.dt, stage.z, stage.u, self.theta, &mut next[..nx]);
                    for ((o, &zn), &n) in out.iter_mut().zip(stage.z_next).zip(&next[..nx]) {
                        *o = zn - n;
                    }
                }
                BlockKind::Problem(k) => self.problem.constraint(k, &stage, self.theta, out),
            },
        }
    }
}

impl<P: Ocp> Nlp<P> {
    /// Transcribes `problem`: block table, bounds, derivative structure.
    ///
    /// The parameters start at one sample of the problem's distribution; call
    /// [`set_theta`](Nlp::set_theta) before solving.
    pub fn new(problem: P) -> Result<Self, BuildError> {
        let name = problem.name();
        let layout = problem.layout();
        let (nx, nu, nodes) = (layout.nx, layout.nu, layout.nodes);
        if nx == 0 || nodes < 2 {
            return Err(BuildError::TooSmall { problem: name, nx, nodes });
        }
        let window = 2 * nx + nu;
        if window > MAX_WINDOW {
            return Err(BuildError::TooLarge {
                problem: name,
                what: "the stage window 2 nx + nu",
                size: window,
                max: MAX_WINDOW,
            });
        }
        if nx > MAX_ROWS {
            return Err(BuildError::TooLarge { problem: name, what: "the number of states", size: nx, max: MAX_ROWS });
        }
        let specs = problem.blocks();
        let mut blocks = vec![
            BlockInfo { name: "initial", kind: BlockKind::InitialState, rows: nx, nodes: 0..1, row_offset: 0 },
            BlockInfo { name: "dynamics", kind: BlockKind::Dynamics, rows: nx, nodes: 0..nodes - 1, row_offset: nx },
        ];
        let mut g_lower = vec![0.0; nx * nodes];
        let mut g_upper = vec![0.0; nx * nodes];
        for (k, spec) in specs.iter().enumerate() {
            check_block(name, spec, nodes)?;
            let row_offset = g_lower.len();
            for _ in spec.nodes.clone() {
                g_lower.extend_from_slice(&spec.lower);
                g_upper.extend_from_slice(&spec.upper);
            }
            blocks.push(BlockInfo {
                name: spec.name,
                kind: BlockKind::Problem(k),
                rows: spec.rows,
                nodes: spec.nodes.clone(),
                row_offset,
            });
        }

        let n_w = layout.n_w();
        let mut w_lower = vec![f64::NEG_INFINITY; n_w];
        let mut w_upper = vec![f64::INFINITY; n_w];
        for t in 0..nodes {
            let r = layout.states(t);
            problem.state_bounds(t, &mut w_lower[r.clone()], &mut w_upper[r]);
            if t + 1 < nodes {
                let r = layout.controls(t);
                problem.control_bounds(&mut w_lower[r.clone()], &mut w_upper[r]);
            }
        }

        let cost_units = (0..nodes).map(|t| Unit::new(Func::Cost, t, layout.window(t), 1, 0)).collect();
        let mut constraint_units = Vec::new();
        for (b, block) in blocks.iter().enumerate() {
            for (i, t) in block.nodes.clone().enumerate() {
                constraint_units.push(Unit::new(
                    Func::Block(b),
                    t,
                    layout.window(t),
                    block.rows,
                    block.row_offset + i * block.rows,
                ));
            }
        }

        let theta = problem.sample_theta(&mut Sampler::for_sample(0, 0));
        let theta_names = problem.theta_names();
        let dt = problem.final_time() / (nodes - 1) as f64;
        let sparsity = {
            let eval = Evaluator { problem: &problem, layout, dt, blocks: &blocks, theta: &theta };
            Sparsity::detect(&eval, cost_units, constraint_units)
        };
        let jac_const = vec![0.0; sparsity.jac_rows.len()];
        let hess_coef = vec![0.0; sparsity.n_hess_coef];
        let mut nlp = Nlp {
            problem,
            layout,
            dt,
            blocks,
            g_lower,
            g_upper,
            w_lower,
            w_upper,
            sparsity,
            theta: theta.clone(),
            theta_names,
            jac_const,
            grad_const: vec![0.0; n_w],
            hess_coef,
            cold: vec![0.0; n_w],
        };
        nlp.set_theta(&theta).expect("a problem's own sample is a valid theta");
        Ok(nlp)
    }

    fn evaluator(&self) -> Evaluator<'_, P> {
        Evaluator { problem: &self.problem, layout: self.layout, dt: self.dt, blocks: &self.blocks, theta: &self.theta }
    }

    /// The problem.
    pub fn problem(&self) -> &P {
        &self.problem
    }

    /// Dimensions and stacking.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Time step `dt = T_f / (N - 1)`.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Length of `w`.
    pub fn n_w(&self) -> usize {
        self.w_lower.len()
    }

    /// Number of general constraints (rows of `g`, length of `lambda`).
    pub fn n_g(&self) -> usize {
        self.g_lower.len()
    }

    /// Number of parameters.
    pub fn n_theta(&self) -> usize {
        self.theta_names.len()
    }

    /// The current parameters.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// The blocks of `g` in row order (initial state, dynamics, then the problem's).
    pub fn blocks(&self) -> &[BlockInfo] {
        &self.blocks
    }

    /// Bounds of `g`: `(g_L, g_U)`.
    pub fn g_bounds(&self) -> (&[f64], &[f64]) {
        (&self.g_lower, &self.g_upper)
    }

    /// Simple bounds of `w`: `(w_L, w_U)`.
    pub fn w_bounds(&self) -> (&[f64], &[f64]) {
        (&self.w_lower, &self.w_upper)
    }

    /// Row and column of each Jacobian nonzero.
    pub fn jacobian_structure(&self) -> (&[usize], &[usize]) {
        (&self.sparsity.jac_rows, &self.sparsity.jac_cols)
    }

    /// Row and column (row >= column) of each lower-triangle Hessian nonzero.
    pub fn hessian_structure(&self) -> (&[usize], &[usize]) {
        (&self.sparsity.hess_rows, &self.sparsity.hess_cols)
    }

    /// Number of Jacobian nonzeros.
    pub fn jacobian_nnz(&self) -> usize {
        self.sparsity.jac_rows.len()
    }

    /// Number of lower-triangle Hessian nonzeros.
    pub fn hessian_nnz(&self) -> usize {
        self.sparsity.hess_rows.len()
    }

    /// Fresh scratch buffers for this NLP.
    pub fn scratch(&self) -> Scratch {
        Scratch {
            g: vec![0.0; self.n_g()],
            jac: vec![0.0; self.jacobian_nnz()],
            grad: vec![0.0; self.n_w()],
            hess: vec![0.0; self.hessian_nnz()],
        }
    }

    /// Checks a parameter vector without changing anything.
    pub fn check_theta(&self, theta: &[f64]) -> Result<(), ThetaError> {
        let problem = self.problem.name();
        if theta.len() != self.n_theta() {
            return Err(ThetaError::Length { problem, expected: self.n_theta(), got: theta.len() });
        }
        if let Some((index, &value)) = theta.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(ThetaError::NonFinite { problem, index, name: self.theta_names[index].clone(), value });
        }
        Ok(())
    }

    /// Why instance `theta` (checked) has no feasible point, found without solving: its
    /// initial state outside the bounds of node 0 by more than IPOPT's acceptable
    /// violation (0.01 relative), or the problem's own condition ([`Ocp::infeasibility`]).
    /// `None` proves nothing.
    pub fn infeasibility(&self, theta: &[f64]) -> Option<String> {
        if let Some(why) = self.state_outside_bounds(self.problem.initial_state(theta)) {
            return Some(format!("initial {why}"));
        }
        self.problem.infeasibility(theta)
    }

    /// Why the state `z` cannot start a problem: a value not finite, or outside the
    /// bounds of node 0 by more than IPOPT's tolerances could hide. `None` otherwise.
    pub fn state_outside_bounds(&self, z: &[f64]) -> Option<String> {
        let range = self.layout.states(0);
        let (lower, upper) = (&self.w_lower[range.clone()], &self.w_upper[range]);
        let names = self.problem.state_names();
        for (i, (&z, (&lo, &hi))) in z.iter().zip(lower.iter().zip(upper)).enumerate() {
            let slack = |b: f64| ACCEPTABLE_VIOLATION * b.abs().max(1.0);
            let name = names.get(i).copied().unwrap_or("?");
            if !z.is_finite() {
                return Some(format!("{name} = {z} is not finite"));
            }
            if z < lo - slack(lo) || z > hi + slack(hi) {
                return Some(format!("{name} = {z} outside its bounds [{lo}, {hi}]"));
            }
        }
        None
    }

    /// Targets the NLP at new parameters: recomputes the cold start and the Jacobian
    /// entries that depend on `theta` only. No allocation.
    pub fn set_theta(&mut self, theta: &[f64]) -> Result<(), ThetaError> {
        self.check_theta(theta)?;
        self.theta.copy_from_slice(theta);
        self.problem.cold_start(&self.theta, &mut self.cold);
        let eval = Evaluator {
            problem: &self.problem,
            layout: self.layout,
            dt: self.dt,
            blocks: &self.blocks,
            theta: &self.theta,
        };
        self.jac_const.fill(0.0);
        self.grad_const.fill(0.0);
        let s = &self.sparsity;
        // Constant entries do not depend on where they are evaluated; the cold start is
        // simply a point where every function is defined.
        for unit in &s.cost_units {
            accumulate_jacobian_lanes(&eval, s, unit, unit.constant.clone(), &self.cold, &mut self.grad_const);
        }
        for unit in &s.constraint_units {
            accumulate_jacobian_lanes(&eval, s, unit, unit.constant.clone(), &self.cold, &mut self.jac_const);
        }
        let mut seeds = Seeds::new();
        for unit in s.cost_units.iter().chain(&s.constraint_units) {
            constant_second_derivatives(&eval, s, unit, &self.cold, &mut self.hess_coef, &mut seeds);
        }
        Ok(())
    }

    /// The cold-start guess of `SPEC.md` for the current parameters.
    pub fn cold_start(&self, w: &mut [f64]) {
        w.copy_from_slice(&self.cold);
    }

    /// Objective `f(w)`.
    pub fn objective(&self, w: &[f64]) -> f64 {
        assert_eq!(w.len(), self.n_w(), "w has the wrong length");
        let eval = self.evaluator();
        let mut out = [0.0];
        self.sparsity
            .cost_units
            .iter()
            .map(|unit| {
                eval.eval(unit, &w[unit.window.clone()], &mut out);
                out[0]
            })
            .sum()
    }

    /// Gradient of the objective.
    pub fn objective_gradient(&self, w: &[f64], grad: &mut [f64]) {
        assert_eq!(w.len(), self.n_w(), "w has the wrong length");
        assert_eq!(grad.len(), self.n_w(), "the gradient has the wrong length");
        grad.copy_from_slice(&self.grad_const);
        let (eval, mut seeds) = (self.evaluator(), Seeds::new());
        for unit in &self.sparsity.cost_units {
            accumulate_jacobian(&eval, &self.sparsity, unit, unit.varying.clone(), w, grad, &mut seeds);
        }
    }

    /// Constraint values `g(w)`.
    pub fn constraints(&self, w: &[f64], g: &mut [f64]) {
        assert_eq!(w.len(), self.n_w(), "w has the wrong length");
        assert_eq!(g.len(), self.n_g(), "g has the wrong length");
        let eval = self.evaluator();
        for unit in &self.sparsity.constraint_units {
            eval.eval(unit, &w[unit.window.clone()], &mut g[unit.row_offset..unit.row_offset + unit.rows]);
        }
    }

    /// Values of the Jacobian nonzeros, in the order of
    /// [`jacobian_structure`](Nlp::jacobian_structure).
    pub fn jacobian_values(&self, w: &[f64], values: &mut [f64]) {
        assert_eq!(w.len(), self.n_w(), "w has the wrong length");
        assert_eq!(values.len(), self.jacobian_nnz(), "the Jacobian has the wrong length");
        values.copy_from_slice(&self.jac_const);
        let (eval, mut seeds) = (self.evaluator(), Seeds::new());
        for unit in &self.sparsity.constraint_units {
            accumulate_jacobian(&eval, &self.sparsity, unit, unit.varying.clone(), w, values, &mut seeds);
        }
    }

    /// Values of the lower-triangle Hessian of `sigma f(w) + lambda^T g(w)`, in the order
    /// of [`hessian_structure`](Nlp::hessian_structure).
    pub fn hessian_values(&self, w: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]) {
        assert_eq!(w.len(), self.n_w(), "w has the wrong length");
        assert_eq!(lambda.len(), self.n_g(), "lambda has the wrong length");
        assert_eq!(values.len(), self.hessian_nnz(), "the Hessian has the wrong length");
        values.fill(0.0);
        let eval = self.evaluator();
        let s = &self.sparsity;
        let (sigma, mut seeds) = ([sigma], Seeds::new());
        for unit in &s.cost_units {
            accumulate_hessian(&eval, s, unit, w, &sigma, &self.hess_coef, values, &mut seeds);
        }
        for unit in &s.constraint_units {
            let weights = &lambda[unit.row_offset..unit.row_offset + unit.rows];
            accumulate_hessian(&eval, s, unit, w, weights, &self.hess_coef, values, &mut seeds);
        }
    }

    /// One forward-Euler step of the dynamics, `z + dt F(z, u; theta)`, with the current
    /// parameters.
    pub fn step(&self, z: &[f64], u: &[f64], next: &mut [f64]) {
        euler_step(&self.problem, self.dt, z, u, &self.theta, next);
    }

    /// The Jacobians of one Euler step at `(z, u)`: `a = d next / d z` (`nx x nx`) and
    /// `b = d next / d u` (`nx x nu`), row-major, by one dual evaluation per input.
    pub fn step_jacobians(&self, z: &[f64], u: &[f64], a: &mut [f64], b: &mut [f64]) {
        let (nx, nu) = (self.layout.nx, self.layout.nu);
        let mut zd = [Dual64::from(0.0); MAX_ROWS];
        let mut ud = [Dual64::from(0.0); MAX_ROWS];
        let mut out = [Dual64::from(0.0); MAX_ROWS];
        for (d, &v) in zd.iter_mut().zip(z) {
            *d = Dual64::from(v);
        }
        for (d, &v) in ud.iter_mut().zip(u) {
            *d = Dual64::from(v);
        }
        for k in 0..nx + nu {
            if k < nx {
                zd[k].eps = 1.0;
            } else {
                ud[k - nx].eps = 1.0;
            }
            euler_step(&self.problem, self.dt, &zd[..nx], &ud[..nu], &self.theta, &mut out[..nx]);
            for (r, o) in out[..nx].iter().enumerate() {
                if k < nx {
                    a[r * nx + k] = o.eps;
                } else {
                    b[r * nu + k - nx] = o.eps;
                }
            }
            if k < nx {
                zd[k].eps = 0.0;
            } else {
                ud[k - nx].eps = 0.0;
            }
        }
    }
}

fn check_block(problem: &'static str, spec: &BlockSpec, nodes: usize) -> Result<(), BuildError> {
    let bad = |reason: String| Err(BuildError::BadBlock { problem, block: spec.name, reason });
    if spec.rows == 0 || spec.rows > MAX_ROWS {
        return bad(format!("{} rows per node (1 to {MAX_ROWS} supported)", spec.rows));
    }
    if spec.nodes.is_empty() || spec.nodes.end > nodes {
        return bad(format!("nodes {:?} outside 0..{nodes}", spec.nodes));
    }
    if spec.lower.len() != spec.rows || spec.upper.len() != spec.rows {
        return bad(format!("{} rows but {} lower and {} upper bounds", spec.rows, spec.lower.len(), spec.upper.len()));
    }
    if spec.lower.iter().zip(&spec.upper).any(|(l, u)| l > u || l.is_nan() || u.is_nan()) {
        return bad("a lower bound above its upper bound".into());
    }
    Ok(())
}

/// The seeded variables and the outputs of unit evaluations, made once per derivative
/// call and reused by its units (filling two 32-wide dual arrays for every unit was a
/// measurable share of a Jacobian's time).
struct Seeds<D> {
    x: [D; MAX_WINDOW],
    out: [D; MAX_ROWS],
}

impl<D: Scalar> Seeds<D> {
    fn new() -> Self {
        Self { x: [D::from(0.0); MAX_WINDOW], out: [D::from(0.0); MAX_ROWS] }
    }
}

/// Adds the Jacobian entries of `columns` of `unit` at `w` into `target` (one directional
/// dual evaluation per column).
#[inline]
fn accumulate_jacobian<E: UnitEval>(
    eval: &E,
    s: &Sparsity,
    unit: &Unit,
    columns: Range<usize>,
    w: &[f64],
    target: &mut [f64],
    seeds: &mut Seeds<Dual64>,
) {
    if columns.is_empty() {
        return;
    }
    let window = &w[unit.window.clone()];
    let Seeds { x, out } = seeds;
    for (d, &v) in x.iter_mut().zip(window) {
        *d = Dual64::from(v);
    }
    out[..unit.rows].fill(Dual64::from(0.0));
    for column in &s.columns[columns] {
        x[column.col].eps = 1.0;
        eval.eval(unit, &x[..window.len()], &mut out[..unit.rows]);
        x[column.col].eps = 0.0;
        for e in &s.jac_entries[column.entries.clone()] {
            target[e.nz] += out[e.row].eps;
        }
    }
}

/// [`accumulate_jacobian`] with [`LANES`] columns per evaluation: fewer evaluations of
/// the unit's primal part, more work per operation. It pays where a unit has many
/// columns of one kind, as the constant ones of [`Nlp::set_theta`] (measured: about a
/// third fewer instructions there, and more than the scalar version on the varying
/// columns of `jacobian_values`).
fn accumulate_jacobian_lanes<E: UnitEval>(
    eval: &E,
    s: &Sparsity,
    unit: &Unit,
    columns: Range<usize>,
    w: &[f64],
    target: &mut [f64],
) {
    if columns.is_empty() {
        return;
    }
    let window = &w[unit.window.clone()];
    let mut x = [Lanes::from(0.0); MAX_WINDOW];
    for (d, &v) in x.iter_mut().zip(window) {
        *d = Lanes::from(v);
    }
    let mut out = [Lanes::from(0.0); MAX_ROWS];
    for chunk in s.columns[columns].chunks(LANES) {
        for (lane, column) in chunk.iter().enumerate() {
            x[column.col] = Lanes::from(window[column.col]).derivative(lane);
        }
        eval.eval(unit, &x[..window.len()], &mut out[..unit.rows]);
        for (lane, column) in chunk.iter().enumerate() {
            x[column.col] = Lanes::from(window[column.col]);
            for e in &s.jac_entries[column.entries.clone()] {
                // No derivative part: the row does not depend on any seeded column.
                if let Some(d) = &out[e.row].eps.0 {
                    target[e.nz] += d[lane];
                }
            }
        }
    }
}

/// Evaluates `unit` at `w` once per entry of `entries`, seeded with hyper-dual
/// directions on its `(a, b)` pair, and hands each entry its rows' second derivatives.
#[inline]
fn each_second_derivative<E: UnitEval>(
    eval: &E,
    unit: &Unit,
    w: &[f64],
    entries: &[HessEntry],
    seeds: &mut Seeds<HyperDual64>,
    mut f: impl FnMut(&HessEntry, &[HyperDual64]),
) {
    let window = &w[unit.window.clone()];
    let Seeds { x, out } = seeds;
    for (d, &v) in x.iter_mut().zip(window) {
        *d = HyperDual64::from(v);
    }
    out[..unit.rows].fill(HyperDual64::from(0.0));
    for e in entries {
        x[e.a].eps1 = 1.0;
        x[e.b].eps2 = 1.0;
        eval.eval(unit, &x[..window.len()], &mut out[..unit.rows]);
        x[e.a].eps1 = 0.0;
        x[e.b].eps2 = 0.0;
        f(e, &out[..unit.rows]);
    }
}

/// Stores the per-row values of the constant second derivatives of `unit` (any point
/// will do; `w` is one where the functions are defined).
fn constant_second_derivatives<E: UnitEval>(
    eval: &E,
    s: &Sparsity,
    unit: &Unit,
    w: &[f64],
    coef: &mut [f64],
    seeds: &mut Seeds<HyperDual64>,
) {
    each_second_derivative(eval, unit, w, &s.hess_entries[unit.hess_const.clone()], seeds, |e, out| {
        for (c, o) in coef[e.coef..e.coef + unit.rows].iter_mut().zip(out) {
            *c = o.eps1eps2;
        }
    });
}

/// Adds `sum_r weight_r * d2 g_r / dw_a dw_b` of `unit` at `w` into the Hessian slots:
/// one hyper-dual evaluation per varying entry, a weighted sum of cached values per
/// constant one. Skips units whose weights are all zero.
#[inline]
#[allow(clippy::too_many_arguments)] // the sum's inputs, and the scratch it reuses
fn accumulate_hessian<E: UnitEval>(
    eval: &E,
    s: &Sparsity,
    unit: &Unit,
    w: &[f64],
    weights: &[f64],
    coef: &[f64],
    values: &mut [f64],
    seeds: &mut Seeds<HyperDual64>,
) {
    if weights.iter().all(|&l| l == 0.0) {
        return;
    }
    for e in &s.hess_entries[unit.hess_const.clone()] {
        values[e.nz] += coef[e.coef..e.coef + unit.rows].iter().zip(weights).map(|(c, &l)| l * c).sum::<f64>();
    }
    each_second_derivative(eval, unit, w, &s.hess_entries[unit.hess.clone()], seeds, |e, out| {
        values[e.nz] += out.iter().zip(weights).map(|(o, &l)| l * o.eps1eps2).sum::<f64>();
    });
}
