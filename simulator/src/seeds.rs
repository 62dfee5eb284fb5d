//! One A/B run repeated on several seeds, set side by side: each phase's numbers as a
//! ratio to a baseline phase of the same run (so that a seed's harder scenarios cancel
//! out), per seed and as the mean with the smallest and largest over the seeds. A
//! result on one seed says little about the next; the spread says how much.

use serde::Serialize;

use crate::record::{PhaseReport, Stats};

/// A number of a phase, by name.
pub type Metric = (&'static str, fn(&PhaseReport) -> f64);

/// The numbers set side by side, each a ratio of a phase's to the baseline's.
pub const METRICS: [Metric; 6] = [
    ("mean IPOPT", |p| p.ipopt_ms.mean),
    ("mean cycle", |p| p.cycle_ms.mean),
    ("median cycle", |p| p.cycle_ms.p50),
    ("mean iterations", |p| p.iterations.mean),
    ("steady mean IPOPT", |p| class_mean(p, "steady")),
    ("event mean IPOPT", |p| class_mean(p, "event")),
];

fn class_mean(p: &PhaseReport, class: &str) -> f64 {
    p.classes.iter().find(|c| c.class == class && c.cycles > 0).map_or(f64::NAN, |c| c.ipopt_ms.mean)
}

fn class_iterations(p: &PhaseReport, class: &str) -> f64 {
    p.classes.iter().find(|c| c.class == class && c.cycles > 0).map_or(f64::NAN, |c| c.iterations.mean)
}

/// The name of the metric of a class's mean iterations: one per class of cycle the
/// runs hold (steady, event, each event kind, start, near-goal), so that a warm start
/// that loses on one kind of event shows there.
fn class_metric(class: &str) -> String {
    format!("{class} mean iters")
}

/// A phase's name: the predictor of its warm starts (`shift`, `select:STEM`, ...).
pub fn phase_name(p: &PhaseReport) -> String {
    p.predictors.first().cloned().unwrap_or_else(|| format!("phase {}", p.phase))
}

/// One phase's ratios to the baseline over the seeds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PhaseAcross {
    /// The phase's name ([`phase_name`]).
    pub phase: String,
    /// Per metric (in [`METRICS`] order): its name, the ratio on each seed (in the order
    /// of the runs given; NaN where either side has no such cycles), and their mean, min
    /// and max over the seeds that have it.
    pub metrics: Vec<MetricAcross>,
    /// Cycles solved from the solver's own cold start, summed over the runs.
    pub fallbacks: usize,
    /// Cycles that missed their plan, summed over the runs.
    pub missed: usize,
    /// Cycles moved by a feasible iterate of a solve stopped at its budget, summed over
    /// the runs.
    pub iterates: usize,
    /// Cycles both of the solver's lanes solved (a race), summed over the runs.
    pub raced: usize,
    /// Cycles of a raced phase the predictor's lane answered, summed over the runs.
    pub predictor_won: usize,
    /// Cycles of a raced phase the solver's own start answered, summed over the runs.
    pub own_won: usize,
}

/// One metric of one phase over the seeds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MetricAcross {
    /// The metric's name.
    pub name: String,
    /// The ratio on each seed.
    pub per_seed: Vec<f64>,
    /// Mean, smallest and largest over the seeds where it is defined (`max` is the
    /// worst seed for the phase).
    pub mean: f64,
    /// See [`mean`](Self::mean).
    pub min: f64,
    /// See [`mean`](Self::mean).
    pub max: f64,
}

