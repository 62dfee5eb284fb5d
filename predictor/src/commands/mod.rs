//! The subcommands and what they share.

pub mod compare;
pub mod eval;
pub mod predict;
pub mod relabel;
pub mod sensitivity;
pub mod serve;
pub mod train;

use std::fmt::Display;

/// Why a command failed, and its exit status.
#[derive(Debug)]
pub struct Failure {
    /// 2 for bad input, 1 otherwise.
    pub code: u8,
    /// One line.
    pub message: String,
}

impl Failure {
    /// Bad input: exit 2.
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
