//! Held-out evaluation on fresh seeds: instances sampled from seeds that no dataset and
//! no earlier decision used (drawn at random where none is given, and recorded), each
//! solved cold and warm from a model's prediction by one IPOPT in this process, the two
//! orders alternating from instance to instance so that neither solve always runs
//! second. What the speedup of a model is, with its spread over seeds.

use crate::eval::report::Dist;
use serde::{Deserialize, Serialize};
use std::path::Path;
use toast_planner::{Ocp, ProblemSettings, Sampler};
use toast_predictor::infer::{Conditioning, Predictor};
use toast_solver::{Solution, Solver, SolverOptions, WarmStart};

/// Format tag of `heldout.json`.
pub const HELDOUT_FORMAT: &str = "toast-rt heldout 1";

/// What to run.
#[derive(Debug, Clone)]
pub struct HeldoutOptions {
    /// The sampling seeds.
    pub seeds: Vec<u64>,
    /// Instances per seed (samples `0..count` of each).
    pub count: u64,
    /// IPOPT settings of both solves.
    pub solver: SolverOptions,
    /// Overrides of the model's warm-start conditioning.
    pub conditioning: Conditioning,
}

/// One solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Solve {
    /// IPOPT's status name.
    pub status: String,
    /// Whether it converged.
    pub success: bool,
    /// Iterations.
    pub iterations: usize,
    /// IPOPT wall time, ms.
    pub time_ms: f64,
    /// Of it, function and derivative evaluations, ms.
    pub evaluations_ms: f64,
    /// Of it, the KKT factorizations and solves (faer), ms.
    pub kkt_ms: f64,
    /// Objective at the end.
    pub cost: f64,
}

impl Solve {
    fn of(s: &Solution) -> Self {
        let k = s.work.kkt;
        Self {
            status: s.status.name().into(),
            success: s.status.is_success(),
            iterations: s.iterations,
            time_ms: s.solve_time.as_secs_f64() * 1e3,
            evaluations_ms: s.work.evaluations.as_secs_f64() * 1e3,
            kkt_ms: (k.analysis_ns + k.factor_ns + k.solve_ns) as f64 / 1e6,
            cost: s.cost,
        }
    }
}

/// One instance, solved both ways.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Instance {
    /// Its seed.
    pub seed: u64,
    /// Its sample index.
    pub index: u64,
    /// From the cold start.
    pub cold: Solve,
    /// From the prediction.
    pub warm: Solve,
}

/// What one seed gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedSummary {
    /// The seed.
    pub seed: u64,
    /// Instances.
    pub instances: usize,
    /// Instances where the warm solve ended otherwise than the cold one (success or not).
    pub status_changed: usize,
    /// Cold solves that converged.
    pub cold_converged: usize,
    /// Warm solves that converged.
    pub warm_converged: usize,
    /// Cold iterations over all instances.
    pub cold_iterations: Dist,
    /// Warm iterations over all instances.
    pub warm_iterations: Dist,
    /// Cold IPOPT time, ms.
    pub cold_ms: Dist,
    /// Warm IPOPT time, ms.
    pub warm_ms: Dist,
    /// `1 - mean warm time / mean cold time`, %.
    pub time_reduction_percent: f64,
    /// `1 - mean warm iterations / mean cold iterations`, %.
    pub iteration_reduction_percent: f64,
    /// Warm solves above 3x the cold mean iterations.
    pub warm_over_3x_cold_mean: usize,
    /// Mean time per iteration, cold and warm, ms (what a warm iteration costs).
    pub ms_per_iteration: (f64, f64),
    /// Of the mean time, evaluations and KKT work, cold and warm, ms.
    pub evaluations_ms: (f64, f64),
    /// The same for the KKT work.
    pub kkt_ms: (f64, f64),
    /// Where both converged: warm optima cheaper and dearer than the cold ones (other
    /// local optima).
    pub warm_cheaper_dearer: (usize, usize),
}

