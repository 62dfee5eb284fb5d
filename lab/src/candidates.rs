//! The selecting predictor's merit put to the test: an in-process closed loop (the
//! simulator's [`ClosedLoop`], no IPC, no clocks) in which, every cycle, each candidate
//! warm start of [`Source::Select`] is solved by IPOPT, so that the merit that ranked
//! them can be set against the iterations each actually took. The loop follows the
//! selected candidate's solution, as the pipeline does.

use serde::Serialize;
use std::time::Instant;
use toast_planner::{EventSchedule, Merit, Nlp, Ocp};
use toast_predictor::infer::Predictor;
use toast_predictor::serving::{Source, WarmStarter};
use toast_shared::msg::Owned;
use toast_shared::stats::{quantile, sorted};
use toast_shared::{ProblemHeader, TrajectoryHeader, WarmUsed};
use toast_simulator::ClosedLoop;
use toast_simulator::plant::Plant;
use toast_simulator::record::CycleClass;
use toast_solver::{Solver, SolverOptions, WarmStart};

/// What to run.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// Scenarios.
    pub scenarios: u32,
    /// Cycles per scenario at most.
    pub cycles: u32,
    /// Scenario seed.
    pub seed: u64,
    /// Scenario events.
    pub events: EventSchedule,
    /// Process noise ([`Plant::noise`]).
    pub noise: f64,
    /// Scenario starts ([`ClosedLoop::with_starts`]).
    pub starts: Vec<Vec<f64>>,
    /// Whose solution the loop follows: the selected candidate's (the pipeline's
    /// selecting predictor), or the network's (its `network alone` phase).
    pub follow: Follow,
}

/// Whose solution the study's loop follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Follow {
    /// The candidate the selecting predictor picks.
    Selected,
    /// The network's prediction, as a predictor serving the model alone does.
    Network,
}

/// One candidate of one cycle and what IPOPT made of it.
#[derive(Debug, Clone, Serialize)]
pub struct Tried {
    /// `network`, `shift` or `shift-rollout`.
    pub source: String,
    /// Its merit's parts.
    pub primal: f64,
    /// See [`Merit::dual`].
    pub dual: f64,
    /// See [`Merit::complementarity`].
    pub complementarity: f64,
    /// See [`Merit::dual_corrected`].
    pub dual_corrected: f64,
    /// [`Merit::value`].
    pub merit: f64,
    /// IPOPT iterations from it.
    pub iterations: usize,
    /// Whether that solve converged.
    pub solved: bool,
    /// IPOPT time, ms.
    pub ipopt_ms: f64,
}

/// One cycle of the study.
#[derive(Debug, Clone, Serialize)]
pub struct Cycle {
    /// Scenario index.
    pub scenario: u32,
    /// MPC step.
    pub step: u32,
    /// `start`, `event` or `steady`.
    pub class: &'static str,
    /// The events of this cycle, if any.
    pub event: Option<String>,
    /// Whether it began within the problem's near-goal distance of the goal
    /// ([`toast_planner::Mission::near_goal_distance`]; the rover's 3 m), after the start (the simulator report's
    /// `near-goal` class, [`toast_simulator::record::CycleRecord::near_goal`]).
    pub near_goal: bool,
    /// Every candidate, in the predictor's order.
    pub tried: Vec<Tried>,
    /// Index of the one selected ([`toast_predictor::serving::selected`]).
    pub selected: usize,
    /// Index of the one whose solution the loop followed ([`StudyOptions::follow`]).
    pub followed: usize,
    /// IPOPT iterations of the SPEC cold start, for reference.
    pub cold_iterations: usize,
    /// IPOPT iterations of the SPEC cold start sent as a warm start (multipliers zero,
    /// the warm settings), as the A/B's `cold` phase sends it.
    pub cold_phase_iterations: usize,
}

/// Iterations of each policy over some cycles.
#[derive(Debug, Clone, Serialize, Default)]
pub struct PolicyMeans {
    /// Cycles.
    pub cycles: usize,
    /// Cycles with a shift candidate.
    pub with_shift: usize,
    /// Mean iterations of the selected candidate.
    pub selected: f64,
    /// Of the network's prediction.
    pub network: f64,
    /// Of the shift (where there is none: the SPEC cold start, solved with the cold
    /// settings).
    pub shift: f64,
    /// Of the shifted controls' rollout (the cold start where there is none).
    pub shift_rollout: f64,
    /// Of the re-timed last plan, where the problem offers it ([`Ocp::retimed_plans`];
    /// the cold start where there is no plan).
    pub stretch: Option<f64>,
    /// Of the best candidate in hindsight.
    pub oracle: f64,
    /// Of the SPEC cold start.
    pub cold: f64,
    /// Of the SPEC cold start sent as a warm start, as the A/B's `cold` phase does.
    pub cold_phase: f64,
}

