//! `dataset.json`: what a dataset holds and how it was made.

use super::{DatasetError, InstanceSource, Shard};
use crate::{BlockInfo, Nlp, Ocp, ProblemSettings};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// The most samples a dataset holds: ten million. Its split and chunk plans are
/// allocated up front (up to about 64 bytes a sample: 640 MB here, where a billion took
/// all 24 GB of this machine and was killed), and the loader holds every record in
/// memory (a rover record is 13 KB: ten million would be 130 GB).
pub const MAX_SAMPLES: u64 = 10_000_000;
/// The most records a chunk file holds.
pub const MAX_CHUNK: u64 = 1_000_000;
/// The most shards a dataset is divided into.
pub const MAX_SHARDS: u64 = 1_000_000;

/// Format tag written in every `dataset.json`.
pub const FORMAT: &str = "toast-rt dataset 1";

/// What decides the content of a dataset: the same settings give the same records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SettingsFile")]
pub struct Settings {
    /// The problem's name.
    pub problem: String,
    /// The problem's settings ([`ProblemSettings`]: every one it declares).
    #[serde(default, skip_serializing_if = "ProblemSettings::is_empty")]
    pub problem_settings: ProblemSettings,
    /// Samples of the whole dataset (all shards), indices `0..samples`.
    pub samples: u64,
    /// Sampling seed.
    pub seed: u64,
    /// Records per chunk file.
    pub chunk_size: u64,
    /// The solver's settings (IPOPT options), as the solver serializes them.
    pub solver: serde_json::Value,
    /// The instance list the samples are (absent: sampled from `seed`, SPEC section 2/3;
    /// `seed` then only seeds the split).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instances: Option<InstanceSource>,
}

/// [`Settings`] as `dataset.json` holds them, older files' `r_dist` field included.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SettingsFile {
    problem: String,
    #[serde(default)]
    problem_settings: ProblemSettings,
    #[serde(default)]
    r_dist: Option<f64>,
    samples: u64,
    seed: u64,
    chunk_size: u64,
    solver: serde_json::Value,
    #[serde(default)]
    instances: Option<InstanceSource>,
}

impl TryFrom<SettingsFile> for Settings {
    type Error = String;

    fn try_from(f: SettingsFile) -> Result<Self, String> {
        Ok(Self {
            problem: f.problem,
            problem_settings: f.problem_settings.with_legacy_r_dist(f.r_dist).map_err(|e| e.to_string())?,
            samples: f.samples,
            seed: f.seed,
            chunk_size: f.chunk_size,
            solver: f.solver,
            instances: f.instances,
        })
    }
}

/// Dimensions and row layout of the stored vectors (SPEC sections 1 and 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayoutInfo {
    /// States per node.
    pub nx: usize,
    /// Controls per interval.
    pub nu: usize,
    /// Nodes.
    pub nodes: usize,
    /// Length of theta.
    pub n_theta: usize,
    /// Length of w and nu.
    pub n_w: usize,
    /// Length of lambda.
    pub n_g: usize,
    /// Names of the parameters.
    pub theta_names: Vec<String>,
    /// Names of the states.
    pub state_names: Vec<String>,
    /// Names of the controls.
    pub control_names: Vec<String>,
    /// Blocks of g: `(name, first row, rows per node, first node, end node)`.
    pub blocks: Vec<(String, usize, usize, usize, usize)>,
}

impl LayoutInfo {
    /// The layout of an NLP.
    pub fn of<P: Ocp>(nlp: &Nlp<P>) -> Self {
        let p = nlp.problem();
        let l = nlp.layout();
        Self {
            nx: l.nx,
            nu: l.nu,
            nodes: l.nodes,
            n_theta: nlp.n_theta(),
            n_w: nlp.n_w(),
            n_g: nlp.n_g(),
            theta_names: p.theta_names(),
            state_names: p.state_names().iter().map(|s| s.to_string()).collect(),
            control_names: p.control_names().iter().map(|s| s.to_string()).collect(),
            blocks: nlp
                .blocks()
                .iter()
                .map(|b: &BlockInfo| (b.name.to_string(), b.row_offset, b.rows, b.nodes.start, b.nodes.end))
                .collect(),
        }
    }
}

/// The fixed train/test split, by sample index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Split {
    /// How the test indices are chosen.
    pub rule: String,
    /// Share of the samples in the test split.
    pub test_fraction: f64,
    /// The test indices, sorted (every other index is in the training split).
    pub test_indices: Vec<u64>,
}

