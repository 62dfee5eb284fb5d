//! Links the shared libraries the position-independent IPOPT archive needs
//! (scripts/ipopt-pic.sh): its ipopt.pc lists them on a `toast_shared_libs=` line, which
//! become link arguments of the extension module (ipopt-sys links every library its
//! pkg-config file names as a static one). Another IPOPT (no such line) adds nothing.
use std::path::PathBuf;

fn main() {
    println!("cargo::rerun-if-env-changed=PKG_CONFIG_PATH");
    let dirs = std::env::var("PKG_CONFIG_PATH").unwrap_or_default();
    for dir in std::env::split_paths(&dirs) {
        let pc: PathBuf = dir.join("ipopt.pc");
        let Ok(text) = std::fs::read_to_string(&pc) else { continue };
        println!("cargo::rerun-if-changed={}", pc.display());
        if let Some(libs) = text.lines().find_map(|l| l.trim().strip_prefix("toast_shared_libs=")) {
            for arg in libs.split_whitespace() {
                println!("cargo::rustc-cdylib-link-arg={arg}");
            }
        }
        return;
    }
}
