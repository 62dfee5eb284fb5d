//! The property tests' configuration: the same cases on every run unless told otherwise,
//! and every failure kept as a regression case in the repository.
//!
//! - Seed: [`FIXED_SEED`] by default, so that `cargo test` (and CI) draws the same cases
//!   on every run and machine and passes or fails by the code alone.
//!   `PROPTEST_RNG_SEED=<n>` draws the cases of seed n; `PROPTEST_RNG_SEED=random` a fresh
//!   seed, printed on stderr (past the test harness's capture) as
//!   `PROPTEST_RNG_SEED=<n>`, the setting that draws the same cases again.
//! - Cases per property: `PROPTEST_CASES`, else each file's default.
//! - Failures: proptest appends each failing case (a `cc <seed>` line, the shrunk input
//!   as a comment) to `faults/tests/regressions/<file>.txt` and replays every line of
//!   that file first on every run, whatever the seed: commit the file and a failure
//!   found once, by any seed, is tested from then on.

use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};
use std::io::Write;
use std::sync::OnceLock;

/// The seed of the test command's cases.
pub const FIXED_SEED: u64 = 0x7057_0000_0040;

/// The seed of this run: [`FIXED_SEED`], the number `PROPTEST_RNG_SEED` gives, or (for
/// `random`) one drawn once per test binary and printed.
pub fn seed() -> u64 {
    static SEED: OnceLock<u64> = OnceLock::new();
    *SEED.get_or_init(|| match std::env::var("PROPTEST_RNG_SEED") {
        Err(_) => FIXED_SEED,
        Ok(v) if v == "random" => {
            let fresh = toast_shared::clock::run_id();
            // Straight to stderr: the harness captures only `eprintln!`, and a long run
            // that fails must say how to draw its cases again.
            let _ = writeln!(std::io::stderr(), "{}: PROPTEST_RNG_SEED={fresh}", exe_name());
            fresh
        }
        Ok(v) => v.parse().unwrap_or_else(|_| panic!("PROPTEST_RNG_SEED={v}: give a number or `random`")),
    })
}

fn exe_name() -> String {
    let exe = std::env::current_exe().unwrap_or_default();
    exe.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned())
}

/// The configuration of a file's properties: `default_cases` (or `PROPTEST_CASES`) cases
/// of [`seed`], failures kept in `regressions` (an absolute path, see the module's doc).
pub fn config(regressions: &'static str, default_cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default_cases);
    Config {
        cases,
        rng_seed: RngSeed::Fixed(seed()),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(regressions))),
        ..Config::default()
    }
}
