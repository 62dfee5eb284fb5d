//! How every toast-rt binary fails: one line on stderr and an exit status that tells bad
//! input (2) from anything else (1), so scripts can tell a user's mistake from a bug.

use std::fmt::Display;
use std::process::ExitCode;

/// Why a command failed, and its exit status.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// 2 for bad input, 1 otherwise.
    pub code: u8,
    /// What went wrong (printed on one line).
    pub message: String,
}

impl Failure {
    /// Bad input (a flag, a file, a message): exit 2.
    pub fn input(message: impl Display) -> Self {
        Self { code: 2, message: message.to_string() }
    }

    /// Anything else: exit 1.
    pub fn internal(message: impl Display) -> Self {
        Self { code: 1, message: message.to_string() }
    }
}

/// Result of a command.
pub type Outcome = Result<(), Failure>;

/// Ends `program`: success, or its failure as `PROGRAM: error: MESSAGE` on one line (a
/// failure with an empty message, whose command has said why already, prints nothing).
pub fn finish(program: &str, outcome: Outcome) -> ExitCode {
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            if !failure.message.is_empty() {
                eprintln!("{program}: error: {}", failure.message.replace('\n', "; "));
            }
            ExitCode::from(failure.code)
        }
    }
}
