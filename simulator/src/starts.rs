//! Scenario starts from instance files: a closed loop's scenarios chosen ahead of the
//! run (e.g. the feasible draws of `toast-solver sample --feasible`), the same for every
//! phase and every tool that runs scenarios.

use std::path::{Path, PathBuf};
use toast_planner::files::read_instance;

/// The parameters of the first `count` instance files (`*.json`) of `dir` by name, all
/// of problem `problem`.
pub fn read_starts(dir: &Path, problem: &str, count: u32) -> Result<Vec<Vec<f64>>, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("--starts {}: {e}", dir.display()))?;
    let mut paths: Vec<PathBuf> =
        entries.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "json")).collect();
    paths.sort();
    if paths.len() < count as usize {
        return Err(format!("--starts {}: {} instance files for {count} scenarios", dir.display(), paths.len()));
    }
    paths
        .iter()
        .take(count as usize)
        .map(|p| {
            let f = read_instance(p).map_err(|e| e.to_string())?;
            if f.problem != problem {
                return Err(format!("{}: a {} instance, not {problem}", p.display(), f.problem));
            }
            Ok(f.theta)
        })
        .collect()
}
