//! Candle's own CPU threads, left out of training.
//!
//! The trainer parallelizes over the batch: each of `--threads` workers takes a share
//! through the network, the loss and the backward pass. Candle's parallel element-wise
//! operations inside those shares run on its barrier pool, which serializes concurrent
//! callers and spins while it waits, and its parallel GEMMs split the same cores again:
//! they only contend (measured in docs/history/training.md).
//!
//! Candle reads its thread count from the environment (`CANDLE_NUM_THREADS`, else
//! `RAYON_NUM_THREADS`) when it first builds its pool, so the process can only choose it
//! by `std::env::set_var`, which is unsafe where another thread may read or write the
//! environment at the same time. That is ruled out here by counting the process's
//! threads first.
#![allow(unsafe_code)]

/// The variable that sets both candle's barrier pool and its GEMM threads (the trainer's
/// own pool is sized by `--threads`, not by it).
const VARIABLE: &str = "RAYON_NUM_THREADS";

/// Runs candle on one thread per caller unless the user set its thread count.
///
/// It does nothing where a thread-count variable is already set, or where the process
/// has more than one thread (or the count cannot be read), since changing the
/// environment is then not sound.
pub fn single_threaded_candle() {
    let user_set = std::env::var_os("CANDLE_NUM_THREADS").is_some() || std::env::var_os(VARIABLE).is_some();
    if user_set || !single_threaded() {
        return;
    }
    // SAFETY: the process has exactly one thread (this one), counted just above, and
    // nothing in this function starts another, so no thread can read or write the
    // environment while it is changed.
    unsafe { std::env::set_var(VARIABLE, "1") };
}

/// Whether this process has exactly one thread (Linux: the entries of
/// `/proc/self/task`; elsewhere unknown, so no).
fn single_threaded() -> bool {
    std::fs::read_dir("/proc/self/task").is_ok_and(|tasks| tasks.count() == 1)
}
