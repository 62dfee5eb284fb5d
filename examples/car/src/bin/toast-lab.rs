//! `toast-lab` for this crate's problems.
fn main() -> std::process::ExitCode {
    toast_lab::cli::main::<car::Problems>()
}
