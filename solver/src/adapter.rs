//! Feeds IPOPT from any planner OCP: the NLP callbacks over [`toast_planner::Nlp`], and
//! the slacks of its elastic problem where the solver softens blocks ([`Slacks`]; IPOPT's
//! variables are then `x = (w, y)`).

use crate::elastic::Slacks;
use crate::ipopt::{Callbacks, Progress, Sizes};
use std::time::{Duration, Instant};
use toast_planner::{Nlp, Ocp};

/// An [`Nlp`] plus the starting point of the next solve (of IPOPT's `n_x` variables:
/// the NLP's, then the slacks).
pub(crate) struct Adapter<P: Ocp> {
    pub nlp: Nlp<P>,
    /// The slack variables of the soft blocks (none for the hard problem).
    pub slacks: Slacks,
    pub start_w: Vec<f64>,
    pub start_z_l: Vec<f64>,
    pub start_z_u: Vec<f64>,
    pub start_lambda: Vec<f64>,
    /// IPOPT's iteration counter at its last callback.
    pub iterations: usize,
    /// When the running solve must stop (its time budget), if ever.
    pub deadline: Option<Instant>,
    /// Whether the running solve was stopped at its deadline.
    pub ran_out: bool,
    /// Time in the NLP's function and derivative evaluations in the running solve.
    pub evaluation_time: Duration,
    /// When IPOPT reported the running solve's first iterate ([`SolveWork::setup`]).
    ///
    /// [`SolveWork::setup`]: crate::SolveWork::setup
    pub first_iterate: Option<Instant>,
    /// Iterations of the running solve in IPOPT's restoration phase.
    pub restoration_iterations: usize,
    /// Another thread's request to stop the running solve ([`Interrupt`]).
    pub interrupt: Option<Interrupt>,
    /// Whether the running solve was stopped by it.
    pub interrupted: bool,
    /// The last Jacobian and objective gradient of the running solve, with the point
    /// they were evaluated at: IPOPT evaluates both twice at the starting point of every
    /// solve (for its gradient-based scaling, then for the first iterate, whose vector
    /// is another object), and these answer the second time.
    jacobian: Memo,
    gradient: Memo,
    /// The constraints of the last point IPOPT evaluated them at, with the point: the
    /// rows of the iterate each intermediate callback reports on ([`Adapter::track`]).
    rows: Memo,
    /// The violation within which an iterate is feasible enough to answer a budget stop
    /// ([`Nlp::iterate_tolerance`]).
    pub tolerance: f64,
    /// The best feasible iterate of the running solve.
    pub best: BestIterate,
}

/// The best iterate of a solve within the problem's tolerance (its buffer allocated once):
/// of the iterates whose [`constraint_violation`](Nlp::constraint_violation) is at most
/// [`Adapter::tolerance`], the one of the lowest objective (of equal ones, the later).
///
/// The objective ranks them, not the violation, because the tolerance already says what
/// is feasible enough for the problem, and the least violation would mostly be the
/// starting point: a warm start (the shift of the last plan) is often more feasible than
/// the iterates that trade its defects for a lower cost, and answering with it would
/// throw the solve's work away. Within the tolerance, the objective is what the solve
/// itself improves, as at convergence.
#[derive(Debug, Clone)]
pub(crate) struct BestIterate {
    /// Its primal point.
    pub w: Vec<f64>,
    /// Its objective.
    pub objective: f64,
    /// Its constraint violation.
    pub violation: f64,
    /// IPOPT's iteration counter at it.
    pub iteration: usize,
    /// Whether any iterate of the running solve was feasible enough.
    pub found: bool,
}

/// Values of one derivative at one point, reused when asked again at the same numbers.
struct Memo {
    at: Vec<f64>,
    values: Vec<f64>,
    valid: bool,
}

impl Memo {
    fn new(n: usize, len: usize) -> Self {
        Self { at: vec![0.0; n], values: vec![0.0; len], valid: false }
    }

    /// Copies the values at `x` into `out` when they are known, bit for bit the same
    /// point.
    fn recall(&self, x: &[f64], out: &mut [f64]) -> bool {
        let same = self.valid && self.at.iter().zip(x).all(|(a, b)| a.to_bits() == b.to_bits());
        if same {
            out.copy_from_slice(&self.values);
        }
        same
    }

    fn keep(&mut self, x: &[f64], values: &[f64]) {
        self.at.copy_from_slice(x);
        self.values.copy_from_slice(values);
        self.valid = true;
    }
}

/// A way for another thread to stop a solve at its next iteration: the solve of job
/// `job` stops once `flag` exceeds `job` (a portfolio's coordinator raises it past the
/// jobs it no longer needs; job numbers only grow).
#[derive(Debug, Clone)]
pub struct Interrupt {
    /// Jobs below it stop.
    pub flag: std::sync::Arc<std::sync::atomic::AtomicU64>,
    /// The running job's number.
    pub job: u64,
}