/// What the study found.
#[derive(Debug, Clone, Serialize)]
pub struct StudyReport {
    /// Spearman's rank correlation of merit and iterations over every candidate of
    /// every cycle.
    pub spearman: f64,
    /// Share of the candidate pairs of a cycle with different iterations that the merit
    /// orders the same way.
    pub pair_agreement: f64,
    /// Candidate pairs compared.
    pub pairs: usize,
    /// Share of cycles (with two or more candidates) whose selected candidate took the
    /// fewest iterations (ties count).
    pub picked_best: f64,
    /// Cycles where the selected candidate took more iterations than the shift.
    pub worse_than_shift: usize,
    /// Mean extra iterations over those cycles.
    pub worse_than_shift_by: f64,
    /// Merit evaluation time per candidate, microseconds: median and p99.
    pub merit_us_p50: f64,
    /// See `merit_us_p50`.
    pub merit_us_p99: f64,
    /// Policies over all cycles, then by class.
    pub all: PolicyMeans,
    /// Steady cycles.
    pub steady: PolicyMeans,
    /// Event cycles.
    pub event: PolicyMeans,
    /// Scenario starts.
    pub start: PolicyMeans,
    /// Cycles within the problem's near-goal distance of the goal (any class): each
    /// candidate and the cold start on the same instances.
    pub near_goal: PolicyMeans,
}

/// Runs the study of `model` on `problem`; `progress` is called after each cycle.
pub fn study<P: Ocp + Clone>(
    problem: P,
    settings: &toast_planner::ProblemSettings,
    model: Predictor<P>,
    solver_options: SolverOptions,
    opts: &StudyOptions,
    mut progress: impl FnMut(u32),
) -> Result<(Vec<Cycle>, StudyReport), String> {
    let mut lp = ClosedLoop::new(problem.clone(), settings, opts.seed, Plant { noise: opts.noise })
        .and_then(|lp| lp.with_events(opts.events.clone()))
        .and_then(|lp| lp.with_starts(opts.starts.clone()))
        .map_err(|e| e.to_string())?;
    let mut starter = WarmStarter::new(problem.clone(), settings, Source::Select(Box::new(model)), "study")?;
    let mut solver = Solver::new(problem.clone(), solver_options).map_err(|e| e.to_string())?;
    let mut timing = Nlp::new(problem).map_err(|e| e.to_string())?;
    let (mut scratch, mut work) = (timing.scratch(), timing.merit_work());
    let (mut cold_w, zero_w, zero_g) = (vec![0.0; timing.n_w()], vec![0.0; timing.n_w()], vec![0.0; timing.n_g()]);
    let dims = *lp.dims();
    let mut msg: Owned<ProblemHeader> = Owned::default();
    let mut traj: Owned<TrajectoryHeader> = Owned::default();
    let (mut cycles, mut merit_us) = (Vec::new(), Vec::new());
    let mut seq = 0u64;
    for scenario in 0..opts.scenarios {
        lp.start(0, scenario);
        while lp.step() < opts.cycles && !lp.reached() {
            seq += 1;
            lp.problem(seq, msg.view_mut(&dims));
            let theta = msg.numbers.clone();
            let candidates = starter.candidates(seq, msg.header.mpc_step, &theta).map_err(|e| e.to_string())?.to_vec();
            timing.set_theta(&theta).map_err(|e| e.to_string())?;
            for c in &candidates {
                let t0 = Instant::now();
                std::hint::black_box(timing.merit(&c.w, &c.lambda, &c.nu, &mut scratch, &mut work));
                merit_us.push(t0.elapsed().as_secs_f64() * 1e6);
            }
            let selected = toast_predictor::serving::selected(&candidates);
            let mut tried = Vec::new();
            let mut followed_index = selected;
            for (k, c) in candidates.iter().enumerate() {
                let s = solver
                    .solve_warm(&theta, WarmStart { w: &c.w, lambda: &c.lambda, nu: &c.nu })
                    .map_err(|e| e.to_string())?;
                tried.push(tried_of(c.source.name(), &c.merit, s));
                let followed = match opts.follow {
                    Follow::Selected => k == selected,
                    Follow::Network => c.source == toast_shared::WarmSource::Network,
                };
                if followed {
                    followed_index = k;
                    let t = traj.view_mut(&dims);
                    let h = t.header;
                    h.seq = seq;
                    h.status = s.status.code();
                    h.iterations = s.iterations as u32;
                    h.cost = s.cost;
                    h.ipopt_ns = s.solve_time.as_nanos() as u64;
                    h.warm = WarmUsed::Predictor as u32;
                    h.warm_source = c.source as u32;
                    t.w.copy_from_slice(&s.w);
                    t.lambda.copy_from_slice(&s.lambda);
                    t.nu.copy_from_slice(&s.nu);
                }
            }
            let cold_iterations = solver.solve_cold(&theta).map_err(|e| e.to_string())?.iterations;
            timing.cold_start(&mut cold_w);
            let as_warm = WarmStart { w: &cold_w, lambda: &zero_g, nu: &zero_w };
            let cold_phase_iterations = solver.solve_warm(&theta, as_warm).map_err(|e| e.to_string())?.iterations;
            starter.observe(&traj.header, &traj.numbers);
            let view = traj.view(&dims).map_err(|e| e.to_string())?;
            let rec = lp.apply(seq, Some(&view)).map_err(|e| e.to_string())?;
            cycles.push(Cycle {
                scenario,
                step: rec.step,
                class: CycleClass::of(&rec).name(),
                event: rec.event.clone(),
                near_goal: rec.near_goal(),
                tried,
                selected,
                followed: followed_index,
                cold_iterations,
                cold_phase_iterations,
            });
            progress(1);
        }
    }
    let report = summarize(&cycles, &merit_us);
    Ok((cycles, report))
}

