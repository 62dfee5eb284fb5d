//! The docs name what exists: `scripts/check-docs.py` checks README.md and docs/ against
//! the checkout's files and the binaries built beside this test (their subcommands and
//! flags, from their `--help`), and its self-test shows that it fails on a broken link,
//! anchor and flag. Here so that the test command runs it after the workspace's build.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `python3 scripts/check-docs.py --bin target/<profile> ARGS` from the checkout's root.
fn check_docs(args: &[&str]) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let exe = std::env::current_exe().expect("test executable");
    let bin: PathBuf = exe.parent().and_then(Path::parent).expect("target/<profile>").to_path_buf();
    Command::new("python3")
        .arg(root.join("scripts/check-docs.py"))
        .arg("--bin")
        .arg(&bin)
        .args(args)
        .current_dir(&root)
        .output()
        .expect("python3 runs (scripts/check-docs.py needs it)")
}

/// Asserts exit 0, showing what the check printed otherwise.
fn passes(out: &Output) {
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "scripts/check-docs.py exit {:?} (run `cargo test --workspace` first: it needs every binary):\n{stdout}{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    print!("{stdout}");
}

#[test]
fn the_docs_links_binaries_subcommands_scripts_and_flags_exist() {
    passes(&check_docs(&[]));
}

#[test]
fn the_docs_check_fails_on_a_broken_link_anchor_and_flag() {
    passes(&check_docs(&["--self-test"]));
}