impl<P: Ocp> Adapter<P> {
    pub fn new(nlp: Nlp<P>, slacks: Slacks) -> Self {
        let (n, m) = (slacks.n_x(), nlp.n_g());
        let nlp_jac_nnz = nlp.jacobian_nnz() + slacks.len();
        Self {
            start_w: vec![0.0; n],
            start_z_l: vec![0.0; n],
            start_z_u: vec![0.0; n],
            start_lambda: vec![0.0; m],
            iterations: 0,
            deadline: None,
            ran_out: false,
            evaluation_time: Duration::ZERO,
            first_iterate: None,
            restoration_iterations: 0,
            interrupt: None,
            interrupted: false,
            jacobian: Memo::new(n, nlp_jac_nnz),
            gradient: Memo::new(n, n),
            rows: Memo::new(n, m),
            tolerance: nlp.iterate_tolerance(),
            best: BestIterate {
                w: vec![0.0; n],
                objective: f64::INFINITY,
                violation: f64::INFINITY,
                iteration: 0,
                found: false,
            },
            nlp,
            slacks,
        }
    }

    /// The kind of every bound of the NLP, variables then constraints: what IPOPT's
    /// structure depends on (which bounds are finite, which variables are fixed and which
    /// constraints are equalities), written into `into`.
    pub fn bound_pattern(&self, into: &mut Vec<u8>) {
        // IPOPT's `nlp_lower_bound_inf` and `nlp_upper_bound_inf`.
        const INF: f64 = 1e19;
        into.clear();
        let kind = |l: f64, u: f64| u8::from(l > -INF) | u8::from(u < INF) << 1 | u8::from(l == u) << 2;
        let ((wl, wu), (gl, gu)) = (self.nlp.w_bounds(), self.nlp.g_bounds());
        into.extend(wl.iter().zip(wu).map(|(&l, &u)| kind(l, u)));
        into.extend(std::iter::repeat_n(kind(0.0, f64::INFINITY), self.slacks.len()));
        into.extend(gl.iter().zip(gu).map(|(&l, &u)| kind(l, u)));
    }

    /// Forgets the evaluations of the last solve: the next may have other parameters.
    pub fn forget(&mut self) {
        self.jacobian.valid = false;
        self.gradient.valid = false;
        self.rows.valid = false;
        self.best.found = false;
        self.first_iterate = None;
        self.restoration_iterations = 0;
    }

    /// The constraints of IPOPT's point `x` into `g` (slacks included): from the last
    /// evaluation where it was at `x`, bit for bit (the final iterate's, mostly), else
    /// evaluated.
    pub fn rows_at(&mut self, x: &[f64], g: &mut [f64]) {
        if !self.rows.recall(x, g) {
            self.nlp.constraints(&x[..self.nlp.n_w()], g);
            self.slacks.add_to_rows(x, g);
        }
    }

    /// The objective of IPOPT's point `x`: the NLP's and the slacks' penalty.
    fn objective_at(&self, x: &[f64]) -> f64 {
        self.nlp.objective(&x[..self.nlp.n_w()]) + self.slacks.objective(x)
    }

    /// Keeps IPOPT's current iterate as the best so far if it is feasible enough and its
    /// objective the lowest ([`BestIterate`]). The intermediate callback gives no point,
    /// so the iterate is found from the evaluations before it: IPOPT evaluates the rows
    /// of each iterate as a trial point of its line search (the one accepted is the last
    /// evaluated) and its objective gradient afterwards, for the dual infeasibility it
    /// reports in the callback. Where both were last evaluated at the same point, bit for
    /// bit, and its objective is the one IPOPT reports, that point is the iterate;
    /// otherwise (a watchdog's return to an older iterate, whose derivatives IPOPT had)
    /// the iteration is not a candidate. Restoration iterates are not candidates either
    /// (they minimize the violation alone). No allocation; about one pass over the point
    /// and its rows a candidate, and an objective evaluation for a new best.
    fn track(&mut self, progress: Progress) {
        let (rows, gradient) = (&self.rows, &self.gradient);
        let same =
            rows.valid && gradient.valid && rows.at.iter().zip(&gradient.at).all(|(a, b)| a.to_bits() == b.to_bits());
        if progress.restoration || !same || (self.best.found && progress.objective > self.best.objective) {
            return;
        }
        let violation = self.nlp.constraint_violation(&rows.at[..self.nlp.n_w()], &rows.values);
        // False for a NaN on either side.
        let within = violation <= self.tolerance;
        if !within {
            return;
        }
        let started = Instant::now();
        let f = self.objective_at(&self.rows.at);
        self.evaluation_time += started.elapsed();
        let reported = (f - progress.objective).abs() <= 1e-9 * f.abs().max(1.0);
        if !reported {
            return;
        }
        let b = &mut self.best;
        b.w.copy_from_slice(&self.rows.at);
        (b.objective, b.violation, b.iteration, b.found) = (f, violation, progress.iteration, true);
    }