fn tried_of(source: &str, m: &Merit, s: &toast_solver::Solution) -> Tried {
    Tried {
        source: source.into(),
        primal: m.primal,
        dual: m.dual,
        complementarity: m.complementarity,
        dual_corrected: m.dual_corrected,
        merit: m.value(),
        iterations: s.iterations,
        solved: s.status.is_success(),
        ipopt_ms: s.solve_time.as_secs_f64() * 1e3,
    }
}

/// Average ranks of `v` (ties share their mean rank).
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
            j += 1;
        }
        for &k in &order[i..=j] {
            r[k] = (i + j) as f64 / 2.0;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation (Pearson's of the ranks); NaN for fewer than two points.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    if ra.len() < 2 {
        return f64::NAN;
    }
    let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = ra.iter().map(|x| (x - ma) * (x - ma)).sum();
    let vb: f64 = rb.iter().map(|y| (y - mb) * (y - mb)).sum();
    cov / (va * vb).sqrt()
}

fn means(cycles: &[&Cycle]) -> PolicyMeans {
    let n = cycles.len();
    if n == 0 {
        return PolicyMeans::default();
    }
    let mean = |f: &dyn Fn(&Cycle) -> usize| cycles.iter().map(|c| f(c) as f64).sum::<f64>() / n as f64;
    let of = |c: &Cycle, name: &str| c.tried.iter().find(|t| t.source == name).map(|t| t.iterations);
    PolicyMeans {
        cycles: n,
        with_shift: cycles.iter().filter(|c| of(c, "shift").is_some()).count(),
        selected: mean(&|c| c.tried[c.selected].iterations),
        network: mean(&|c| of(c, "network").unwrap_or(c.cold_iterations)),
        shift: mean(&|c| of(c, "shift").unwrap_or(c.cold_iterations)),
        shift_rollout: mean(&|c| of(c, "shift-rollout").unwrap_or(c.cold_iterations)),
        stretch: cycles
            .iter()
            .any(|c| of(c, "stretch").is_some())
            .then(|| mean(&|c| of(c, "stretch").unwrap_or(c.cold_iterations))),
        oracle: mean(&|c| c.tried.iter().map(|t| t.iterations).min().unwrap_or(0)),
        cold: mean(&|c| c.cold_iterations),
        cold_phase: mean(&|c| c.cold_phase_iterations),
    }
}

