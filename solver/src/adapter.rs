//! Feeds IPOPT from any planner OCP: the NLP callbacks over [`toast_planner::Nlp`].

use crate::ipopt::{Callbacks, Sizes};
use std::time::{Duration, Instant};
use toast_planner::{Nlp, Ocp};

/// An [`Nlp`] plus the starting point of the next solve.
pub(crate) struct Adapter<P: Ocp> {
    pub nlp: Nlp<P>,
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
    pub fn new(nlp: Nlp<P>) -> Self {
        let (n, m) = (nlp.n_w(), nlp.n_g());
        let nlp_jac_nnz = nlp.jacobian_nnz();
        Self {
            nlp,
            start_w: vec![0.0; n],
            start_z_l: vec![0.0; n],
            start_z_u: vec![0.0; n],
            start_lambda: vec![0.0; m],
            iterations: 0,
            deadline: None,
            ran_out: false,
            evaluation_time: Duration::ZERO,
            interrupt: None,
            interrupted: false,
            jacobian: Memo::new(n, nlp_jac_nnz),
            gradient: Memo::new(n, n),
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
        into.extend(gl.iter().zip(gu).map(|(&l, &u)| kind(l, u)));
    }

    /// Forgets the evaluations of the last solve: the next may have other parameters.
    pub fn forget(&mut self) {
        self.jacobian.valid = false;
        self.gradient.valid = false;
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
            n: self.nlp.n_w(),
            m: self.nlp.n_g(),
            nnz_jac: self.nlp.jacobian_nnz(),
            nnz_hess: self.nlp.hessian_nnz(),
        }
    }

    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]) {
        // IPOPT reads anything beyond +-1e19 as "no bound", infinities included.
        let (wl, wu) = self.nlp.w_bounds();
        let (gl, gu) = self.nlp.g_bounds();
        x_l.copy_from_slice(wl);
        x_u.copy_from_slice(wu);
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
        Some(self.timed(|nlp| nlp.objective(x))).filter(|f| f.is_finite())
    }

    fn objective_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> bool {
        if self.gradient.recall(x, grad) {
            return true;
        }
        self.timed(|nlp| nlp.objective_gradient(x, grad));
        let ok = all_finite(grad);
        if ok {
            self.gradient.keep(x, grad);
        }
        ok
    }

    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool {
        self.timed(|nlp| nlp.constraints(x, g));
        all_finite(g)
    }

    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        let (r, c) = self.nlp.jacobian_structure();
        to_index(rows, r);
        to_index(cols, c);
    }

    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool {
        if self.jacobian.recall(x, values) {
            return true;
        }
        self.timed(|nlp| nlp.jacobian_values(x, values));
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
        self.timed(|nlp| nlp.hessian_values(x, sigma, lambda, values));
        all_finite(values)
    }

    /// Stops the solve once its deadline has passed: IPOPT asks once per iteration, so a
    /// solve overruns its budget by at most the iteration it is in.
    fn iteration(&mut self, iteration: usize) -> bool {
        self.iterations = iteration;
        self.ran_out = self.deadline.is_some_and(|d| Instant::now() >= d);
        self.interrupted =
            self.interrupt.as_ref().is_some_and(|i| i.flag.load(std::sync::atomic::Ordering::Acquire) > i.job);
        !(self.ran_out || self.interrupted)
    }
}
