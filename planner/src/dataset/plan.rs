//! Which samples go where: shards, chunks and the train/test split.

use super::DatasetError;
use crate::Sampler;
use std::str::FromStr;

/// One of `count` disjoint subsets of the sample indices: those with
/// `index % count == shard`. Lets `count` machines (a Slurm array, Kubernetes indexed
/// jobs) each generate one part of the same dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shard {
    /// This shard, `0 <= index < count`.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// The whole dataset.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// The sample indices of this shard among `0..samples`.
    pub fn indices(&self, samples: u64) -> impl Iterator<Item = u64> + '_ {
        (self.index..samples).step_by(self.count as usize)
    }
}

impl FromStr for Shard {
    type Err = DatasetError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || DatasetError::BadShard(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        // At most MAX_SHARDS, as a dataset.json holds: a larger count makes a dataset no
        // reader opens.
        if count == 0 || index >= count || count > super::MAX_SHARDS {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// One chunk to generate: its file number and its sample indices.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChunkPlan {
    /// The shard it belongs to.
    pub shard: Shard,
    /// Chunk number within the shard.
    pub number: u64,
    /// Its sample indices, ascending.
    pub indices: Vec<u64>,
}

/// Chunk `number` of `shard`: `chunk-<i>of<n>-<number>.safetensors`.
pub fn chunk_file_name(shard: Shard, number: u64) -> String {
    format!("chunk-{}of{}-{number:05}.safetensors", shard.index, shard.count)
}

/// The chunks of a shard: its indices in order, `chunk_size` at a time.
pub fn plan_chunks(shard: Shard, samples: u64, chunk_size: u64) -> Vec<ChunkPlan> {
    let indices: Vec<u64> = shard.indices(samples).collect();
    indices
        .chunks(chunk_size.max(1) as usize)
        .enumerate()
        .map(|(number, c)| ChunkPlan { shard, number: number as u64, indices: c.to_vec() })
        .collect()
}

/// Seed of the split's shuffle (fixed: the split depends on the dataset's own seed and
/// size only).
const SPLIT_STREAM: u64 = 0x5B11_7000;

/// The test split: `round(fraction * samples)` indices drawn by a Fisher-Yates shuffle of
/// `0..samples` seeded by the dataset seed; sorted.
pub fn test_indices(samples: u64, seed: u64, fraction: f64) -> Vec<u64> {
    let mut all: Vec<u64> = (0..samples).collect();
    let mut rng = Sampler::for_sample(seed ^ 0x7E57_5B11_7000_0000, SPLIT_STREAM);
    rng.shuffle(&mut all);
    let n_test = (fraction * samples as f64).round() as usize;
    let mut test = all[..n_test].to_vec();
    test.sort_unstable();
    test
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_indices() {
        let shards: Vec<Shard> = (0..3).map(|i| format!("{i}/3").parse().unwrap()).collect();
        let mut all: Vec<u64> = shards.iter().flat_map(|s| s.indices(10).collect::<Vec<_>>()).collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert!("3/3".parse::<Shard>().is_err() && "1/0".parse::<Shard>().is_err() && "x".parse::<Shard>().is_err());
        assert!("0/1000000".parse::<Shard>().is_ok() && "0/1000001".parse::<Shard>().is_err());
        assert!("0/18446744073709551615".parse::<Shard>().is_err());
    }

    #[test]
    fn chunks_cover_a_shard_in_order() {
        let plan = plan_chunks(Shard { index: 1, count: 2 }, 11, 2);
        assert_eq!(plan.len(), 3);
        assert_eq!(plan[0].indices, vec![1, 3]);
        assert_eq!(plan[2].indices, vec![9]);
    }

    #[test]
    fn split_is_exact_fixed_and_seeded() {
        let t = test_indices(7200, 0, 0.2);
        assert_eq!(t.len(), 1440);
        assert_eq!(t, test_indices(7200, 0, 0.2));
        assert_ne!(t, test_indices(7200, 1, 0.2));
        assert!(t.windows(2).all(|p| p[0] < p[1]) && *t.last().unwrap() < 7200);
    }
}
