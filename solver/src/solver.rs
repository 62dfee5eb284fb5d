//! The reusable IPOPT solver of one problem: built once, re-solved for each new `theta`.

use crate::adapter::{Adapter, Interrupt};
use crate::elastic::{ElasticError, Slacks};
use crate::ipopt::{CreateError, IpoptApp, Outputs, RawOutcome};
use crate::{OptionsError, SolveStatus, SolverOptions};
use std::time::{Duration, Instant};
use toast_kkt::KktSettings;
use toast_planner::files::SolutionFile;
use toast_planner::{BuildError, Nlp, Ocp, ThetaError};

/// IPOPT's own default `mu_init`, restored for cold solves.
const IPOPT_DEFAULT_MU_INIT: f64 = 0.1;

/// The result of a solve: a primal-dual point in the SPEC layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// How IPOPT ended.
    pub status: SolveStatus,
    /// Objective at `w`.
    pub cost: f64,
    /// IPOPT iterations.
    pub iterations: usize,
    /// Wall time of the IPOPT call, derivative evaluations included.
    pub solve_time: Duration,
    /// Where `solve_time` went.
    pub work: SolveWork,
    /// Final primal point (SPEC section 1 stacking).
    pub w: Vec<f64>,
    /// Constraint multipliers (`mult_g`, SPEC section 4 row order).
    pub lambda: Vec<f64>,
    /// Net bound multipliers `mult_x_U - mult_x_L`.
    pub nu: Vec<f64>,
    /// The constraint violation of `w` ([`Nlp::constraint_violation`], in the problem's
    /// units; infinite where IPOPT gave no point).
    pub violation: f64,
    /// `Some(k)`: the solve stopped at its budget ([`SolveStatus::is_budget_stop`]) and `w`
    /// is its best feasible iterate, that of IPOPT's iteration `k`: of the iterates whose
    /// violation is within the problem's
    /// [`iterate_tolerance`](toast_planner::Mission::iterate_tolerance), the one of the
    /// lowest objective (why the objective: `adapter::BestIterate`). Its multipliers are
    /// IPOPT's last (those of `w` where `k` is the last iteration, `iterations`; of a
    /// later iterate otherwise: IPOPT's callback gives no multipliers). `None`: `w` is
    /// IPOPT's final point under `status`.
    pub feasible_iterate: Option<usize>,
    /// How far `w` violates the rows the solver was allowed to soften
    /// ([`SolverOptions::elastic`]: the largest excess of a soft block's row over its
    /// bounds, in the problem's units; `violation` counts them only beyond their slacks).
    /// Zero for the hard problem; infinite where IPOPT gave no point.
    pub slack: f64,
    /// The elastic problem's penalty of the slacks at IPOPT's point (their weights times
    /// their values; zero for the hard problem): `cost + penalty` is the objective the
    /// elastic solve minimized, by which its iterates are ranked.
    pub penalty: f64,
}

impl Solution {
    /// Copies `other` into this solution, reusing its buffers (of the same problem).
    pub fn copy_from(&mut self, other: &Solution) {
        (self.status, self.cost, self.iterations, self.solve_time, self.work) =
            (other.status, other.cost, other.iterations, other.solve_time, other.work);
        (self.violation, self.feasible_iterate, self.slack, self.penalty) =
            (other.violation, other.feasible_iterate, other.slack, other.penalty);
        for (to, from) in [(&mut self.w, &other.w), (&mut self.lambda, &other.lambda), (&mut self.nu, &other.nu)] {
            to.clear();
            to.extend_from_slice(from);
        }
    }

    /// The solution file of SPEC section 5.
    pub fn to_file(&self) -> SolutionFile {
        SolutionFile {
            status: self.status.name().into(),
            cost: self.cost,
            iterations: self.iterations as u64,
            solve_time_s: self.solve_time.as_secs_f64(),
            w: self.w.clone(),
            lambda: self.lambda.clone(),
            nu: self.nu.clone(),
        }
    }
}

