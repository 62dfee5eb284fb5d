//! The records of a network of several plans: an instance's optima, found by the cold
//! start and by relabeling passes, gathered so that the plans can divide them.

use std::collections::HashMap;
use std::path::Path;
use toast_planner::dataset::Dataset;

/// The solved training records of a network of several plans grouped by instance: the
/// records of one theta (the same instance in `--data` and the `--extra-data` sets, e.g.
/// its cold-start label and its relabeling passes), an optimum found twice kept once
/// (states and controls within 1e-6 of each other, relative). Each group goes whole to
/// the training or the validation split.
pub(super) fn group_by_instance(sets: &[(&Dataset, &Path)], records: Vec<(usize, usize)>) -> Vec<Vec<(usize, usize)>> {
    let theta_key =
        |&(s, k): &(usize, usize)| -> Vec<u64> { sets[s].0.records.theta_of(k).iter().map(|x| x.to_bits()).collect() };
    let mut groups: Vec<Vec<(usize, usize)>> = Vec::new();
    let mut of_theta: HashMap<Vec<u64>, usize> = HashMap::new();
    for r in records {
        let w = sets[r.0].0.records.w_of(r.1);
        let g = *of_theta.entry(theta_key(&r)).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        let same = |&(s, k): &(usize, usize)| {
            let v = sets[s].0.records.w_of(k);
            v.iter().zip(w).all(|(a, b)| (a - b).abs() <= 1e-6 * (1.0 + a.abs().max(b.abs())))
        };
        if !groups[g].iter().any(same) {
            groups[g].push(r);
        }
    }
    groups
}