/// Everything `toast-lab heldout` measured (its `heldout.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeldoutReport {
    /// [`HELDOUT_FORMAT`].
    pub format: String,
    /// The model.
    pub model: String,
    /// Its problem.
    pub problem: String,
    /// The problem's settings.
    pub settings: ProblemSettings,
    /// Cores the process could use.
    pub cores: usize,
    /// IPOPT settings.
    pub solver: SolverOptions,
    /// The warm-start conditioning used (repair steps, dual floor).
    pub conditioning: (usize, bool),
    /// Per seed.
    pub seeds: Vec<SeedSummary>,
    /// Every solve.
    pub instances: Vec<Instance>,
}

fn summary(seed: u64, rows: &[&Instance]) -> SeedSummary {
    let d = |f: &dyn Fn(&Instance) -> f64| Dist::of(rows.iter().map(|r| f(r)).collect());
    let (ci, wi) = (d(&|r| r.cold.iterations as f64), d(&|r| r.warm.iterations as f64));
    let (ct, wt) = (d(&|r| r.cold.time_ms), d(&|r| r.warm.time_ms));
    let mean = |f: &dyn Fn(&Instance) -> f64| rows.iter().map(|r| f(r)).sum::<f64>() / rows.len().max(1) as f64;
    let both: Vec<&&Instance> = rows.iter().filter(|r| r.cold.success && r.warm.success).collect();
    let gap = |r: &Instance| r.warm.cost - r.cold.cost;
    let tol = |r: &Instance| 1e-6 * r.cold.cost.abs().max(1.0);
    SeedSummary {
        seed,
        instances: rows.len(),
        status_changed: rows.iter().filter(|r| r.cold.success != r.warm.success).count(),
        cold_converged: rows.iter().filter(|r| r.cold.success).count(),
        warm_converged: rows.iter().filter(|r| r.warm.success).count(),
        time_reduction_percent: 100.0 * (1.0 - wt.mean / ct.mean),
        iteration_reduction_percent: 100.0 * (1.0 - wi.mean / ci.mean),
        warm_over_3x_cold_mean: rows.iter().filter(|r| r.warm.iterations as f64 > 3.0 * ci.mean).count(),
        ms_per_iteration: (ct.mean / ci.mean.max(1e-9), wt.mean / wi.mean.max(1e-9)),
        evaluations_ms: (mean(&|r| r.cold.evaluations_ms), mean(&|r| r.warm.evaluations_ms)),
        kkt_ms: (mean(&|r| r.cold.kkt_ms), mean(&|r| r.warm.kkt_ms)),
        warm_cheaper_dearer: (
            both.iter().filter(|r| gap(r) < -tol(r)).count(),
            both.iter().filter(|r| gap(r) > tol(r)).count(),
        ),
        cold_iterations: ci,
        warm_iterations: wi,
        cold_ms: ct,
        warm_ms: wt,
    }
}

/// Runs the held-out evaluation of the model at `stem` on `problem` (built with
/// `settings`); `progress(done, total)` after every instance.
pub fn heldout<P: Ocp + Clone + 'static>(
    problem: P,
    settings: &ProblemSettings,
    stem: &Path,
    o: &HeldoutOptions,
    progress: impl FnMut(usize, usize),
) -> Result<HeldoutReport, String> {
    let mut reports = heldout_side_by_side(problem, settings, &[stem], o, || (), progress)?;
    reports.pop().ok_or_else(|| "no model".to_string())
}