fn summarize(cycles: &[Cycle], merit_us: &[f64]) -> StudyReport {
    let (mut merits, mut iters) = (Vec::new(), Vec::new());
    let (mut agree, mut pairs, mut multi, mut best) = (0usize, 0usize, 0usize, 0usize);
    let (mut worse, mut worse_by) = (0usize, 0.0);
    for c in cycles {
        for t in &c.tried {
            // An infinite merit ranks last; Spearman needs finite numbers.
            merits.push(if t.merit.is_finite() { t.merit } else { f64::MAX });
            iters.push(t.iterations as f64);
        }
        for a in 0..c.tried.len() {
            for b in a + 1..c.tried.len() {
                let (ta, tb) = (&c.tried[a], &c.tried[b]);
                if ta.iterations != tb.iterations {
                    pairs += 1;
                    agree += usize::from((ta.merit < tb.merit) == (ta.iterations < tb.iterations));
                }
            }
        }
        if c.tried.len() > 1 {
            multi += 1;
            let min = c.tried.iter().map(|t| t.iterations).min().unwrap_or(0);
            best += usize::from(c.tried[c.selected].iterations == min);
        }
        if let Some(s) = c.tried.iter().find(|t| t.source == "shift") {
            let chosen = c.tried[c.selected].iterations;
            if chosen > s.iterations {
                worse += 1;
                worse_by += (chosen - s.iterations) as f64;
            }
        }
    }
    let class = |name: &str| means(&cycles.iter().filter(|c| c.class == name).collect::<Vec<_>>());
    let us = sorted(merit_us.to_vec());
    StudyReport {
        spearman: spearman(&merits, &iters),
        pair_agreement: if pairs > 0 { agree as f64 / pairs as f64 } else { f64::NAN },
        pairs,
        picked_best: if multi > 0 { best as f64 / multi as f64 } else { f64::NAN },
        worse_than_shift: worse,
        worse_than_shift_by: if worse > 0 { worse_by / worse as f64 } else { 0.0 },
        merit_us_p50: quantile(&us, 0.5),
        merit_us_p99: quantile(&us, 0.99),
        all: means(&cycles.iter().collect::<Vec<_>>()),
        steady: class("steady"),
        event: class("event"),
        start: class("start"),
        near_goal: means(&cycles.iter().filter(|c| c.near_goal).collect::<Vec<_>>()),
    }
}

/// The report as Markdown.
pub fn markdown(r: &StudyReport, what: &str) -> String {
    let mut out = format!("# Candidate warm starts by merit: {what}\n\n");
    out += &format!(
        "- Spearman rank correlation of merit and IPOPT iterations, every candidate of every cycle: {:.3}\n",
        r.spearman
    );
    out += &format!(
        "- candidate pairs of one cycle ordered the same by merit and by iterations: {:.1}% of {}\n",
        100.0 * r.pair_agreement,
        r.pairs
    );
    out += &format!(
        "- the selected candidate took the fewest iterations in {:.1}% of the cycles with a choice\n",
        100.0 * r.picked_best
    );
    out += &format!(
        "- selected worse than the shift in {} cycles, by {:.1} iterations on average there\n",
        r.worse_than_shift, r.worse_than_shift_by
    );
    out += &format!("- merit per candidate: {:.1} us median, {:.1} us p99\n\n", r.merit_us_p50, r.merit_us_p99);
    let stretch = r.all.stretch.is_some();
    out += "| cycles | count | with shift | selected | network | shift | shift-rollout |";
    out += if stretch { " stretch |" } else { "" };
    out += " best in hindsight | cold | cold phase |\n";
    out += &"|---".repeat(if stretch { 11 } else { 10 });
    out += "|\n";
    let classes = [("all", &r.all), ("steady", &r.steady), ("event", &r.event), ("start", &r.start)];
    for (name, m) in classes.into_iter().chain([("near-goal", &r.near_goal)]) {
        if m.cycles == 0 {
            continue;
        }
        out += &format!(
            "| {name} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} |",
            m.cycles, m.with_shift, m.selected, m.network, m.shift, m.shift_rollout
        );
        if stretch {
            // A class without any plan (the starts) counts the cold start, as the shift does.
            out += &format!(" {:.2} |", m.stretch.unwrap_or(m.shift));
        }
        out += &format!(" {:.2} | {:.2} | {:.2} |\n", m.oracle, m.cold, m.cold_phase);
    }
    out += "\nMean IPOPT iterations per cycle. Where a cycle has no shift candidate (a scenario's start, or after a \
            failed solve) the shift, shift-rollout and stretch columns count the SPEC cold start solved with the cold \
            settings (the shift baseline sends the cold start too, but as a warm start). Near-goal: the cycles after \
            the start that begin within the problem's near-goal distance of the goal (`Mission::near_goal_distance`), of any class, every column on the same instances. Cold: the \
            SPEC cold start solved with the cold settings; cold phase: the same start sent as a warm start \
            (multipliers zero, the warm settings), as the A/B's cold phase does.\n";
    out
}

#[cfg(test)]
mod tests {
    use super::spearman;

    #[test]
    fn spearman_is_one_for_monotone_minus_one_for_reversed_and_handles_ties() {
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0], &[10.0, 20.0, 25.0, 100.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        let tied = spearman(&[1.0, 1.0, 2.0, 3.0], &[5.0, 6.0, 7.0, 8.0]);
        assert!(tied > 0.9 && tied < 1.0, "{tied}");
        assert!(spearman(&[1.0], &[2.0]).is_nan());
    }
}