/// The content of `dataset.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetMeta {
    /// [`FORMAT`].
    pub format: String,
    /// What decides the records.
    pub settings: Settings,
    /// Dimensions and row order.
    pub layout: LayoutInfo,
    /// Number of shards the indices are divided into.
    pub shard_count: u64,
    /// The shards this directory holds (sorted).
    pub shards: Vec<u64>,
    /// The fixed 80:20 split.
    pub split: Split,
    /// Names of the status codes in the `status` tensor.
    pub status_codes: BTreeMap<i32, String>,
    /// Version (and git commit, when built from a checkout) of the generating code.
    pub code_version: String,
    /// Label replacements made by `toast-lab relabel`, oldest first (empty: every
    /// record is the cold-start solve the dataset was generated with).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub relabeled: Vec<Relabeling>,
}

/// One pass of `toast-lab relabel`: every record re-solved from a model's warm
/// start, its label replaced where that solve found a better optimum. A pass may be run
/// shard by shard (`relabel --shard i/n`, a Slurm array); `dataset merge` joins the
/// shards of one pass into one record ([`DatasetMeta::merged_relabelings`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Relabeling {
    /// The model whose predictions warm-started the solves.
    pub model: String,
    /// When a record's label was replaced.
    pub rule: String,
    /// Records re-solved.
    pub tried: u64,
    /// Labels replaced by a lower-cost optimum.
    pub improved: u64,
    /// Version of the relabeling code.
    pub code_version: String,
    /// The shards (of the dataset's `shard_count`) whose records this pass re-solved,
    /// when it covered only some (a pass run shard by shard, not merged whole yet);
    /// empty: every record of the dataset.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shards: Vec<u64>,
}

impl DatasetMeta {
    /// Reads `dir/dataset.json`.
    pub fn read(dir: &Path) -> Result<Self, DatasetError> {
        let path = dir.join("dataset.json");
        let text = std::fs::read_to_string(&path).map_err(|source| DatasetError::Io { path: path.clone(), source })?;
        let meta: DatasetMeta = serde_json::from_str(&text)
            .map_err(|e| DatasetError::Meta { path: path.clone(), message: e.to_string() })?;
        if meta.format != FORMAT {
            return Err(DatasetError::Meta { path, message: format!("format `{}`, expected `{FORMAT}`", meta.format) });
        }
        meta.check().map_err(|message| DatasetError::Meta { path, message })?;
        Ok(meta)
    }

    /// Whether the description is one that the readers can walk without panicking:
    /// shards that exist, chunks of at least one record, test indices inside the samples.
    pub fn check(&self) -> Result<(), String> {
        if self.shard_count == 0 || self.shard_count > MAX_SHARDS {
            return Err(format!("shard_count is {}, not 1..={MAX_SHARDS}", self.shard_count));
        }
        if self.settings.samples > MAX_SAMPLES {
            return Err(format!("settings.samples is {}, more than {MAX_SAMPLES}", self.settings.samples));
        }
        if self.settings.chunk_size > MAX_CHUNK {
            return Err(format!("settings.chunk_size is {}, more than {MAX_CHUNK}", self.settings.chunk_size));
        }
        if self.split.test_indices.len() as u64 > self.settings.samples || self.shards.len() as u64 > self.shard_count {
            return Err("more test indices than samples, or more shards than shard_count".into());
        }
        if let Some(s) = self.shards.iter().find(|&&s| s >= self.shard_count) {
            return Err(format!("shard {s} is not one of the {} shards", self.shard_count));
        }
        if self.settings.chunk_size == 0 {
            return Err("settings.chunk_size is 0".into());
        }
        if let Some(i) = self.split.test_indices.iter().find(|&&i| i >= self.settings.samples) {
            return Err(format!("test index {i} is past the {} samples", self.settings.samples));
        }
        if !self.split.test_indices.is_sorted() {
            return Err("split.test_indices are not sorted".into());
        }
        Ok(())
    }

    /// Writes `dir/dataset.json` atomically.
    pub fn write(&self, dir: &Path) -> Result<(), DatasetError> {
        let path = dir.join("dataset.json");
        crate::files::write_json(&path, self).map_err(|e| DatasetError::Io { path, source: std::io::Error::other(e) })
    }

    /// The metadata stored in the header of chunk `number` of `shard`.
    pub fn chunk_metadata(&self, shard: Shard, number: u64) -> HashMap<String, String> {
        HashMap::from([
            ("problem".to_string(), self.settings.problem.clone()),
            ("shard".to_string(), shard.to_string()),
            ("chunk".to_string(), number.to_string()),
            ("code_version".to_string(), self.code_version.clone()),
            ("status_codes".to_string(), serde_json::to_string(&self.status_codes).unwrap_or_default()),
        ])
    }