/// The held-out evaluation of several models of one problem side by side: every instance
/// is solved cold once and warm from each model's prediction, by one IPOPT in this
/// process, the order of the solves rotating from instance to instance. So two models
/// are compared on the same instances, against the same cold solves, under the same
/// load, which separate runs cannot give (the same cold solves moved by a third between
/// two runs on the project's VM). One report per model, in the order of `stems`; every
/// report holds the shared cold solves. `loaded()` runs once every model has loaded,
/// before the first solve (so that what a caller prints then follows no refusal).
pub fn heldout_side_by_side<P: Ocp + Clone + 'static>(
    problem: P,
    settings: &ProblemSettings,
    stems: &[&Path],
    o: &HeldoutOptions,
    loaded: impl FnOnce(),
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<HeldoutReport>, String> {
    if stems.is_empty() {
        return Err("no model to evaluate".into());
    }
    let mut predictors = Vec::with_capacity(stems.len());
    for stem in stems {
        let mut p = Predictor::load(stem, problem.clone()).map_err(|e| format!("{}: {e}", stem.display()))?;
        p.condition(o.conditioning);
        if let Some(first) = predictors.first().map(|f: &Predictor<P>| &f.model)
            && (first.problem != p.model.problem || first.problem_settings != p.model.problem_settings)
        {
            return Err(format!(
                "{}: a model of {} ({}), not of {} ({}) as the first: side by side needs one problem",
                stem.display(),
                p.model.problem,
                p.model.problem_settings,
                first.problem,
                first.problem_settings
            ));
        }
        predictors.push(p);
    }
    let mut solver = Solver::new(problem.clone(), o.solver.clone()).map_err(|e| e.to_string())?;
    loaded();
    let total = o.seeds.len() * o.count as usize;
    let mut instances: Vec<Vec<Instance>> = vec![Vec::with_capacity(total); predictors.len()];
    for &seed in &o.seeds {
        for index in 0..o.count {
            let theta = problem.sample_theta(&mut Sampler::for_sample(seed, index));
            for p in &mut predictors {
                p.predict(&theta).map_err(|e| format!("seed {seed} sample {index}: {e}"))?;
            }
            // Solve k of n + 1: 0 cold, m + 1 warm from model m. The order rotates by
            // one per instance, so that no solve always follows another (with one model:
            // cold first on even instances, warm first on odd ones).
            let n = predictors.len() + 1;
            let mut solves: Vec<Option<Solve>> = vec![None; n];
            for k in (0..n).map(|k| (k + index as usize) % n) {
                let solved = if k == 0 {
                    solver.solve_cold(&theta)
                } else {
                    let p = &predictors[k - 1];
                    solver.solve_warm(&theta, WarmStart { w: &p.w, lambda: &p.lambda, nu: &p.nu })
                };
                solves[k] = Some(solved.map(Solve::of).map_err(|e| e.to_string())?);
            }
            let mut solves = solves.into_iter().flatten();
            let cold = solves.next().ok_or("no cold solve")?;
            for (m, warm) in solves.enumerate() {
                instances[m].push(Instance { seed, index, cold: cold.clone(), warm });
            }
            progress(instances[0].len(), total);
        }
    }
    Ok(predictors
        .iter()
        .zip(instances)
        .map(|(p, instances)| HeldoutReport {
            format: HELDOUT_FORMAT.into(),
            model: p.model.name.clone(),
            problem: p.model.problem.clone(),
            settings: settings.clone(),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            solver: o.solver.clone(),
            conditioning: (p.repair, p.floor_duals),
            seeds: o
                .seeds
                .iter()
                .map(|&s| summary(s, &instances.iter().filter(|i| i.seed == s).collect::<Vec<_>>()))
                .collect(),
            instances,
        })
        .collect())
}

