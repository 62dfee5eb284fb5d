//! The solver process's policy, without IPC: which warm start answers a problem, what to
//! solve from when none does, and the trajectory sent back. The `serve` command only
//! carries the messages and keeps the warm-start deadline.

use crate::{SolveStatus, Solver, SolverError, SolverOptions, WarmStart};
use std::time::Duration;
use thiserror::Error;
use toast_planner::{Ocp, ProblemSettings};
use toast_shared::msg::{Dims, Malformed, ProblemRef, TrajectoryMut, WarmStartRef};
use toast_shared::{WarmStartHeader, WarmUsed, write_name};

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
    /// The server of `problem` (built with `settings`) with IPOPT's `options`, keeping
    /// `margin` of each cycle for the reply.
    pub fn new(
        problem: P,
        settings: &ProblemSettings,
        options: SolverOptions,
        margin: Duration,
    ) -> Result<Self, ServeError> {
        let solver = Solver::new(problem, options)?;
        let nlp = solver.nlp();
        let dims = Dims::new(nlp.problem().name(), settings.iter(), nlp.n_theta(), nlp.n_w(), nlp.n_g());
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
    pub fn budget(&self, problem: &ProblemRef<'_>, now_ns: u64) -> Option<Duration> {
        if let Some(s) = self.solver.options().max_wall_time_s {
            return Some(Duration::from_secs_f64(s));
        }
        let deadline = problem.header.deadline_ns;
        (deadline > 0).then(|| Duration::from_nanos(deadline.saturating_sub(now_ns)).saturating_sub(self.margin))
    }

    /// The message sizes of this problem.
    pub fn dims(&self) -> &Dims {
        &self.dims
    }

    /// What to do with the warm start of `header` and `numbers`, received while waiting
    /// for the warm start of `problem`: another run's, or an earlier cycle's, is dropped.
    pub fn judge(&self, problem: &ProblemRef<'_>, header: &WarmStartHeader, numbers: &[f64]) -> Verdict {
        if header.run != problem.header.run || header.seq < problem.header.seq {
            return Verdict::Stale;
        }
        match WarmStartRef::new(header, numbers, problem, &self.dims) {
            Ok(_) => Verdict::Use,
            Err(e) => Verdict::Refuse(e),
        }
    }

    /// Solves `problem` (checked) from `warm` (judged [`Verdict::Use`]) or, without one,
    /// from the cold start for the reason `fallback`, within `budget`
    /// ([`budget`](Self::budget)), and writes the answer into `t`: everything but the
    /// process's clock readings (`*_ns` of receipt, wait and send).
    pub fn answer(
        &mut self,
        problem: &ProblemRef<'_>,
        warm: Option<&WarmStartRef<'_>>,
        fallback: WarmUsed,
        budget: Option<Duration>,
        t: TrajectoryMut<'_>,
    ) -> Answered {
        self.theta.copy_from_slice(problem.theta);
        let seq = problem.header.seq;
        let used = if warm.is_some() { WarmUsed::Predictor } else { fallback };
        let h = t.header;
        h.budget_us = budget.map_or(0, |b| u32::try_from(b.as_micros()).unwrap_or(u32::MAX));
        self.solver.set_time_budget(budget);
        let screened = if self.screen { self.solver.nlp().infeasibility(&self.theta) } else { None };
        if let Some(why) = &screened {
            eprintln!("toast-solver: problem {seq}: not solved, cannot be feasible: {why}");
        }
        let result = match warm {
            _ if screened.is_some() => Err(None),
            Some(w) => {
                self.solver.solve_warm(&self.theta, WarmStart { w: w.w, lambda: w.lambda, nu: w.nu }).map_err(Some)
            }
            None => self.solver.solve_cold(&self.theta).map_err(Some),
        };
        (h.run, h.seq, h.problem_sent_ns) = (problem.header.run, seq, problem.header.sent_ns);
        h.warm = used as u32;
        match warm {
            Some(w) => {
                h.warm_sent_ns = w.header.sent_ns;
                h.warm_source = w.header.source;
                h.predictor_compute_ns = w.header.compute_ns;
                h.predictor = w.header.predictor;
            }
            None => {
                (h.warm_sent_ns, h.warm_source, h.predictor_compute_ns) = (0, 0, 0);
                write_name(&mut h.predictor, "");
            }
        }
        match result {
            Ok(s) => {
                h.status = s.status.code();
                h.cost = s.cost;
                h.iterations = s.iterations as u32;
                h.ipopt_ns = s.solve_time.as_nanos() as u64;
                t.w.copy_from_slice(&s.w);
                t.lambda.copy_from_slice(&s.lambda);
                t.nu.copy_from_slice(&s.nu);
                Answered { used, status: s.status, ipopt_ns: h.ipopt_ns }
            }
            Err(error) => {
                let status = match error {
                    // Said above; the plant keeps its last plan.
                    None => SolveStatus::ScreenedInfeasible,
                    Some(e) => {
                        eprintln!("toast-solver: problem {seq}: {e}");
                        SolveStatus::InternalError
                    }
                };
                h.status = status.code();
                (h.cost, h.iterations, h.ipopt_ns) = (0.0, 0, 0);
                Answered { used, status, ipopt_ns: 0 }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use toast_planner::{Ocp, Pdg, Sampler};
    use toast_shared::msg::Owned;
    use toast_shared::{ProblemHeader, TrajectoryHeader, WarmSource};

    const MARGIN: Duration = Duration::from_millis(5);

    fn server(options: SolverOptions) -> SolveServer<Pdg> {
        SolveServer::new(Pdg::default(), &ProblemSettings::new(), options, MARGIN).unwrap()
    }

    fn problem(server: &SolveServer<Pdg>, seq: u64, index: u64) -> Owned<ProblemHeader> {
        let theta = Pdg::default().sample_theta(&mut Sampler::for_sample(11, index));
        let mut p: Owned<ProblemHeader> = Owned::default();
        let v = p.view_mut(&server.dims);
        (v.header.run, v.header.seq) = (77, seq);
        v.theta.copy_from_slice(&theta);
        p
    }

    /// A warm start for `p` echoing what the solver checks, with the given primal guess.
    fn warm_for(server: &SolveServer<Pdg>, p: &Owned<ProblemHeader>, w: &[f64]) -> Owned<WarmStartHeader> {
        let mut m: Owned<WarmStartHeader> = Owned::default();
        let v = m.view_mut(&server.dims);
        (v.header.run, v.header.seq) = (p.header.run, p.header.seq);
        v.header.source = WarmSource::Network as u32;
        v.theta.copy_from_slice(&p.numbers);
        v.w.copy_from_slice(w);
        write_name(&mut v.header.predictor, "test");
        m
    }

    fn answer(
        server: &mut SolveServer<Pdg>,
        p: &Owned<ProblemHeader>,
        warm: Option<&Owned<WarmStartHeader>>,
        budget: Option<Duration>,
        t: &mut Owned<TrajectoryHeader>,
    ) -> Answered {
        let dims = server.dims;
        let pv = p.view(&dims).unwrap();
        let wv = warm.map(|w| w.view(&pv, &dims).unwrap());
        server.answer(&pv, wv.as_ref(), WarmUsed::FallbackLate, budget, t.view_mut(&dims))
    }

    /// The first sampled instance that converges from the cold start (about 40% of raw
    /// PDG draws are infeasible).
    fn solvable(server: &mut SolveServer<Pdg>) -> (Owned<ProblemHeader>, Owned<TrajectoryHeader>) {
        let mut t = Owned::default();
        for index in 0..20 {
            let p = problem(server, 5, index);
            if answer(server, &p, None, None, &mut t).status.is_success() {
                return (p, t);
            }
        }
        panic!("no solvable PDG instance in 20 draws");
    }

    #[test]
    fn a_warm_start_of_the_optimum_is_used_and_converges_at_once() {
        let mut server = server(SolverOptions::default());
        let (p, cold) = solvable(&mut server);
        assert_eq!(cold.header.warm, WarmUsed::FallbackLate as u32);
        assert_eq!((cold.header.seq, cold.header.run, cold.header.warm_source), (5, 77, 0));
        let d = server.dims;
        let c = cold.view(&d).unwrap();
        let mut warm = warm_for(&server, &p, c.w);
        let v = warm.view_mut(&d);
        v.lambda.copy_from_slice(c.lambda);
        v.nu.copy_from_slice(c.nu);
        let pv = p.view(&d).unwrap();
        assert_eq!(server.judge(&pv, &warm.header, &warm.numbers), Verdict::Use);
        let mut t = Owned::default();
        let a = answer(&mut server, &p, Some(&warm), None, &mut t);
        assert_eq!(a.used, WarmUsed::Predictor);
        assert!(a.status.is_success());
        assert!(
            t.header.iterations < cold.header.iterations / 2,
            "{} vs cold {}",
            t.header.iterations,
            cold.header.iterations
        );
        assert!((t.header.cost - cold.header.cost).abs() <= 1e-6 * cold.header.cost.abs());
        assert_eq!(
            (t.header.warm_source, toast_shared::read_name(&t.header.predictor)),
            (WarmSource::Network as u32, "test")
        );
    }

    #[test]
    fn a_lander_short_of_fuel_is_screened_and_ipopt_agrees_that_it_is_infeasible() {
        // An iteration limit that keeps the unscreened solve short (it would run
        // to 3000 or declare infeasibility).
        let mut server = server(SolverOptions { max_iter: 300, ..SolverOptions::default() });
        let (mut p, _) = solvable(&mut server);
        // 240 kg of propellant, where the minimum thrust burns 244.7 over the horizon.
        p.numbers[6] = Pdg::default().params.dry_mass + 240.0;
        let mut t = Owned::default();
        let a = answer(&mut server, &p, None, None, &mut t);
        assert_eq!((a.status, a.ipopt_ns, t.header.iterations), (SolveStatus::ScreenedInfeasible, 0, 0));
        assert_eq!(SolveStatus::from_code(t.header.status), SolveStatus::ScreenedInfeasible);
        assert!(!SolveStatus::code_is_success(t.header.status));
        // Unscreened, IPOPT solves it and cannot converge.
        let mut server = server.with_screen(false);
        let a = answer(&mut server, &p, None, None, &mut t);
        assert!(!a.status.is_success() && a.status != SolveStatus::ScreenedInfeasible, "{:?}", a.status);
        assert!(a.ipopt_ns > 0 && t.header.iterations > 0);
    }

    #[test]
    fn late_foreign_wrong_and_garbage_warm_starts_are_told_apart() {
        let server = server(SolverOptions::default());
        let d = server.dims;
        let p = problem(&server, 9, 0);
        let pv = p.view(&d).unwrap();
        let w = vec![0.0; d.n_w];
        let judge = |m: &Owned<WarmStartHeader>| server.judge(&pv, &m.header, &m.numbers);
        let mut old = warm_for(&server, &p, &w);
        old.header.seq = 8;
        assert_eq!(judge(&old), Verdict::Stale);
        let mut foreign = warm_for(&server, &p, &w);
        foreign.header.run = 78;
        assert_eq!(judge(&foreign), Verdict::Stale);
        let mut nan = warm_for(&server, &p, &w);
        nan.numbers[d.n_theta + 3] = f64::NAN;
        assert!(matches!(judge(&nan), Verdict::Refuse(_)));
        let mut other = warm_for(&server, &p, &w);
        other.numbers[0] += 1.0;
        assert!(matches!(judge(&other), Verdict::Refuse(_)));
        let mut short = warm_for(&server, &p, &w);
        short.numbers.pop();
        assert!(matches!(judge(&short), Verdict::Refuse(_)));
    }

    #[test]
    fn the_budget_is_what_is_left_of_the_cycle_or_the_fixed_one() {
        let server = server(SolverOptions::default());
        let mut p = problem(&server, 1, 0);
        let d = server.dims;
        assert_eq!(server.budget(&p.view(&d).unwrap(), 1_000), None);
        p.header.deadline_ns = 100_000_000;
        let pv = p.view(&d).unwrap();
        assert_eq!(server.budget(&pv, 20_000_000), Some(Duration::from_millis(75)));
        assert_eq!(server.budget(&pv, 99_000_000), Some(Duration::ZERO));
        assert_eq!(server.budget(&pv, 200_000_000), Some(Duration::ZERO));
        let fixed = self::server(SolverOptions { max_wall_time_s: Some(0.05), ..SolverOptions::default() });
        assert_eq!(fixed.budget(&pv, 99_000_000), Some(Duration::from_millis(50)));
    }

    #[test]
    fn a_solve_that_cannot_converge_stops_at_its_budget_and_the_next_one_converges() {
        let mut server = server(SolverOptions::default());
        let mut t = Owned::default();
        // The first sampled instance that does not converge within a 5 ms budget (a
        // short one: the budget must cut the solve well before its end).
        let (p, a) = (0..40)
            .map(|index| {
                let p = problem(&server, 3, index);
                let a = answer(&mut server, &p, None, Some(Duration::from_millis(5)), &mut t);
                (p, a)
            })
            .find(|(_, a)| a.status.is_out_of_time())
            .expect("an instance that runs out of 5 ms");
        assert_eq!(SolveStatus::from_code(t.header.status), SolveStatus::MaximumWallTimeExceeded);
        assert_eq!(t.header.budget_us, 5_000);
        assert!(!SolveStatus::code_is_success(t.header.status) && a.ipopt_ns > 0);
        let cut_at = t.header.iterations;
        // Without a budget the same solve runs on, past where the budget stopped it.
        let unbounded = answer(&mut server, &p, None, None, &mut t);
        assert!(!unbounded.status.is_out_of_time());
        assert!(t.header.iterations > cut_at, "{} vs {cut_at}", t.header.iterations);
        assert_eq!(t.header.budget_us, 0);
        // The budget does not stay with the server: a solvable instance converges after it.
        let (_, solved) = solvable(&mut server);
        assert!(SolveStatus::code_is_success(solved.header.status));
    }
}