    /// The shards present, as `Shard`s.
    pub fn shard_list(&self) -> Vec<Shard> {
        self.shards.iter().map(|&index| Shard { index, count: self.shard_count }).collect()
    }

    /// Names the first way in which `other` was made differently (settings, layout,
    /// sharding, code aside), or `None` when both hold records of the same dataset.
    pub fn difference(&self, other: &DatasetMeta) -> Option<String> {
        self.settings_difference(other).or_else(|| {
            (self.relabeled != other.relabeled).then(|| "the labels were replaced by `toast-lab relabel`".into())
        })
    }

    /// [`DatasetMeta::difference`] but for the relabeling passes: whether `other` holds
    /// records of the same dataset, whatever `toast-lab relabel` did to them.
    pub fn settings_difference(&self, other: &DatasetMeta) -> Option<String> {
        let (a, b) = (&self.settings, &other.settings);
        let field = |name: &str, x: String, y: String| (x != y).then(|| format!("{name}: {x} here, {y} requested"));
        field("problem", a.problem.clone(), b.problem.clone())
            .or_else(|| field("problem settings", a.problem_settings.to_string(), b.problem_settings.to_string()))
            .or_else(|| field("samples", a.samples.to_string(), b.samples.to_string()))
            .or_else(|| field("seed", a.seed.to_string(), b.seed.to_string()))
            .or_else(|| field("chunk size", a.chunk_size.to_string(), b.chunk_size.to_string()))
            .or_else(|| field("solver options", a.solver.to_string(), b.solver.to_string()))
            .or_else(|| {
                let fp = |i: &Option<InstanceSource>| {
                    i.as_ref().map_or("sampled".into(), |i| format!("list {}", i.fingerprint))
                };
                field("instances", fp(&a.instances), fp(&b.instances))
            })
            .or_else(|| (self.layout != other.layout).then(|| "the row layout differs (another code version?)".into()))
            .or_else(|| field("shard count", self.shard_count.to_string(), other.shard_count.to_string()))
            .or_else(|| (self.split != other.split).then(|| "the train/test split differs".into()))
    }