/// The side-by-side table of [`heldout_side_by_side`]'s reports: per seed, each
/// model's time and iteration reductions against the shared cold solves, and each
/// model's difference from the first.
pub fn side_by_side_markdown(reports: &[HeldoutReport]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let Some(first) = reports.first() else { return s };
    let _ = writeln!(
        s,
        "# Side by side on fresh seeds ({}, settings {}; {} core(s)): less IPOPT time (fewer iterations), %, against the same cold solves\n",
        first.problem, first.settings, first.cores
    );
    let _ = write!(s, "| seed |");
    for r in reports {
        let _ = write!(s, " {} |", r.model);
    }
    for r in &reports[1..] {
        let _ = write!(s, " {} minus {} (points) |", r.model, first.model);
    }
    let _ = writeln!(s, "\n|{}", "---|".repeat(2 * reports.len()));
    let row = |s: &mut String, label: &str, pick: &dyn Fn(&HeldoutReport) -> (f64, f64)| {
        let _ = write!(s, "| {label} |");
        for r in reports {
            let (t, i) = pick(r);
            let _ = write!(s, " {t:.1} ({i:.1}) |");
        }
        let (t0, i0) = pick(first);
        for r in &reports[1..] {
            let (t, i) = pick(r);
            let _ = write!(s, " {:+.1} ({:+.1}) |", t - t0, i - i0);
        }
        let _ = writeln!(s);
    };
    for (k, seed) in first.seeds.iter().enumerate() {
        row(&mut s, &seed.seed.to_string(), &|r| {
            let x = &r.seeds[k];
            (x.time_reduction_percent, x.iteration_reduction_percent)
        });
    }
    row(&mut s, "mean", &|r| {
        let n = r.seeds.len().max(1) as f64;
        (
            r.seeds.iter().map(|x| x.time_reduction_percent).sum::<f64>() / n,
            r.seeds.iter().map(|x| x.iteration_reduction_percent).sum::<f64>() / n,
        )
    });
    s
}

impl HeldoutReport {
    /// The Markdown table: one row per seed, then the mean and range over the seeds.
    pub fn markdown(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let (repair, floor) = self.conditioning;
        let _ = writeln!(
            s,
            "# {} on fresh seeds ({}, settings {}; {} core(s); repair {repair}, dual floor {floor})\n",
            self.model, self.problem, self.settings, self.cores
        );
        let _ = writeln!(
            s,
            "| seed | instances | converged cold / warm | status changed | iterations cold -> warm | fewer (%) | IPOPT ms cold -> warm | less time (%) | warm max it (x cold mean) | over 3x | ms/iteration cold / warm |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &self.seeds {
            let _ = writeln!(
                s,
                "| {} | {} | {} / {} | {} | {:.1} -> {:.1} | {:.1} | {:.1} -> {:.1} | {:.1} | {:.0} ({:.1}x) | {} | {:.3} / {:.3} |",
                r.seed,
                r.instances,
                r.cold_converged,
                r.warm_converged,
                r.status_changed,
                r.cold_iterations.mean,
                r.warm_iterations.mean,
                r.iteration_reduction_percent,
                r.cold_ms.mean,
                r.warm_ms.mean,
                r.time_reduction_percent,
                r.warm_iterations.max,
                r.warm_iterations.max / r.cold_iterations.mean,
                r.warm_over_3x_cold_mean,
                r.ms_per_iteration.0,
                r.ms_per_iteration.1,
            );
        }
        let spread = |f: &dyn Fn(&SeedSummary) -> f64| {
            let v: Vec<f64> = self.seeds.iter().map(f).collect();
            let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
            let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            format!("{mean:.1} [{lo:.1}, {hi:.1}]")
        };
        let _ = writeln!(
            s,
            "\nOver the {} seeds, mean [range]: {}% less IPOPT time, {}% fewer iterations.",
            self.seeds.len(),
            spread(&|r| r.time_reduction_percent),
            spread(&|r| r.iteration_reduction_percent)
        );
        let _ = writeln!(
            s,
            "Where the time goes, mean ms per solve (cold / warm): evaluations {}, KKT {}.",
            self.seeds
                .iter()
                .map(|r| format!("{:.2} / {:.2}", r.evaluations_ms.0, r.evaluations_ms.1))
                .collect::<Vec<_>>()
                .join(", "),
            self.seeds.iter().map(|r| format!("{:.2} / {:.2}", r.kkt_ms.0, r.kkt_ms.1)).collect::<Vec<_>>().join(", ")
        );
        s
    }
}