/// Where the time of a solve went: the NLP's evaluations and, with `linear_solver faer`,
/// the KKT factorizations and solves (zero with MUMPS, whose work is not visible from
/// here: IPOPT's `print_timing_statistics yes` shows it). The rest is IPOPT's own.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveWork {
    /// Function and derivative evaluations.
    pub evaluations: Duration,
    /// From the call to IPOPT's report of its first iterate (iteration 0): its set-up
    /// (options, structures, scaling), the starting point's evaluations and, for a cold
    /// start, the initial multiplier estimate. The whole solve where IPOPT stopped
    /// before any iterate. Overlaps `evaluations` and `kkt`.
    pub setup: Duration,
    /// The KKT solver's work during the solve (read while the solve holds the lock that
    /// serializes IPOPT calls, so other threads' solves are not counted).
    pub kkt: toast_kkt::Counters,
    /// Iterations in IPOPT's restoration phase (which sets up a second NLP of its own).
    pub restoration_iterations: usize,
}

/// A full primal-dual guess for a warm-started solve.
#[derive(Debug, Clone, Copy)]
pub struct WarmStart<'a> {
    /// Primal guess, length `n_w`.
    pub w: &'a [f64],
    /// Constraint multipliers, length `n_g`.
    pub lambda: &'a [f64],
    /// Net bound multipliers, length `n_w`; split by sign into IPOPT's `z_L`, `z_U`.
    pub nu: &'a [f64],
}

impl<'a> WarmStart<'a> {
    /// The warm start held by a solution.
    pub fn from_solution(s: &'a Solution) -> Self {
        Self { w: &s.w, lambda: &s.lambda, nu: &s.nu }
    }
}

