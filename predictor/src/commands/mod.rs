//! The subcommands.

pub mod predict;
pub mod serve;
#[cfg(feature = "train")]
pub mod train;

pub use toast_shared::exit::{Failure, Outcome};