/// The phases of `runs` (each the [`PhaseReport`]s of one seed's run, the same phases in
/// the same order) as ratios to the phase named `baseline`.
pub fn across(runs: &[Vec<PhaseReport>], baseline: &str) -> Result<Vec<PhaseAcross>, String> {
    let first = runs.first().ok_or("no runs given")?;
    let names: Vec<String> = first.iter().map(phase_name).collect();
    for (i, run) in runs.iter().enumerate() {
        let these: Vec<String> = run.iter().map(phase_name).collect();
        if these != names {
            return Err(format!("run {i} has the phases {these:?}, the first {names:?}: not the same A/B"));
        }
    }
    let b = names
        .iter()
        .position(|n| n == baseline)
        .ok_or_else(|| format!("no phase is named {baseline:?} (the phases: {names:?})"))?;
    // Every class any run's baseline has, in the order the reports give them.
    let mut classes: Vec<String> = Vec::new();
    for c in runs.iter().flat_map(|run| &run[b].classes) {
        if !classes.contains(&c.class) {
            classes.push(c.class.clone());
        }
    }
    let metric = |name: String, f: &dyn Fn(&PhaseReport) -> f64, k: usize| {
        let per_seed: Vec<f64> = runs.iter().map(|run| f(&run[k]) / f(&run[b])).collect();
        let defined: Vec<f64> = per_seed.iter().copied().filter(|r| r.is_finite()).collect();
        let s = Stats::of(defined.clone());
        let min = defined.iter().copied().fold(f64::NAN, f64::min);
        MetricAcross { name, per_seed, mean: s.mean, min, max: s.max }
    };
    Ok(names
        .iter()
        .enumerate()
        .map(|(k, name)| PhaseAcross {
            phase: name.clone(),
            metrics: METRICS
                .iter()
                .map(|(name, f)| metric(name.to_string(), f, k))
                .chain(classes.iter().map(|c| metric(class_metric(c), &|p| class_iterations(p, c), k)))
                .collect(),
            fallbacks: runs.iter().map(|run| run[k].fallbacks).sum(),
            missed: runs.iter().map(|run| run[k].missed).sum(),
            iterates: runs.iter().map(|run| run[k].applied.iterate).sum(),
            raced: runs.iter().map(|run| run[k].raced).sum(),
            predictor_won: runs.iter().map(|run| run[k].predictor_won).sum(),
            own_won: runs.iter().map(|run| if run[k].raced > 0 { run[k].own_won } else { 0 }).sum(),
        })
        .collect())
}

/// The table of [`across`]: a row per phase and metric, the ratio per seed and its mean
/// `[min, max]`.
pub fn across_table(phases: &[PhaseAcross], seeds: &[String], baseline: &str) -> String {
    let mut out = format!("ratio to {baseline} (phase / {baseline}, same seed; below 1 is faster)\n");
    let width = phases.iter().flat_map(|p| &p.metrics).map(|m| m.name.chars().count()).fold(18, usize::max);
    out += &format!("{:<44} {:<width$}", "phase", "metric");
    for s in seeds {
        out += &format!(" {:>15}", truncate(s.strip_prefix("seed-").unwrap_or(s), 15));
    }
    out += "   mean [min, max]\n";
    for p in phases.iter().filter(|p| p.phase != baseline) {
        for m in &p.metrics {
            out += &format!("{:<44} {:<width$}", truncate(&p.phase, 44), m.name);
            for r in &m.per_seed {
                out += &format!(" {:>15}", fmt(*r));
            }
            out += &format!("   {} [{}, {}]\n", fmt(m.mean), fmt(m.min), fmt(m.max));
        }
        out += &format!(
            "{:<44} fallbacks {}, feasible iterates followed {} and missed cycles {} over the seeds\n",
            "", p.fallbacks, p.iterates, p.missed
        );
        if p.raced > 0 {
            out += &format!(
                "{:<44} {} cycles raced; answered by the predictor's lane {} ({:.0}%), by the solver's own start {}\n",
                "",
                p.raced,
                p.predictor_won,
                100.0 * p.predictor_won as f64 / (p.predictor_won + p.own_won).max(1) as f64,
                p.own_won
            );
        }
    }
    out
}

fn fmt(x: f64) -> String {
    if x.is_finite() { format!("{x:.3}") } else { "-".into() }
}

fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n { s.to_string() } else { s.chars().skip(s.chars().count() - n).collect() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phase(name: &str, ipopt: f64) -> PhaseReport {
        let stats = |m: f64| Stats { mean: m, p50: m, p99: m, max: m };
        PhaseReport {
            phase: 0,
            predictors: vec![name.into()],
            cycles: 10,
            answered: 10,
            solved: 10,
            fallbacks: 1,
            missed: 0,
            applied: Default::default(),
            reached: 1,
            timed_out: 0,
            late: 0,
            iterations: stats(ipopt),
            ipopt_ms: stats(ipopt),
            cycle_ms: stats(ipopt + 1.0),
            overhead_percent: 1.0,
            setup_percent: 0.5,
            classes: vec![],
            raced: 0,
            own_won: 0,
            predictor_won: 0,
            softened: 0,
            max_slack: 0.0,
        }
    }

    #[test]
    fn ratios_are_per_seed_against_the_same_seeds_baseline() {
        let runs =
            vec![vec![phase("shift", 10.0), phase("select:m", 5.0)], vec![phase("shift", 4.0), phase("select:m", 4.0)]];
        let a = across(&runs, "shift").unwrap();
        let ipopt = &a[1].metrics[0];
        assert_eq!(ipopt.per_seed, vec![0.5, 1.0]);
        assert_eq!((ipopt.mean, ipopt.min, ipopt.max), (0.75, 0.5, 1.0));
        assert_eq!(a[1].fallbacks, 2);
        // No classes were recorded: those ratios are undefined, not zero, and no class
        // has a row of its own.
        assert!(a[1].metrics[5].per_seed.iter().all(|r| r.is_nan()) && a[1].metrics[5].mean.is_nan());
        assert_eq!(a[1].metrics.len(), METRICS.len());
        let table = across_table(&a, &["1".into(), "2".into()], "shift");
        assert!(table.contains("0.750 [0.500, 1.000]"), "{table}");
    }

    #[test]
    fn every_class_of_the_baseline_has_its_iterations_ratio_and_a_race_its_split() {
        use crate::record::ClassReport;
        let stats = |m: f64| Stats { mean: m, p50: m, p99: m, max: m };
        let class = |name: &str, it: f64| ClassReport {
            class: name.into(),
            cycles: 4,
            fallbacks: 0,
            iterates: 0,
            missed: 0,
            iterations: stats(it),
            ipopt_ms: stats(it),
            cycle_ms: stats(it),
            within: None,
        };
        let mut shift = phase("shift", 10.0);
        shift.classes = vec![class("steady", 4.0), class("event:nav", 20.0)];
        let mut race = phase("race:m", 6.0);
        race.classes = vec![class("steady", 5.0), class("event:nav", 10.0)];
        (race.raced, race.predictor_won, race.own_won) = (8, 3, 7);
        let a = across(&[vec![shift, race]], "shift").unwrap();
        let nav = a[1].metrics.iter().find(|m| m.name == "event:nav mean iters").expect("a row per class");
        assert_eq!(nav.per_seed, vec![0.5]);
        let steady = a[1].metrics.iter().find(|m| m.name == "steady mean iters").unwrap();
        assert_eq!(steady.per_seed, vec![1.25]);
        let table = across_table(&a, &["1".into()], "shift");
        assert!(
            table.contains("8 cycles raced; answered by the predictor's lane 3 (30%), by the solver's own start 7"),
            "{table}"
        );
    }

    #[test]
    fn runs_of_other_phases_or_a_missing_baseline_are_refused() {
        let runs = vec![vec![phase("shift", 1.0)], vec![phase("cold", 1.0)]];
        assert!(across(&runs, "shift").unwrap_err().contains("not the same A/B"));
        assert!(across(&[vec![phase("cold", 1.0)]], "shift").unwrap_err().contains("no phase is named"));
        assert!(across(&[], "shift").is_err());
    }
}