/// Why a [`Solver`] could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// The problem cannot be transcribed.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// A setting is out of range or IPOPT rejected it.
    #[error(transparent)]
    Options(#[from] OptionsError),
    /// IPOPT could not be set up.
    #[error("{0}")]
    Create(String),
    /// The problem's soft blocks are malformed.
    #[error(transparent)]
    Elastic(#[from] ElasticError),
}

impl From<CreateError> for SolverError {
    fn from(e: CreateError) -> Self {
        SolverError::Create(e.to_string())
    }
}

/// Why a solve did not run.
#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    /// The parameters are refused.
    #[error(transparent)]
    Theta(#[from] ThetaError),
    /// A warm-start vector has the wrong length.
    #[error("warm start: {what} has {got} numbers, {problem} needs {expected}")]
    WarmLength {
        /// Problem name.
        problem: &'static str,
        /// `"w"`, `"lambda"` or `"nu"`.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A warm-start number is NaN or infinite.
    #[error("warm start: {what}[{index}] is {value}, not a finite number")]
    WarmNonFinite {
        /// `"w"`, `"lambda"` or `"nu"`.
        what: &'static str,
        /// Position.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A derivative callback panicked (a bug); IPOPT was stopped.
    #[error("a derivative callback panicked (a bug in toast-rt); IPOPT was stopped")]
    CallbackPanicked,
    /// Switching between cold and warm settings failed.
    #[error(transparent)]
    Options(#[from] OptionsError),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Cold,
    Warm,
}

/// IPOPT over the NLP of one [`Ocp`], built once and re-solved many times.
///
/// Every buffer (IPOPT's, the derivative tables, the solution) is allocated when the
/// solver is built; a solve re-targets the NLP at a new `theta`, re-optimizes the same
/// structure (IPOPT's `ReOptimizeTNLP`) and overwrites [`Solution`]. IPOPT prints
/// nothing unless `print_level` asks; with Debian's reference BLAS and sequential MUMPS
/// it runs on the calling thread only.
pub struct Solver<P: Ocp> {
    app: IpoptApp<Adapter<P>>,
    adapter: Adapter<P>,
    options: SolverOptions,
    mode: Option<Mode>,
    solution: Solution,
    /// IPOPT's final point: the solution's `w` and the slacks.
    x: Vec<f64>,
    /// The rows `g(w)` of the solution's point, for its violation.
    rows: Vec<f64>,
    mult_x_l: Vec<f64>,
    mult_x_u: Vec<f64>,
    budget: Option<Duration>,
    /// Settings of the `faer` KKT solvers of this solver's IPOPT.
    kkt: KktSettings,
    /// The bound pattern ([`Adapter::bound_pattern`]) of the structure IPOPT holds from
    /// its last set-up, once that structure may be kept: used for at least one
    /// iteration, so that its linear solver has the structure too.
    kept: Option<Vec<u8>>,
    /// This solve's bound pattern.
    pattern: Vec<u8>,
    /// The last solve ran on a kept structure.
    last_kept: bool,
}

/// IPOPT's `Unrecoverable_Exception`: and below, IPOPT threw (as it does when a kept
/// structure does not fit).
const UNRECOVERABLE_EXCEPTION: i32 = -100;

/// IPOPT's `Not_Enough_Degrees_Of_Freedom`: and below, the solve did not run the
/// algorithm.
const NOT_ENOUGH_DEGREES_OF_FREEDOM: i32 = -10;

impl<P: Ocp> Solver<P> {
    /// Builds the NLP of `problem` and an IPOPT application with `options`.
    pub fn new(problem: P, options: SolverOptions) -> Result<Self, SolverError> {
        options.validate()?;
        let nlp = Nlp::new(problem)?;
        let kkt = KktSettings {
            static_regularization: options
                .kkt_static_regularization
                .unwrap_or_else(|| nlp.problem().kkt_static_regularization()),
            ..KktSettings::default()
        };
        let slacks = Slacks::new(&nlp, options.elastic)?;
        let (n, n_x, m) = (nlp.n_w(), slacks.n_x(), nlp.n_g());
        let mut solver = Self {
            app: IpoptApp::new()?,
            adapter: Adapter::new(nlp, slacks),
            options,
            mode: None,
            solution: Solution {
                status: SolveStatus::InternalError,
                cost: f64::NAN,
                iterations: 0,
                solve_time: Duration::ZERO,
                work: SolveWork::default(),
                w: vec![0.0; n],
                lambda: vec![0.0; m],
                nu: vec![0.0; n],
                violation: f64::INFINITY,
                feasible_iterate: None,
                slack: 0.0,
                penalty: 0.0,
            },
            x: vec![0.0; n_x],
            rows: vec![0.0; m],
            mult_x_l: vec![0.0; n_x],
            mult_x_u: vec![0.0; n_x],
            budget: None,
            kkt,
            kept: None,
            pattern: Vec::with_capacity(n + m),
            last_kept: false,
        };
        solver.apply_common_options()?;
        Ok(solver)
    }

    /// The NLP (bounds, layout, derivatives) this solver feeds IPOPT from.
    pub fn nlp(&self) -> &Nlp<P> {
        &self.adapter.nlp
    }

    /// The settings.
    pub fn options(&self) -> &SolverOptions {
        &self.options
    }

    /// The last solution.
    pub fn solution(&self) -> &Solution {
        &self.solution
    }

    /// Whether the last solve ran on the structure IPOPT kept from an earlier one
    /// ([`SolverOptions::keep_structure`]) rather than setting itself up.
    pub fn kept_structure(&self) -> bool {
        self.last_kept
    }

    /// Changes the iteration limit of the solves that follow (a real-time caller may cap
    /// the iterations of a cycle; the benches stop a solver that has solved before).
    pub fn set_max_iter(&mut self, max_iter: u32) -> Result<(), OptionsError> {
        self.set_int("max_iter", i32::try_from(max_iter).unwrap_or(i32::MAX))?;
        self.options.max_iter = max_iter;
        Ok(())
    }

    fn set_str(&mut self, name: &str, value: &str) -> Result<(), OptionsError> {
        if self.app.set_str(name, value) {
            Ok(())
        } else {
            Err(OptionsError::Rejected { name: name.into(), value: value.into() })
        }
    }

    fn set_num(&mut self, name: &str, value: f64) -> Result<(), OptionsError> {
        if self.app.set_num(name, value) {
            Ok(())
        } else {
            Err(OptionsError::Rejected { name: name.into(), value: value.to_string() })
        }
    }

    fn set_int(&mut self, name: &str, value: i32) -> Result<(), OptionsError> {
        if self.app.set_int(name, value) {
            Ok(())
        } else {
            Err(OptionsError::Rejected { name: name.into(), value: value.to_string() })
        }
    }

    fn apply_common_options(&mut self) -> Result<(), OptionsError> {
        let o = self.options.clone();
        // print_level first: IPOPT reports rejected options at its print level.
        self.set_int("print_level", i32::from(o.print_level))?;
        self.set_str("sb", "yes")?; // no banner
        self.set_num("tol", o.tol)?;
        self.set_int("max_iter", i32::try_from(o.max_iter).unwrap_or(i32::MAX))?;
        self.set_str("linear_solver", &o.linear_solver)?;
        self.set_str("hessian_approximation", "exact")?;
        // These only act when warm_start_init_point is yes.
        self.set_num("warm_start_bound_push", o.warm.bound_push)?;
        self.set_num("warm_start_bound_frac", o.warm.bound_frac)?;
        self.set_num("warm_start_slack_bound_push", o.warm.slack_bound_push)?;
        self.set_num("warm_start_slack_bound_frac", o.warm.slack_bound_frac)?;
        self.set_num("warm_start_mult_bound_push", o.warm.mult_bound_push)?;
        // The restoration phase sets itself up whenever it starts, as it always did.
        self.set_str("resto.warm_start_same_structure", "no")?;
        for (name, value) in &o.extra {
            if let Ok(i) = value.parse::<i32>() {
                self.set_int(name, i)?;
            } else if let Ok(x) = value.parse::<f64>() {
                self.set_num(name, x)?;
            } else {
                self.set_str(name, value)?;
            }
        }
        Ok(())
    }

    fn apply_mode(&mut self, mode: Mode) -> Result<(), OptionsError> {
        if self.mode == Some(mode) {
            return Ok(());
        }
        self.mode = None;
        match mode {
            Mode::Cold => {
                self.set_str("warm_start_init_point", "no")?;
                self.set_num("mu_init", self.options.cold_mu_init.unwrap_or(IPOPT_DEFAULT_MU_INIT))?;
            }
            Mode::Warm => {
                self.set_str("warm_start_init_point", "yes")?;
                self.set_num("mu_init", self.options.warm.mu_init)?;
            }
        }
        self.mode = Some(mode);
        Ok(())
    }

    /// Sets the wall-time budget of the solves that follow (`None`: the options' own
    /// [`max_wall_time_s`](SolverOptions::max_wall_time_s)). A real-time caller sets
    /// what is left of its cycle before each solve.
    ///
    /// The budget is kept by IPOPT's per-iteration callback, not by its `max_wall_time`
    /// option: ipopt-sys 0.6 reports IPOPT 3.14's `Maximum_WallTime_Exceeded` as an
    /// internal error. A solve stopped by it ends as
    /// [`SolveStatus::MaximumWallTimeExceeded`] with its best feasible iterate
    /// ([`Solution::feasible_iterate`]), or else its last.
    pub fn set_time_budget(&mut self, budget: Option<Duration>) {
        self.budget = budget;
    }

    /// Lets another thread stop the solves that follow at their next iteration
    /// ([`Interrupt`]; `None`: nothing but the budget stops them). A solve stopped so ends
    /// as [`SolveStatus::Outrun`] with its last iterate.
    pub fn set_interrupt(&mut self, interrupt: Option<Interrupt>) {
        self.adapter.interrupt = interrupt;
    }

    /// Solves for `theta` from the problem's cold start (multipliers zero).
    pub fn solve_cold(&mut self, theta: &[f64]) -> Result<&Solution, SolveError> {
        self.adapter.nlp.set_theta(theta)?;
        let a = &mut self.adapter;
        let n_w = a.nlp.n_w();
        a.nlp.cold_start(&mut a.start_w[..n_w]);
        a.start_lambda.fill(0.0);
        a.start_z_l.fill(0.0);
        a.start_z_u.fill(0.0);
        self.start_slacks();
        self.apply_mode(Mode::Cold)?;
        self.run()
    }

    /// Whether `warm` can start this problem: its lengths, and every value finite.
    pub fn check_warm(&self, warm: WarmStart<'_>) -> Result<(), SolveError> {
        let nlp = &self.adapter.nlp;
        let problem = nlp.problem().name();
        for (what, v, expected) in
            [("w", warm.w, nlp.n_w()), ("lambda", warm.lambda, nlp.n_g()), ("nu", warm.nu, nlp.n_w())]
        {
            if v.len() != expected {
                return Err(SolveError::WarmLength { problem, what, expected, got: v.len() });
            }
            if let Some((index, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(SolveError::WarmNonFinite { what, index, value });
            }
        }
        Ok(())
    }

    /// Solves for `theta` warm-started from a full primal-dual guess.
    pub fn solve_warm(&mut self, theta: &[f64], warm: WarmStart<'_>) -> Result<&Solution, SolveError> {
        self.check_warm(warm)?;
        self.adapter.nlp.set_theta(theta)?;
        let a = &mut self.adapter;
        a.start_w[..warm.w.len()].copy_from_slice(warm.w);
        a.start_lambda.copy_from_slice(warm.lambda);
        for ((l, u), &n) in a.start_z_l.iter_mut().zip(a.start_z_u.iter_mut()).zip(warm.nu) {
            *l = (-n).max(0.0);
            *u = n.max(0.0);
        }
        self.start_slacks();
        self.apply_mode(Mode::Warm)?;
        self.run()
    }

    /// The slacks' part of the starting point, from its primal part and multipliers
    /// ([`Slacks::start`]); nothing for the hard problem.
    fn start_slacks(&mut self) {
        let a = &mut self.adapter;
        if a.slacks.len() == 0 {
            return;
        }
        let n_w = a.nlp.n_w();
        a.nlp.constraints(&a.start_w[..n_w], &mut self.rows);
        a.start_z_u[n_w..].fill(0.0);
        a.slacks.start(&a.nlp, &self.rows, &a.start_lambda, &mut a.start_w, &mut a.start_z_l);
    }

    fn run(&mut self) -> Result<&Solution, SolveError> {
        let started = Instant::now();
        let budget = self.budget.or(self.options.max_wall_time_s.map(Duration::from_secs_f64));
        self.adapter.deadline = budget.map(|b| started + b);
        self.adapter.evaluation_time = Duration::ZERO;
        self.adapter.forget();
        let keep = self.options.keep_structure && self.structure_fits();
        let mut outcome = self.optimize(keep)?;
        self.last_kept = keep;
        if keep && outcome.status <= UNRECOVERABLE_EXCEPTION {
            // IPOPT refused its kept structure (a state this solver did not foresee):
            // set it up afresh, within what is left of the budget.
            self.kept = None;
            self.last_kept = false;
            outcome = self.optimize(false)?;
        }
        let s = &mut self.solution;
        s.solve_time = started.elapsed();
        let setup = self.adapter.first_iterate.map_or(s.solve_time, |t| t.saturating_duration_since(started));
        s.work = SolveWork {
            evaluations: self.adapter.evaluation_time,
            setup,
            kkt: outcome.kkt,
            restoration_iterations: self.adapter.restoration_iterations,
        };
        if outcome.panicked {
            self.kept = None;
            return Err(SolveError::CallbackPanicked);
        }
        if !outcome.copied {
            // IPOPT stopped before it had a point (e.g. a rejected option): report the
            // starting point with zero multipliers, under IPOPT's status.
            self.x.copy_from_slice(&self.adapter.start_w);
            s.lambda.fill(0.0);
            self.mult_x_l.fill(0.0);
            self.mult_x_u.fill(0.0);
        }
        // The slacks' bound multipliers (after the NLP's) are IPOPT's alone.
        for ((nu, &l), &u) in s.nu.iter_mut().zip(&self.mult_x_l).zip(&self.mult_x_u) {
            *nu = u - l;
        }
        s.status = match SolveStatus::from_code(outcome.status) {
            SolveStatus::UserRequestedStop if self.adapter.ran_out => SolveStatus::MaximumWallTimeExceeded,
            SolveStatus::UserRequestedStop if self.adapter.interrupted => SolveStatus::Outrun,
            status => status,
        };
        s.iterations = self.adapter.iterations;
        let best = &self.adapter.best;
        let n_w = s.w.len();
        if s.status.is_budget_stop() && outcome.copied && best.found {
            // The answer at the budget: the best feasible iterate, mostly the last.
            self.x.copy_from_slice(&best.w);
            (s.violation, s.feasible_iterate) = (best.violation, Some(best.iteration));
        } else {
            s.feasible_iterate = None;
            s.violation = if outcome.copied {
                self.adapter.rows_at(&self.x, &mut self.rows);
                self.adapter.nlp.constraint_violation(&self.x[..n_w], &self.rows)
            } else {
                f64::INFINITY
            };
        }
        s.w.copy_from_slice(&self.x[..n_w]);
        s.slack = if self.adapter.slacks.len() == 0 {
            0.0
        } else if outcome.copied {
            // The NLP's own rows at the answer: those IPOPT saw, without the slacks.
            self.adapter.rows_at(&self.x, &mut self.rows);
            self.adapter.slacks.remove_from_rows(&self.x, &mut self.rows);
            self.adapter.slacks.softened(&self.adapter.nlp, &self.rows)
        } else {
            f64::INFINITY
        };
        s.penalty = self.adapter.slacks.objective(&self.x);
        s.cost = self.adapter.nlp.objective(&s.w);
        Ok(&self.solution)
    }

    /// Whether IPOPT may keep the structure of its last set-up for this solve: it holds
    /// one, and this NLP has the same bound pattern. IPOPT then determines only the
    /// scaling again (scripts/ipopt/same-structure-scaling.patch), and the answer is that
    /// of a new set-up, bit for bit (tests/reuse.rs).
    fn structure_fits(&mut self) -> bool {
        self.adapter.bound_pattern(&mut self.pattern);
        self.kept.as_ref() == Some(&self.pattern)
    }

    /// One IPOPT call from the adapter's starting point; `keep`: on the kept structure.
    fn optimize(&mut self, keep: bool) -> Result<RawOutcome, SolveError> {
        self.set_str("warm_start_same_structure", if keep { "yes" } else { "no" })?;
        self.adapter.iterations = 0;
        self.adapter.best.found = false;
        self.adapter.ran_out = false;
        self.adapter.interrupted = false;
        let s = &mut self.solution;
        let outputs = Outputs {
            x: &mut self.x,
            mult_g: &mut s.lambda,
            mult_x_l: &mut self.mult_x_l,
            mult_x_u: &mut self.mult_x_u,
        };
        let (app, adapter) = (&mut self.app, &mut self.adapter);
        let exclusive = self.options.linear_solver != "faer";
        let outcome = crate::kkt_ffi::with_settings(self.kkt, || app.solve(adapter, outputs, exclusive));
        if !keep {
            // A new set-up: worth keeping once it has factored (an iteration ran);
            // until then, the next solve sets up again.
            let usable = self.options.keep_structure
                && self.adapter.iterations >= 1
                && outcome.status > NOT_ENOUGH_DEGREES_OF_FREEDOM
                && !outcome.panicked;
            match (&mut self.kept, usable) {
                (Some(kept), true) => kept.clone_from(&self.pattern),
                (kept, true) => *kept = Some(self.pattern.clone()),
                (kept, false) => *kept = None,
            }
        }
        Ok(outcome)
    }
}
