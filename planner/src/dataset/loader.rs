//! Opening a dataset directory: what the trainer and `dataset info` read.

use super::{DatasetError, DatasetMeta, Records, chunk_file_name, plan_chunks};
use crate::SolveStatus;
use std::path::Path;

/// A dataset read into memory: its description and every record, sorted by index.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// `dataset.json`.
    pub meta: DatasetMeta,
    /// All records of the shards present, sorted by sample index.
    pub records: Records,
    /// Chunks of the present shards that are not on disk (an unfinished run).
    pub missing_chunks: usize,
}

impl Dataset {
    /// Reads `dir/dataset.json` and every chunk it plans; a chunk that is absent counts
    /// as missing, one that is damaged is an error.
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let meta = DatasetMeta::read(dir)?;
        let l = &meta.layout;
        let mut records = Records::new(l.n_theta, l.n_w, l.n_g);
        let mut missing_chunks = 0;
        for shard in meta.shard_list() {
            for plan in plan_chunks(shard, meta.settings.samples, meta.settings.chunk_size) {
                let path = dir.join(chunk_file_name(shard, plan.number));
                if !path.exists() {
                    missing_chunks += 1;
                    continue;
                }
                let (chunk, _) = Records::read(&path, l.n_theta, l.n_w, l.n_g)?;
                if chunk.index != plan.indices {
                    return Err(DatasetError::Corrupt {
                        path,
                        message: "holds other sample indices than planned".into(),
                    });
                }
                records.extend(&chunk);
            }
        }
        // Chunks of a shard are in index order; shards interleave.
        let mut order: Vec<usize> = (0..records.len()).collect();
        order.sort_by_key(|&k| records.index[k]);
        let mut sorted = Records::new(l.n_theta, l.n_w, l.n_g);
        for k in order {
            sorted.push_from(&records, k);
        }
        Ok(Self { meta, records: sorted, missing_chunks })
    }

    /// Writes the dataset into the new directory `dir`, chunk by chunk as its plan lays
    /// them out, then `dataset.json` (so a directory without it is an unfinished write).
    /// Every planned chunk must be in memory: an unfinished dataset is refused.
    pub fn save(&self, dir: &Path) -> Result<(), DatasetError> {
        if self.missing_chunks > 0 {
            return Err(DatasetError::Mismatch(format!(
                "the dataset is unfinished ({} chunks missing): finish it with `toast-solver dataset` first",
                self.missing_chunks
            )));
        }
        std::fs::create_dir_all(dir).map_err(|source| DatasetError::Io { path: dir.into(), source })?;
        let (meta, r) = (&self.meta, &self.records);
        for shard in meta.shard_list() {
            for plan in plan_chunks(shard, meta.settings.samples, meta.settings.chunk_size) {
                let mut chunk = Records::new(r.n_theta, r.n_w, r.n_g);
                for index in &plan.indices {
                    let k = r.index.binary_search(index).map_err(|_| {
                        DatasetError::Mismatch(format!("sample {index} is planned but not among the records"))
                    })?;
                    chunk.push_from(r, k);
                }
                let path = dir.join(chunk_file_name(shard, plan.number));
                chunk.write(&path, meta.chunk_metadata(shard, plan.number))?;
            }
        }
        meta.write(dir)
    }

    /// Whether sample `index` is in the test split.
    pub fn is_test(&self, index: u64) -> bool {
        self.meta.split.test_indices.binary_search(&index).is_ok()
    }

    /// Positions (into `records`) of the solved records ([`SolveStatus::is_success`]),
    /// split into (train, test).
    pub fn solved_split(&self) -> (Vec<usize>, Vec<usize>) {
        (0..self.records.len())
            .filter(|&k| SolveStatus::code_is_success(self.records.status[k]))
            .partition(|&k| !self.is_test(self.records.index[k]))
    }
}
