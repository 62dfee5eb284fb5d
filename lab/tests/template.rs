//! The template of a user's problem (`examples/car`) is built with `--locked` outside the
//! checkout by `scripts/check-example.sh`, 25 minutes into the test command. Its lock
//! file goes stale whenever a toast-rt crate gains a dependency; this finds that at once.

use std::path::Path;
use std::process::Command;

#[test]
fn the_templates_lock_file_matches_the_crates_it_depends_on() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let manifest = root.join("examples/car/Cargo.toml");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    // This machine's packages only: the test's own build fetched them, so the check
    // needs no network (all platforms' would).
    let host = Command::new(rustc).args(["--print", "host-tuple"]).output().expect("rustc runs");
    let host = String::from_utf8(host.stdout).expect("a target triple").trim().to_owned();
    let out = Command::new(cargo)
        .args(["metadata", "--locked", "--offline", "--format-version", "1", "--filter-platform", &host])
        .arg("--manifest-path")
        .arg(&manifest)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "examples/car/Cargo.lock is stale (update it with `cargo metadata --offline --format-version 1 \
         --manifest-path examples/car/Cargo.toml >/dev/null` and commit it):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
