//! `toast-simulator` for this crate's problems.
fn main() -> std::process::ExitCode {
    toast_simulator::cli::main::<car::Problems>()
}
