//! The records of a network of several plans: an instance's optima, found by the cold
//! start and by relabeling passes, gathered so that the plans can divide them.

use super::{TrainError, TrainOptions};
use std::collections::HashMap;
use std::path::Path;
use toast_planner::Sampler;
use toast_planner::dataset::Dataset;

/// The training and validation records of a network of several plans, split by
/// instance: the records of one theta (the same instance in `--data` and the
/// `--extra-data` sets, e.g. its cold-start label and its relabeling passes) stay in
/// one split, an optimum found twice is kept once (states and controls within 1e-6 of
/// each other, relative), and `--max-samples` caps the instances. Returns the two
/// splits and their instance counts.
#[allow(clippy::type_complexity)] // two index lists and two counts
pub(super) fn split_by_instance(
    sets: &[(&Dataset, &Path)],
    records: Vec<(usize, usize)>,
    o: &TrainOptions,
) -> Result<(Vec<(usize, usize)>, Vec<(usize, usize)>, (usize, usize)), TrainError> {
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
    Sampler::for_sample(o.seed, 0x7A11).shuffle(&mut groups);
    if let Some(m) = o.max_samples {
        groups.truncate(m);
    }
    let n_val = ((groups.len() as f64 * o.val_fraction).round() as usize).max(1);
    if groups.len() < n_val + 1 {
        let dir = sets.first().map_or(String::new(), |(_, d)| d.display().to_string());
        return Err(TrainError::Data(format!("{dir} has only {} solved training instances", groups.len())));
    }
    let val = groups.split_off(groups.len() - n_val);
    let counts = (groups.len(), val.len());
    Ok((groups.into_iter().flatten().collect(), val.into_iter().flatten().collect(), counts))
}
