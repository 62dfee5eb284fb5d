//! The solver process's policy, without IPC: which warm start answers a problem, what to
//! solve from when none does, and the trajectory sent back. The `serve` command only
//! carries the messages and keeps the warm-start deadline.

use crate::{SolveStatus, Solver, SolverError, SolverOptions, WarmStart};
use std::time::Duration;
use thiserror::Error;
use toast_planner::Ocp;
use toast_shared::msg::{Dims, Malformed};
use toast_shared::{ProblemMsg, TrajectoryMsg, WarmStartMsg, WarmUsed, write_name};

/// What to do with a warm start received while waiting for a problem's.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// It answers the problem: solve from it.
    Use,
    /// An earlier cycle's, arrived late: drop it and keep waiting.
    Stale,
    /// Meant for this problem but malformed: solve from the cold start.
    Refuse(Malformed),
}

/// How one problem was answered, for the process's tallies and latency table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answered {
    /// What the solve started from.
    pub used: WarmUsed,
    /// How it ended ([`SolveStatus::InternalError`] if IPOPT could not run).
    pub status: SolveStatus,
    /// IPOPT's wall time, nanoseconds (0 if it could not run).
    pub ipopt_ns: u64,
}

/// Why a [`SolveServer`] cannot be built.
#[derive(Debug, Error)]
pub enum ServeError {
    /// IPOPT could not be set up for the problem.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// The problem has no code on the wire.
    #[error("{0} has no wire code")]
    NoWireCode(&'static str),
}

/// The solver process's algorithm: IPOPT built once for the problem and re-solved for
/// each cycle from the predictor's warm start, or from the SPEC cold start when the warm
/// start is late or malformed, so that the loop never stalls on the predictor.
///
/// No solve outlives its cycle: each gets a wall-time budget, what is left until the
/// problem's deadline less the reply margin, or the fixed budget of the options
/// ([`SolverOptions::max_wall_time_s`]) when one is set. A solve that runs out returns
/// its last iterate under its own status ([`SolveStatus::is_out_of_time`]), which no
/// one takes for a plan.
///
/// A problem that cannot be feasible ([`Nlp::infeasibility`](toast_planner::Nlp::infeasibility):
/// the lander short of fuel) is not solved where the server screens: it is answered at
/// once as [`SolveStatus::ScreenedInfeasible`], as a solve that failed, instead of a
/// solve that runs to its budget to fail.
pub struct SolveServer<P: Ocp> {
    solver: Solver<P>,
    dims: Dims,
    theta: Vec<f64>,
    margin: Duration,
    screen: bool,
}

impl<P: Ocp> SolveServer<P> {
    /// The server of `problem` with IPOPT's `options`, keeping `margin` of each cycle for
    /// the reply.
    pub fn new(problem: P, options: SolverOptions, margin: Duration) -> Result<Self, ServeError> {
        let solver = Solver::new(problem, options)?;
        let nlp = solver.nlp();
        let dims = Dims::new(nlp.problem().name(), nlp.n_theta(), nlp.n_w(), nlp.n_g())
            .ok_or(ServeError::NoWireCode(nlp.problem().name()))?;
        let theta = vec![0.0; dims.n_theta];
        Ok(Self { solver, dims, theta, margin, screen: true })
    }

    /// Whether problems that cannot be feasible are answered without a solve (the
    /// default) or solved like any other.
    pub fn with_screen(mut self, screen: bool) -> Self {
        self.screen = screen;
        self
    }

    /// The budget of a solve of `problem` starting at `now_ns` (the shared clock): the
    /// options' fixed budget if set, else what is left until the problem's deadline less
    /// the margin (zero if nothing is left), else none.
    pub fn budget(&self, problem: &ProblemMsg, now_ns: u64) -> Option<Duration> {
        if let Some(s) = self.solver.options().max_wall_time_s {
            return Some(Duration::from_secs_f64(s));
        }
        (problem.deadline_ns > 0)
            .then(|| Duration::from_nanos(problem.deadline_ns.saturating_sub(now_ns)).saturating_sub(self.margin))
    }

