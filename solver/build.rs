//! Records the git commit the binary was built from (for dataset provenance), and sets
//! `cfg(ipopt_toast_shim)` when the IPOPT that ipopt-sys links is the one
//! scripts/build-ipopt.sh builds, with the `linear_solver faer` hook: its ipopt.pc says
//! `toast_linear_solver=1`. Debian's IPOPT has no hook; `faer` is then refused.
use std::path::PathBuf;
use std::process::Command;

fn main() {
    let commit = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let dirty = Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .is_some_and(|o| o.status.success() && !o.stdout.is_empty());
    let version = match commit {
        Some(c) => format!("{c}{}", if dirty { "-dirty" } else { "" }),
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=TOAST_GIT_COMMIT={version}");
    println!("cargo:rerun-if-changed=../.git/HEAD");
    println!("cargo:rerun-if-changed=../.git/index");

    println!("cargo::rustc-check-cfg=cfg(ipopt_toast_shim)");
    println!("cargo::rerun-if-env-changed=PKG_CONFIG_PATH");
    let dirs = std::env::var("PKG_CONFIG_PATH").unwrap_or_default();
    for dir in std::env::split_paths(&dirs) {
        let pc: PathBuf = dir.join("ipopt.pc");
        if let Ok(text) = std::fs::read_to_string(&pc) {
            println!("cargo::rerun-if-changed={}", pc.display());
            if text.lines().any(|l| l.trim() == "toast_linear_solver=1") {
                println!("cargo::rustc-cfg=ipopt_toast_shim");
            }
            return;
        }
    }
}
