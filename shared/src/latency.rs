//! Per-stage latency histograms (HdrHistogram, nanoseconds, 3 significant digits).
//!
//! Every process keeps one [`Stages`] and at exit prints a percentile table and writes,
//! per stage, HdrHistogram's percentile-distribution text (`<process>-<stage>.hgrm`, the
//! format HdrHistogram's plotters read) and one `<process>-summary.json`.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// Longest latency a histogram holds (60 s); longer values are clamped to it.
const MAX_NS: u64 = 60_000_000_000;

/// The named histograms of one process, in the order they were declared.
pub struct Stages {
    process: String,
    stages: Vec<(String, Histogram<u64>)>,
    settings: BTreeMap<String, String>,
}

/// One stage's percentiles in microseconds, as written to `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StageSummary {
    /// Stage name.
    pub stage: String,
    /// Recorded values.
    pub count: u64,
    /// Mean.
    pub mean_us: f64,
    /// Median.
    pub p50_us: f64,
    /// 90th percentile.
    pub p90_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Largest value.
    pub max_us: f64,
    /// `(percentile, value us)` pairs for plots.
    pub curve: Vec<(f64, f64)>,
}

/// What a process writes to `<process>-summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    /// Process name (`simulator`, `predictor`, `solver`).
    pub process: String,
    /// Cores this process could use.
    pub cores: usize,
    /// Its stages.
    pub stages: Vec<StageSummary>,
    /// The settings that shape these latencies (deadlines, budgets), by name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub settings: BTreeMap<String, String>,
}

impl Stages {
    /// Histograms for `process`'s `stages`.
    pub fn new(process: &str, stages: &[&str]) -> Self {
        let stages = stages
            .iter()
            .map(|s| (s.to_string(), Histogram::new_with_bounds(1, MAX_NS, 3).expect("valid fixed bounds")))
            .collect();
        Self { process: process.into(), stages, settings: BTreeMap::new() }
    }

    /// Writes setting `name` (a deadline, a budget) into the summary, beside the stages
    /// it shapes.
    pub fn note(&mut self, name: &str, value: impl Into<String>) {
        self.settings.insert(name.into(), value.into());
    }

    /// Records `ns` for `stage` (a stage not declared is ignored).
    pub fn record(&mut self, stage: &str, ns: u64) {
        if let Some((_, h)) = self.stages.iter_mut().find(|(s, _)| s == stage) {
            h.saturating_record(ns.clamp(1, MAX_NS));
        }
    }

    /// Percentiles of every stage.
    pub fn summary(&self) -> Summary {
        let us = |v: u64| v as f64 / 1e3;
        let stages = self
            .stages
            .iter()
            .map(|(name, h)| {
                let q = |p: f64| if h.is_empty() { 0.0 } else { us(h.value_at_quantile(p)) };
                let curve = [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 0.99, 0.995, 0.999, 0.9995, 0.9999, 1.0]
                    .iter()
                    .map(|&p| (p * 100.0, q(p)))
                    .collect();
                StageSummary {
                    stage: name.clone(),
                    count: h.len(),
                    mean_us: if h.is_empty() { 0.0 } else { h.mean() / 1e3 },
                    p50_us: q(0.5),
                    p90_us: q(0.9),
                    p99_us: q(0.99),
                    p999_us: q(0.999),
                    max_us: if h.is_empty() { 0.0 } else { us(h.max()) },
                    curve,
                }
            })
            .collect();
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Summary { process: self.process.clone(), cores, stages, settings: self.settings.clone() }
    }

    /// The percentile table printed at exit.
    pub fn table(&self) -> String {
        let s = self.summary();
        let mut out = format!("{} latency (us), {} core(s) available\n", s.process, s.cores);
        out += &format!(
            "{:<26} {:>9} {:>9} {:>9} {:>9} {:>9} {:>7}\n",
            "stage", "p50", "p90", "p99", "p99.9", "max", "count"
        );
        for st in &s.stages {
            out += &format!(
                "{:<26} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>7}\n",
                st.stage, st.p50_us, st.p90_us, st.p99_us, st.p999_us, st.max_us, st.count
            );
        }
        out
    }

    /// What a process does at exit: the table on stderr, then the files into `dir` if given.
    pub fn finish(&self, dir: Option<&Path>) -> Result<(), String> {
        eprint!("{}", self.table());
        match dir {
            Some(d) => self.write(d).map_err(|e| format!("{}: {e}", d.display())),
            None => Ok(()),
        }
    }

    /// Writes the files of [`write`](Self::write) without printing the table: what a
    /// process does every few seconds, so that a kill loses at most those seconds.
    pub fn finish_quietly(&self, dir: &Path) -> Result<(), String> {
        self.write(dir).map_err(|e| format!("{}: {e}", dir.display()))
    }

    /// Writes `<process>-<stage>.hgrm` for each stage and `<process>-summary.json` into
    /// `dir`, each to a temporary name and renamed: a reader (or a kill) never sees half
    /// a file.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let atomic = |name: String, fill: &dyn Fn(&mut dyn Write) -> std::io::Result<()>| -> std::io::Result<()> {
            let (path, tmp) = (dir.join(&name), dir.join(format!("{name}.tmp")));
            let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
            fill(&mut f)?;
            f.flush()?;
            drop(f);
            std::fs::rename(&tmp, &path)
        };
        for (name, h) in &self.stages {
            atomic(format!("{}-{}.hgrm", self.process, slug(name)), &|f| write_percentile_distribution(h, f))?;
        }
        let json = serde_json::to_string_pretty(&self.summary()).map_err(std::io::Error::other)?;
        atomic(format!("{}-summary.json", self.process), &|f| f.write_all((json.clone() + "\n").as_bytes()))
    }
}

/// A stage name as a file name: `simulator->solver transport` -> `simulator-to-solver-transport`.
pub fn slug(stage: &str) -> String {
    stage.replace("->", "-to-").chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '-' }).collect()
}

/// HdrHistogram's classic percentile-distribution text (values in microseconds).
pub fn write_percentile_distribution(h: &Histogram<u64>, out: &mut dyn Write) -> std::io::Result<()> {
    writeln!(out, "{:>12} {:>14} {:>10} {:>14}\n", "Value", "Percentile", "TotalCount", "1/(1-Percentile)")?;
    if !h.is_empty() {
        for v in h.iter_quantiles(1) {
            let p = v.quantile_iterated_to();
            let inv = if p < 1.0 { format!("{:>14.2}", 1.0 / (1.0 - p)) } else { String::new() };
            writeln!(
                out,
                "{:>12.3} {:>14.12} {:>10} {}",
                v.value_iterated_to() as f64 / 1e3,
                p,
                v.count_since_last_iteration(),
                inv
            )?;
        }
    }
    let (mean, sd, max) =
        if h.is_empty() { (0.0, 0.0, 0.0) } else { (h.mean() / 1e3, h.stdev() / 1e3, h.max() as f64 / 1e3) };
    writeln!(out, "#[Mean    = {mean:>12.3}, StdDeviation   = {sd:>12.3}]")?;
    writeln!(out, "#[Max     = {max:>12.3}, Total count    = {:>12}]", h.len())?;
    writeln!(out, "#[Buckets = {:>12}, SubBuckets     = {:>12}]", h.buckets(), h.distinct_values())
}