    /// Runs an evaluation, adding its time to `evaluation_time`.
    fn timed<T>(&mut self, f: impl FnOnce(&mut Nlp<P>) -> T) -> T {
        let started = Instant::now();
        let out = f(&mut self.nlp);
        self.evaluation_time += started.elapsed();
        out
    }
}

fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

fn to_index(dst: &mut [i32], src: &[usize]) {
    for (d, &s) in dst.iter_mut().zip(src) {
        // Sizes were checked to fit an i32 when IPOPT asked for them.
        *d = s as i32;
    }
}

/// A non-finite value is reported as an evaluation error, which makes IPOPT shorten its
/// step instead of carrying the NaN into its linear algebra (e.g. `tan` near 90 degrees
/// of steering).
impl<P: Ocp> Callbacks for Adapter<P> {
    fn sizes(&self) -> Sizes {
        Sizes {
            n: self.slacks.n_x(),
            m: self.nlp.n_g(),
            nnz_jac: self.nlp.jacobian_nnz() + self.slacks.len(),
            nnz_hess: self.nlp.hessian_nnz(),
        }
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        // IPOPT reads anything beyond +-1e19 as "no bound", infinities included.
        let (wl, wu) = self.nlp.w_bounds();
        let (gl, gu) = self.nlp.g_bounds();
        x_l[..wl.len()].copy_from_slice(wl);
        x_u[..wu.len()].copy_from_slice(wu);
        self.slacks.bounds(x_l, x_u);
        g_l.copy_from_slice(gl);
        g_u.copy_from_slice(gu);
    }

    fn starting_point(&self, x: Option<&mut [f64]>, z: Option<(&mut [f64], &mut [f64])>, lambda: Option<&mut [f64]>) {
        if let Some(x) = x {
            x.copy_from_slice(&self.start_w);
        }
        if let Some((z_l, z_u)) = z {
            z_l.copy_from_slice(&self.start_z_l);
            z_u.copy_from_slice(&self.start_z_u);
        }
        if let Some(lambda) = lambda {
            lambda.copy_from_slice(&self.start_lambda);
        }
    }

    fn objective(&mut self, x: &[f64]) -> Option<f64> {
        let n_w = self.nlp.n_w();
        let f = self.timed(|nlp| nlp.objective(&x[..n_w])) + self.slacks.objective(x);
        Some(f).filter(|f| f.is_finite())
    }

    fn objective_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> bool {
        if self.gradient.recall(x, grad) {
            return true;
        }
        let n_w = self.nlp.n_w();
        self.timed(|nlp| nlp.objective_gradient(&x[..n_w], &mut grad[..n_w]));
        self.slacks.gradient(grad);
        let ok = all_finite(grad);
        if ok {
            self.gradient.keep(x, grad);
        }
        ok
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        let n_w = self.nlp.n_w();
        self.timed(|nlp| nlp.constraints(&x[..n_w], g));
        self.slacks.add_to_rows(x, g);
        let ok = all_finite(g);
        if ok {
            self.rows.keep(x, g);
        } else {
            self.rows.valid = false;
        }
        ok
    }

    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        let (r, c) = self.nlp.jacobian_structure();
        to_index(rows, r);
        to_index(cols, c);
        self.slacks.jacobian_structure(&mut rows[r.len()..], &mut cols[c.len()..]);
    }

    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        if self.jacobian.recall(x, values) {
            return true;
        }
        let (n_w, nnz) = (self.nlp.n_w(), self.nlp.jacobian_nnz());
        self.timed(|nlp| nlp.jacobian_values(&x[..n_w], &mut values[..nnz]));
        self.slacks.jacobian_values(&mut values[nnz..]);
        let ok = all_finite(values);
        if ok {
            self.jacobian.keep(x, values);
        }
        ok
    }

    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        let (r, c) = self.nlp.hessian_structure();
        to_index(rows, r);
        to_index(cols, c);
    }

    fn hessian_values(&mut self, x: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]) -> bool {
        // The slacks are linear: the Hessian is the NLP's.
        let n_w = self.nlp.n_w();
        self.timed(|nlp| nlp.hessian_values(&x[..n_w], sigma, lambda, values));
        all_finite(values)
    }

    /// Keeps the best feasible iterate ([`Adapter::track`]) and stops the solve once its
    /// deadline has passed: IPOPT asks once per iteration, so a solve overruns its budget
    /// by at most the iteration it is in.
    fn iteration(&mut self, progress: Progress) -> bool {
        if self.first_iterate.is_none() {
            self.first_iterate = Some(Instant::now());
        }
        self.iterations = progress.iteration;
        self.restoration_iterations += usize::from(progress.restoration);
        self.track(progress);
        self.ran_out = self.deadline.is_some_and(|d| Instant::now() >= d);
        self.interrupted =
            self.interrupt.as_ref().is_some_and(|i| i.flag.load(std::sync::atomic::Ordering::Acquire) > i.job);
        !(self.ran_out || self.interrupted)
    }
}
