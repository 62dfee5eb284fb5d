//! Datasets of solved problem instances: the files `toast-solver dataset` writes and the
//! trainer reads.
//!
//! A dataset is a directory: `dataset.json` (what was generated and how: problem, SPEC
//! settings, seed, IPOPT options, row layout, code version, shards, the fixed 80:20
//! split) and chunk files `chunk-<i>of<n>-<k>.safetensors`, each a complete set of
//! records, written atomically. Tensors per chunk, one row per record:
//!
//! | tensor | dtype | shape |
//! |---|---|---|
//! | `index` | I64 | `[n]` (the sample index: `theta` is a pure function of seed and index) |
//! | `theta` | F64 | `[n, n_theta]` |
//! | `w`, `nu` | F64 | `[n, n_w]` (NaN unless solved) |
//! | `lambda` | F64 | `[n, n_g]` (NaN unless solved) |
//! | `cost`, `solve_time_s` | F64 | `[n]` |
//! | `iterations` | I64 | `[n]` |
//! | `status` | I32 | `[n]` (IPOPT's code; the names are in the metadata) |
//!
//! Readable as they are from Python (`safetensors.numpy.load_file`) and from Rust
//! ([`Dataset::open`]).

mod instances;
mod loader;
mod meta;
mod plan;
mod records;
mod synthetic;

pub use instances::{InstanceList, InstanceSource, LIST_FILE, ListedInstance, copy_instance_list};
pub use loader::Dataset;
pub use meta::{DatasetMeta, FORMAT, LayoutInfo, MAX_CHUNK, MAX_SAMPLES, MAX_SHARDS, Relabeling, Settings, Split};
pub use plan::{ChunkPlan, Shard, chunk_file_name, plan_chunks, test_indices};
pub use records::{Record, Records};
pub use synthetic::write_synthetic;

use std::path::PathBuf;

/// What can go wrong with a dataset on disk.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// `dataset.json` is missing or not valid.
    #[error("{}: not a toast-rt dataset description: {message}", path.display())]
    Meta {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// An instance list that cannot be used.
    #[error("{}: not a usable instance list: {message}", path.display())]
    List {
        /// The file.
        path: PathBuf,
        /// What is wrong (with the line).
        message: String,
    },
    /// A chunk file is damaged or does not belong to the dataset.
    #[error("{}: corrupt chunk: {message}", path.display())]
    Corrupt {
        /// The chunk file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Two datasets (or a dataset and a request) disagree.
    #[error("{0}")]
    Mismatch(String),
    /// A shard specification like `2/4` that does not parse or is out of range.
    #[error("bad shard `{0}`: write i/n with 0 <= i < n <= {max}", max = MAX_SHARDS)]
    BadShard(String),
}
