//! The crates outside the workspace are built with `--locked`: the template of a user's
//! problem (`examples/car`) by `scripts/check-example.sh`, 25 minutes into the test
//! command, and the Python package (`python/`) by `scripts/check-python.sh`, after it.
//! Their lock files go stale whenever a toast-rt crate gains a dependency; this finds
//! that at once.

use std::path::Path;
use std::process::Command;

/// `cargo metadata --locked` of the crate at `manifest` (relative to the checkout), for
/// this machine's packages only; `offline` where the test's own build fetched them all.
fn assert_lock_file_current(manifest: &str, offline: bool) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let host = Command::new(rustc).args(["--print", "host-tuple"]).output().expect("rustc runs");
    let host = String::from_utf8(host.stdout).expect("a target triple").trim().to_owned();
    let offline = if offline { &["--offline"][..] } else { &[] };
    let out = Command::new(cargo)
        .args(["metadata", "--locked", "--format-version", "1", "--filter-platform", &host])
        .args(offline)
        .arg("--manifest-path")
        .arg(root.join(manifest))
        .output()
        .expect("cargo runs");
    let lock = manifest.replace("Cargo.toml", "Cargo.lock");
    assert!(
        out.status.success(),
        "{lock} is stale (update it with `cargo metadata {}--format-version 1 --manifest-path {manifest} \
         >/dev/null` and commit it):\n{}",
        offline.first().map_or(String::new(), |o| format!("{o} ")),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The template depends only on workspace crates: the test's build fetched every
/// package, so the check needs no network.
#[test]
fn the_templates_lock_file_matches_the_crates_it_depends_on() {
    assert_lock_file_current("examples/car/Cargo.toml", true);
}

/// pyo3 and numpy are no workspace dependencies, so this build did not download them:
/// this check may fetch (the wheel's build needs them next anyway).
#[test]
fn the_python_crates_lock_file_matches_the_crates_it_depends_on() {
    assert_lock_file_current("python/Cargo.toml", false);
}
