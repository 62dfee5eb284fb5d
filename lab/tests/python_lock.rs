//! The Python package's crate (`python/`, outside the workspace) is built with `--locked`
//! by `scripts/check-python.sh`, at the end of the test command. Its lock file goes stale
//! whenever a toast-rt crate gains a dependency; this finds that at once, as
//! `template.rs` does for `examples/car`. Unlike that check it may fetch: pyo3 and numpy
//! are no workspace dependencies, so this build did not download them (the wheel's
//! build needs them next anyway).

use std::path::Path;
use std::process::Command;

#[test]
fn the_python_crates_lock_file_matches_the_crates_it_depends_on() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let manifest = root.join("python/Cargo.toml");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let host = Command::new(rustc).args(["--print", "host-tuple"]).output().expect("rustc runs");
    let host = String::from_utf8(host.stdout).expect("a target triple").trim().to_owned();
    let out = Command::new(cargo)
        .args(["metadata", "--locked", "--format-version", "1", "--filter-platform", &host])
        .arg("--manifest-path")
        .arg(&manifest)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "python/Cargo.lock is stale (update it with `cargo metadata --format-version 1 \
         --manifest-path python/Cargo.toml >/dev/null` and commit it):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
