//! `toast-solver` for this crate's problems.
fn main() -> std::process::ExitCode {
    toast_solver::cli::main::<car::Problems>()
}
