//! Instance lists: datasets of given problems rather than sampled ones.
//!
//! An instance list is a JSON-lines file, one SPEC instance object per line
//! (`{"problem": "rover", "theta": [...], "r_dist": 0.075}`), optionally with a `group`
//! (the closed-loop scenario it was visited in), and the `step` and `event` of the cycle
//! that posed it, which are kept out of the dataset. `toast-simulator run` writes the instances its cycles posed in
//! this form (`instances.jsonl`), so that the states a closed loop visits become
//! training data (DAgger). A dataset made from a list copies it into its directory
//! ([`LIST_FILE`]): sample `i` is line `i`.
//!
//! The test split takes whole groups: the cycles of one scenario are neighbours, and a
//! test sample whose neighbour trained would measure memory, not generalization.

use super::DatasetError;
use crate::files::InstanceFile;
use crate::{ProblemSettings, Sampler};
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::io::Write;
use std::path::Path;

/// The copy of the instance list inside a dataset directory.
pub const LIST_FILE: &str = "instances.jsonl";

/// One line of an instance list: an instance file's object and its group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ListedInstance {
    /// The instance (SPEC section 5).
    #[serde(flatten)]
    pub instance: InstanceFile,
    /// Instances of one group go to the same side of the test split.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<String>,
    /// The MPC step of the closed-loop cycle that posed it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<u32>,
    /// The scenario events of that cycle (`+`-joined names).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub event: Option<String>,
}

/// Where a dataset's instances came from, recorded in its settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstanceSource {
    /// The list as given on the command line (informational; the dataset holds a copy).
    pub file: String,
    /// Instances in the list.
    pub count: u64,
    /// FNV-1a of every theta's bits, in order: two lists agree when this does.
    pub fingerprint: String,
    /// Groups in the list (0: none given, split by index).
    pub groups: u64,
}

/// An instance list read into memory and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceList {
    /// The problem every line names.
    pub problem: String,
    /// The problem settings every line gives.
    pub settings: ProblemSettings,
    /// The instances, in file order.
    pub instances: Vec<ListedInstance>,
}

fn bad(path: &Path, message: String) -> DatasetError {
    DatasetError::List { path: path.into(), message }
}

impl InstanceList {
    /// Reads and checks a list: every line parses, names the same problem and settings,
    /// has a finite theta of one length; at least one line.
    pub fn read(path: &Path) -> Result<Self, DatasetError> {
        let text = std::fs::read_to_string(path).map_err(|source| DatasetError::Io { path: path.into(), source })?;
        let mut instances: Vec<ListedInstance> = Vec::new();
        for (k, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let at = |m: String| bad(path, format!("line {}: {m}", k + 1));
            let listed: ListedInstance = serde_json::from_str(line).map_err(|e| at(e.to_string()))?;
            let i = &listed.instance;
            if let Some(first) = instances.first().map(|l| &l.instance) {
                if i.problem != first.problem {
                    return Err(at(format!("problem `{}`, earlier lines `{}`", i.problem, first.problem)));
                }
                if i.settings != first.settings {
                    return Err(at(format!("settings {}, earlier lines {}", i.settings, first.settings)));
                }
                if i.theta.len() != first.theta.len() {
                    return Err(at(format!("{} theta values, earlier lines {}", i.theta.len(), first.theta.len())));
                }
            }
            if let Some(j) = i.theta.iter().position(|v| !v.is_finite()) {
                return Err(at(format!("theta[{j}] is not finite")));
            }
            instances.push(listed);
        }
        let Some(first) = instances.first().map(|l| &l.instance) else {
            return Err(bad(path, "holds no instance".into()));
        };
        Ok(Self { problem: first.problem.clone(), settings: first.settings.clone(), instances })
    }

    /// Writes the list (one JSON object per line), atomically.
    pub fn write(&self, path: &Path) -> Result<(), DatasetError> {
        let io = |source| DatasetError::Io { path: path.into(), source };
        let tmp = path.with_extension("jsonl.tmp");
        let mut out = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(io)?);
        for i in &self.instances {
            serde_json::to_writer(&mut out, i).map_err(|e| io(std::io::Error::other(e)))?;
            out.write_all(b"\n").map_err(io)?;
        }
        out.flush().map_err(io)?;
        drop(out);
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Instances in the list.
    pub fn len(&self) -> usize {
        self.instances.len()
    }

    /// Whether the list is empty (never, once read).
    pub fn is_empty(&self) -> bool {
        self.instances.is_empty()
    }

    /// Theta of sample `index`.
    pub fn theta(&self, index: u64) -> Option<&[f64]> {
        self.instances.get(usize::try_from(index).ok()?).map(|i| &i.instance.theta[..])
    }

