//! The subcommands.

pub mod predict;
pub mod serve;
pub mod train;

pub use toast_shared::exit::{Failure, Outcome};
