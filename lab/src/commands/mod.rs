//! The subcommands.

pub mod candidates;
pub mod compare;
pub mod eval;
pub mod relabel;
pub mod sensitivity;

pub use toast_shared::exit::{Failure, Outcome};