    /// The description recorded in a dataset's settings.
    pub fn source(&self, file: &Path) -> InstanceSource {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for v in self.instances.iter().flat_map(|i| &i.instance.theta) {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
        InstanceSource {
            file: file.display().to_string(),
            count: self.len() as u64,
            fingerprint: format!("{h:016x}"),
            groups: self.group_keys().1 as u64,
        }
    }

    /// Each instance's group number (the named groups in order of first appearance, then
    /// one group for each instance without a name) and the number of named groups.
    fn group_keys(&self) -> (Vec<usize>, usize) {
        let mut named: HashMap<&str, usize> = HashMap::new();
        for g in self.instances.iter().filter_map(|i| i.group.as_deref()) {
            let n = named.len();
            named.entry(g).or_insert(n);
        }
        let mut next = named.len();
        let keys = (self.instances.iter())
            .map(|i| match i.group.as_deref() {
                Some(g) => named[g],
                None => {
                    next += 1;
                    next - 1
                }
            })
            .collect();
        (keys, named.len())
    }

    /// The test indices: all instances of the first `fraction` of the groups in a seeded
    /// shuffle (instances without a group are groups of one), sorted.
    pub fn test_indices(&self, seed: u64, fraction: f64) -> Vec<u64> {
        let (keys, named) = self.group_keys();
        let n_groups = named + self.instances.iter().filter(|i| i.group.is_none()).count();
        let mut order: Vec<usize> = (0..n_groups).collect();
        Sampler::for_sample(seed ^ 0x7E57_5B11_7000_0000, 0x6_7209).shuffle(&mut order);
        let n_test = (fraction * n_groups as f64).round() as usize;
        let test: HashSet<usize> = order[..n_test].iter().copied().collect();
        (0..keys.len()).filter(|&k| test.contains(&keys[k])).map(|k| k as u64).collect()
    }
}

/// Copies the instance list of the dataset in `from` (if it has one) into `to`: a dataset
/// written from another (relabeled, merged) keeps what its samples are.
pub fn copy_instance_list(from: &Path, to: &Path) -> Result<(), DatasetError> {
    let (src, dst) = (from.join(LIST_FILE), to.join(LIST_FILE));
    if !src.exists() {
        return Ok(());
    }
    std::fs::copy(&src, &dst).map(|_| ()).map_err(|source| DatasetError::Io { path: dst, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(theta: f64, group: Option<&str>) -> String {
        let g = group.map_or(String::new(), |g| format!(r#","group":"{g}""#));
        format!(r#"{{"problem":"pdg","theta":[{theta},1,2,3,4,5,6000]{g},"step":3}}"#)
    }

    fn list(lines: &[String]) -> Result<InstanceList, DatasetError> {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("toast-instance-list-{}-{n}.jsonl", std::process::id()));
        std::fs::write(&path, lines.join("\n")).unwrap();
        let read = InstanceList::read(&path);
        let _ = std::fs::remove_file(&path);
        read
    }

    #[test]
    fn whole_groups_go_to_the_test_split() {
        let lines: Vec<String> = (0..40).map(|k| line(k as f64, Some(&format!("s{}", k / 4)))).collect();
        let l = list(&lines).unwrap();
        assert_eq!(l.source(Path::new("x")).groups, 10);
        let test = l.test_indices(3, 0.2);
        assert_eq!(test.len(), 8, "2 of 10 groups of 4");
        for t in &test {
            let g = t / 4;
            assert!((0..4).all(|k| test.contains(&(g * 4 + k))), "group {g} is split: {test:?}");
        }
        assert_eq!(test, l.test_indices(3, 0.2), "seeded");
        assert_ne!(test, l.test_indices(4, 0.2));
    }

    #[test]
    fn bad_lists_are_refused_with_the_line() {
        let e = |lines: &[String]| list(lines).unwrap_err().to_string();
        assert!(e(&[]).contains("holds no instance"));
        assert!(e(&[line(0.0, None), r#"{"problem":"rover","theta":[1]}"#.into()]).contains("line 2: problem"));
        assert!(e(&[line(0.0, None), r#"{"problem":"pdg","theta":[1]}"#.into()]).contains("line 2: 1 theta values"));
        assert!(e(&[r#"{"problem":"pdg","theta":[1e999]}"#.into()]).contains("line 1"));
        assert!(e(&["not json".into()]).contains("line 1"));
        let l = list(&[line(0.0, None), line(1.0, None)]).unwrap();
        assert_eq!(l.theta(1).map(|t| t[0]), Some(1.0));
        assert_eq!(l.theta(2), None);
        let other = list(&[line(0.0, None), line(2.0, None)]).unwrap();
        assert_ne!(l.source(Path::new("a")).fingerprint, other.source(Path::new("a")).fingerprint);
    }
}
