//! Where the tests find the workspace: its binaries, built beside the test, and its files.

use std::path::{Path, PathBuf};

/// A binary of another crate of the workspace, built beside this test.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let path = exe.parent().and_then(Path::parent).expect("target/<profile>").join(name);
    assert!(path.exists(), "{} is not built: run `cargo test --workspace`", path.display());
    path
}

/// The checkout's root (its `models/`, `docs/`).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}