    /// The message sizes of this problem.
    pub fn dims(&self) -> &Dims {
        &self.dims
    }

    /// Whether `problem` is one this server can solve (sizes, finite theta).
    pub fn check(&self, problem: &ProblemMsg) -> Result<(), Malformed> {
        problem.check(&self.dims)
    }

    /// What to do with `warm`, received while waiting for the warm start of `problem`.
    pub fn judge(&self, problem: &ProblemMsg, warm: &WarmStartMsg) -> Verdict {
        if warm.seq < problem.seq {
            return Verdict::Stale;
        }
        match warm.check(problem, &self.dims) {
            Ok(()) => Verdict::Use,
            Err(e) => Verdict::Refuse(e),
        }
    }

    /// Solves `problem` (checked) from `warm` (judged [`Verdict::Use`]) or, without one,
    /// from the cold start for the reason `fallback`, within `budget`
    /// ([`budget`](Self::budget)), and writes the answer into `t`: everything but the
    /// process's clock readings (`*_ns` of receipt, wait and send).
    pub fn answer(
        &mut self,
        problem: &ProblemMsg,
        warm: Option<&WarmStartMsg>,
        fallback: WarmUsed,
        budget: Option<Duration>,
        t: &mut TrajectoryMsg,
    ) -> Answered {
        let n = self.dims;
        self.theta.copy_from_slice(&problem.theta[..n.n_theta]);
        let used = if warm.is_some() { WarmUsed::Predictor } else { fallback };
        t.budget_us = budget.map_or(0, |b| u32::try_from(b.as_micros()).unwrap_or(u32::MAX));
        self.solver.set_time_budget(budget);
        let screened = if self.screen { self.solver.nlp().infeasibility(&self.theta) } else { None };
        if let Some(why) = &screened {
            eprintln!("toast-solver: problem {}: not solved, cannot be feasible: {why}", problem.seq);
        }
        let result = match warm {
            _ if screened.is_some() => Err(None),
            Some(w) => self
                .solver
                .solve_warm(&self.theta, WarmStart { w: &w.w[..n.n_w], lambda: &w.lambda[..n.n_g], nu: &w.nu[..n.n_w] })
                .map_err(Some),
            None => self.solver.solve_cold(&self.theta).map_err(Some),
        };
        t.seq = problem.seq;
        t.problem_sent_ns = problem.sent_ns;
        t.problem = n.problem;
        (t.n_w, t.n_g) = (n.n_w as u32, n.n_g as u32);
        t.warm = used as u32;
        match warm {
            Some(w) => {
                t.warm_sent_ns = w.sent_ns;
                t.warm_source = w.source;
                t.predictor_compute_ns = w.compute_ns;
                t.predictor = w.predictor;
            }
            None => {
                (t.warm_sent_ns, t.warm_source, t.predictor_compute_ns) = (0, 0, 0);
                write_name(&mut t.predictor, "");
            }
        }
        match result {
            Ok(s) => {
                t.status = s.status.code();
                t.cost = s.cost;
                t.iterations = s.iterations as u32;
                t.ipopt_ns = s.solve_time.as_nanos() as u64;
                t.w[..n.n_w].copy_from_slice(&s.w);
                t.lambda[..n.n_g].copy_from_slice(&s.lambda);
                t.nu[..n.n_w].copy_from_slice(&s.nu);
                Answered { used, status: s.status, ipopt_ns: t.ipopt_ns }
            }
            Err(error) => {
                let status = match error {
                    // Said above; the plant keeps its last plan.
                    None => SolveStatus::ScreenedInfeasible,
                    Some(e) => {
                        eprintln!("toast-solver: problem {}: {e}", problem.seq);
                        SolveStatus::InternalError
                    }
                };
                t.status = status.code();
                (t.cost, t.iterations, t.ipopt_ns) = (0.0, 0, 0);
                Answered { used, status, ipopt_ns: 0 }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use toast_planner::{Ocp, Pdg, Sampler};
    use toast_shared::WarmSource;

    const MARGIN: Duration = Duration::from_millis(5);

    fn problem(server: &SolveServer<Pdg>, seq: u64, index: u64) -> Box<ProblemMsg> {
        let theta = Pdg::default().sample_theta(&mut Sampler::for_sample(11, index));
        let mut p: Box<ProblemMsg> = bytemuck::zeroed_box();
        p.seq = seq;
        p.problem = server.dims.problem;
        p.n_theta = server.dims.n_theta as u32;
        p.theta[..theta.len()].copy_from_slice(&theta);
        p
    }

    /// A warm start for `p` echoing what the solver checks, with the given primal guess.
    fn warm_for(server: &SolveServer<Pdg>, p: &ProblemMsg, w: &[f64]) -> Box<WarmStartMsg> {
        let mut m: Box<WarmStartMsg> = bytemuck::zeroed_box();
        m.seq = p.seq;
        m.problem = p.problem;
        m.n_theta = p.n_theta;
        (m.n_w, m.n_g) = (server.dims.n_w as u32, server.dims.n_g as u32);
        m.theta = p.theta;
        m.source = WarmSource::Network as u32;
        m.w[..w.len()].copy_from_slice(w);
        write_name(&mut m.predictor, "test");
        m
    }

    /// The first sampled instance that converges from the cold start (about 40% of raw
    /// PDG draws are infeasible).
    fn solvable(server: &mut SolveServer<Pdg>) -> (Box<ProblemMsg>, Box<TrajectoryMsg>) {
        let mut t: Box<TrajectoryMsg> = bytemuck::zeroed_box();
        for index in 0..20 {
            let p = problem(server, 5, index);
            if server.answer(&p, None, WarmUsed::FallbackLate, None, &mut t).status.is_success() {
                return (p, t);
            }
        }
        panic!("no solvable PDG instance in 20 draws");
    }

    #[test]
    fn a_warm_start_of_the_optimum_is_used_and_converges_at_once() {
        let mut server = SolveServer::new(Pdg::default(), SolverOptions::default(), MARGIN).unwrap();
        let (p, cold) = solvable(&mut server);
        assert_eq!(cold.warm, WarmUsed::FallbackLate as u32);
        assert_eq!((cold.seq, cold.warm_source), (5, 0));
        let n = server.dims;
        let mut warm = warm_for(&server, &p, &cold.w[..n.n_w]);
        warm.lambda[..n.n_g].copy_from_slice(&cold.lambda[..n.n_g]);
        warm.nu[..n.n_w].copy_from_slice(&cold.nu[..n.n_w]);
        assert_eq!(server.judge(&p, &warm), Verdict::Use);
        let mut t: Box<TrajectoryMsg> = bytemuck::zeroed_box();
        let a = server.answer(&p, Some(&warm), WarmUsed::FallbackLate, None, &mut t);
        assert_eq!(a.used, WarmUsed::Predictor);
        assert!(a.status.is_success());
        assert!(t.iterations < cold.iterations / 2, "{} vs cold {}", t.iterations, cold.iterations);
        assert!((t.cost - cold.cost).abs() <= 1e-6 * cold.cost.abs());
        assert_eq!((t.warm_source, toast_shared::read_name(&t.predictor)), (WarmSource::Network as u32, "test"));
    }

    #[test]
    fn a_lander_short_of_fuel_is_screened_and_ipopt_agrees_that_it_is_infeasible() {
        // An iteration limit that keeps the unscreened solve short (it would run
        // to 3000 or declare infeasibility).
        let options = SolverOptions { max_iter: 300, ..SolverOptions::default() };
        let mut server = SolveServer::new(Pdg::default(), options, MARGIN).unwrap();
        let (mut p, _) = solvable(&mut server);
        // 240 kg of propellant, where the minimum thrust burns 244.7 over the horizon.
        p.theta[6] = Pdg::default().params.dry_mass + 240.0;
        let mut t: Box<TrajectoryMsg> = bytemuck::zeroed_box();
        let a = server.answer(&p, None, WarmUsed::FallbackLate, None, &mut t);
        assert_eq!((a.status, a.ipopt_ns, t.iterations), (SolveStatus::ScreenedInfeasible, 0, 0));
        assert_eq!(SolveStatus::from_code(t.status), SolveStatus::ScreenedInfeasible);
        assert!(!SolveStatus::code_is_success(t.status));
        // Unscreened, IPOPT solves it and cannot converge.
        let mut server = server.with_screen(false);
        let a = server.answer(&p, None, WarmUsed::FallbackLate, None, &mut t);
        assert!(!a.status.is_success() && a.status != SolveStatus::ScreenedInfeasible, "{:?}", a.status);
        assert!(a.ipopt_ns > 0 && t.iterations > 0);
    }

    #[test]
    fn late_wrong_and_garbage_warm_starts_are_told_apart() {
        let server = SolveServer::new(Pdg::default(), SolverOptions::default(), MARGIN).unwrap();
        let p = problem(&server, 9, 0);
        let w = vec![0.0; server.dims.n_w];
        let mut old = warm_for(&server, &p, &w);
        old.seq = 8;
        assert_eq!(server.judge(&p, &old), Verdict::Stale);
        let mut nan = warm_for(&server, &p, &w);
        nan.w[3] = f64::NAN;
        assert!(matches!(server.judge(&p, &nan), Verdict::Refuse(_)));
        let mut other = warm_for(&server, &p, &w);
        other.theta[0] += 1.0;
        assert!(matches!(server.judge(&p, &other), Verdict::Refuse(_)));
        let mut bad = problem(&server, 10, 0);
        bad.n_theta = 3;
        assert!(server.check(&bad).is_err());
    }

    #[test]
    fn the_budget_is_what_is_left_of_the_cycle_or_the_fixed_one() {
        let server = SolveServer::new(Pdg::default(), SolverOptions::default(), MARGIN).unwrap();
        let mut p = problem(&server, 1, 0);
        assert_eq!(server.budget(&p, 1_000), None);
        p.deadline_ns = 100_000_000;
        assert_eq!(server.budget(&p, 20_000_000), Some(Duration::from_millis(75)));
        assert_eq!(server.budget(&p, 99_000_000), Some(Duration::ZERO));
        assert_eq!(server.budget(&p, 200_000_000), Some(Duration::ZERO));
        let fixed = SolverOptions { max_wall_time_s: Some(0.05), ..SolverOptions::default() };
        let server = SolveServer::new(Pdg::default(), fixed, MARGIN).unwrap();
        assert_eq!(server.budget(&p, 99_000_000), Some(Duration::from_millis(50)));
    }

    #[test]
    fn a_solve_that_cannot_converge_stops_at_its_budget_and_the_next_one_converges() {
        let mut server = SolveServer::new(Pdg::default(), SolverOptions::default(), MARGIN).unwrap();
        let mut t: Box<TrajectoryMsg> = bytemuck::zeroed_box();
        // The first sampled instance that does not converge within a 5 ms budget (a
        // short one: the budget must cut the solve well before its end).
        let (p, a) = (0..40)
            .map(|index| {
                let p = problem(&server, 3, index);
                let a = server.answer(&p, None, WarmUsed::FallbackLate, Some(Duration::from_millis(5)), &mut t);
                (p, a)
            })
            .find(|(_, a)| a.status.is_out_of_time())
            .expect("an instance that runs out of 5 ms");
        assert_eq!(SolveStatus::from_code(t.status), SolveStatus::MaximumWallTimeExceeded);
        assert_eq!(t.budget_us, 5_000);
        assert!(!SolveStatus::code_is_success(t.status) && a.ipopt_ns > 0);
        let cut_at = t.iterations;
        // Without a budget the same solve runs on, past where the budget stopped it.
        let unbounded = server.answer(&p, None, WarmUsed::FallbackLate, None, &mut t);
        assert!(!unbounded.status.is_out_of_time());
        assert!(t.iterations > cut_at, "{} vs {cut_at}", t.iterations);
        assert_eq!(t.budget_us, 0);
        // The budget does not stay with the server: a solvable instance converges after it.
        let (_, solved) = solvable(&mut server);
        assert!(SolveStatus::code_is_success(solved.status));
    }
}
