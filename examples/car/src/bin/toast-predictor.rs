//! `toast-predictor` for this crate's problems.
fn main() -> std::process::ExitCode {
    toast_predictor::cli::main::<car::Problems>()
}