    /// The relabeling passes of the merge of `metas`, shards of one dataset of
    /// `shard_count` shards (checked with [`DatasetMeta::settings_difference`]): pass by
    /// pass, the same model and rule in every input; a pass that covered every record
    /// of each input is the same record in all (it was run before the dataset was
    /// divided); one run shard by shard is joined, its shards disjoint, its counts
    /// summed, and it covers the whole dataset (`shards` empty) once all are merged.
    pub fn merged_relabelings(metas: &[&DatasetMeta], shard_count: u64) -> Result<Vec<Relabeling>, String> {
        let Some(first) = metas.first() else { return Ok(Vec::new()) };
        if let Some(m) = metas.iter().find(|m| m.relabeled.len() != first.relabeled.len()) {
            return Err(format!(
                "the labels went through {} `toast-lab relabel` passes in one input, {} in another",
                first.relabeled.len(),
                m.relabeled.len()
            ));
        }
        let mut merged = Vec::new();
        for (j, pass) in first.relabeled.iter().enumerate() {
            let parts: Vec<&Relabeling> = metas.iter().map(|m| &m.relabeled[j]).collect();
            let nth = j + 1;
            if let Some(p) = parts.iter().find(|p| p.model != pass.model || p.rule != pass.rule) {
                return Err(format!(
                    "relabel pass {nth} used model {} in one input, {} in another (or another rule)",
                    pass.model, p.model
                ));
            }
            if parts.iter().all(|p| p.shards.is_empty()) {
                if parts.iter().any(|p| p != &pass) {
                    return Err(format!(
                        "relabel pass {nth} covered the whole dataset in each input, with other counts: not one pass"
                    ));
                }
                merged.push(pass.clone());
                continue;
            }
            if parts.iter().any(|p| p.shards.is_empty()) {
                return Err(format!(
                    "relabel pass {nth} covered the whole dataset in one input and only some shards in another"
                ));
            }
            let mut shards: Vec<u64> = parts.iter().flat_map(|p| p.shards.iter().copied()).collect();
            shards.sort_unstable();
            if let Some(w) = shards.windows(2).find(|w| w[0] == w[1]) {
                return Err(format!("relabel pass {nth} re-solved shard {} in two inputs", w[0]));
            }
            if let Some(s) = shards.iter().find(|&&s| s >= shard_count) {
                return Err(format!("relabel pass {nth} names shard {s}, not one of the {shard_count} shards"));
            }
            let mut versions: Vec<&str> = parts.iter().map(|p| p.code_version.as_str()).collect();
            versions.sort_unstable();
            versions.dedup();
            let whole = shards.len() as u64 == shard_count;
            // The counts are the files': their sum is checked, not trusted.
            let sum = |count: fn(&Relabeling) -> u64| {
                parts.iter().try_fold(0u64, |total, p| total.checked_add(count(p))).ok_or_else(|| {
                    format!("relabel pass {nth}'s counts of re-solved or improved records overflow when summed")
                })
            };
            merged.push(Relabeling {
                model: pass.model.clone(),
                rule: pass.rule.clone(),
                tried: sum(|p| p.tried)?,
                improved: sum(|p| p.improved)?,
                code_version: versions.join("; "),
                shards: if whole { Vec::new() } else { shards },
            });
        }
        Ok(merged)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pass(model: &str, tried: u64, improved: u64, shards: &[u64]) -> Relabeling {
        Relabeling {
            model: model.into(),
            rule: "lower cost".into(),
            tried,
            improved,
            code_version: "v".into(),
            shards: shards.to_vec(),
        }
    }

    /// A dataset description that carries only relabeling passes (the merge reads no more).
    fn meta(relabeled: Vec<Relabeling>) -> DatasetMeta {
        DatasetMeta {
            format: FORMAT.into(),
            settings: Settings {
                problem: "rover".into(),
                problem_settings: ProblemSettings::new(),
                samples: 8,
                seed: 0,
                chunk_size: 2,
                solver: serde_json::Value::Null,
                instances: None,
            },
            layout: LayoutInfo {
                nx: 1,
                nu: 1,
                nodes: 2,
                n_theta: 1,
                n_w: 3,
                n_g: 1,
                theta_names: vec![],
                state_names: vec![],
                control_names: vec![],
                blocks: vec![],
            },
            shard_count: 4,
            shards: vec![],
            split: Split { rule: "r".into(), test_fraction: 0.2, test_indices: vec![] },
            status_codes: BTreeMap::new(),
            code_version: "v".into(),
            relabeled,
        }
    }

    fn merge(metas: &[DatasetMeta]) -> Result<Vec<Relabeling>, String> {
        DatasetMeta::merged_relabelings(&metas.iter().collect::<Vec<_>>(), 4)
    }

    #[test]
    fn the_shards_of_one_pass_merge_into_one_record_with_the_counts_summed() {
        let whole = pass("m0", 8, 1, &[]);
        let shard = |i: u64, improved| meta(vec![whole.clone(), pass("m1", 2, improved, &[i])]);
        let two = merge(&[shard(0, 1), shard(2, 0)]).unwrap();
        assert_eq!(two, vec![whole.clone(), pass("m1", 4, 1, &[0, 2])]);
        // All four (the last two first merged on their own): the whole dataset.
        let half = meta(merge(&[shard(1, 2), shard(3, 1)]).unwrap());
        assert_eq!(merge(&[meta(two), half]).unwrap(), vec![whole, pass("m1", 8, 4, &[])]);
    }

    #[test]
    fn passes_that_are_not_one_are_refused_by_name() {
        let refused = |metas: &[DatasetMeta], needle: &str| {
            let e = merge(metas).unwrap_err();
            assert!(e.contains(needle), "{e:?} lacks {needle:?}");
        };
        let one = |p| meta(vec![p]);
        refused(&[one(pass("a", 2, 1, &[0])), one(pass("b", 2, 1, &[1]))], "model a in one input, b");
        refused(&[one(pass("a", 2, 1, &[0])), one(pass("a", 2, 1, &[0]))], "re-solved shard 0 in two inputs");
        refused(&[one(pass("a", 8, 1, &[])), one(pass("a", 8, 2, &[]))], "with other counts");
        refused(&[one(pass("a", 8, 1, &[])), one(pass("a", 2, 1, &[1]))], "only some shards");
        refused(&[one(pass("a", 2, 1, &[0])), meta(vec![])], "1 `toast-lab relabel` passes in one input, 0");
        refused(&[one(pass("a", 2, 1, &[7])), one(pass("a", 2, 1, &[1]))], "names shard 7");
        // Counts that overflow when summed (a crafted dataset.json): refused, no panic.
        refused(&[one(pass("a", u64::MAX, 1, &[0])), one(pass("a", 2, 1, &[1]))], "overflow");
        refused(&[one(pass("a", 2, u64::MAX, &[0])), one(pass("a", 2, 1, &[1]))], "overflow");
        // Unrelabeled shards merge as before.
        assert_eq!(merge(&[meta(vec![]), meta(vec![])]).unwrap(), vec![]);
    }
}
