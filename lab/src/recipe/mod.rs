//! A model for a problem nobody tuned, by measurement: `toast-lab recipe`.
//!
//! The settings that decide whether a learned warm start helps IPOPT (the loss and its
//! Lagrangian weight, the network's size, the epochs, the labels' relabel passes, the
//! repair steps and dual floor of the warm start) differ between problems, and were
//! found by hand for the shipped models (docs/results.md). The recipe finds them as
//! those hand searches did, with no hand in it:
//!
//! 1. a dataset of the problem (its test split unused), and validation instances drawn
//!    from a seed of their own;
//! 2. a small greedy search ([`search`]): trials of training settings in stages (the
//!    default settings, other losses, larger networks, relabeled labels, more epochs),
//!    each trained model scored under every warm-start conditioning by the measured
//!    IPOPT time of cold and warm solves of the validation instances
//!    ([`crate::heldout`]'s machinery); each stage starts from the best-scored trial so
//!    far, and a trial that does not fit the time budget is skipped;
//! 3. the best-scored trial and conditioning become the model, with every trial and its
//!    scores, the choice and why in its JSON (`recipe`);
//! 4. a report on fresh seeds, drawn at random once the choice is made and recorded.
//!
//! Every step is recorded in a state file ([`state::STATE_FILE`]) as it ends, and a
//! trial's training keeps a checkpoint after every epoch: a killed run, started again
//! with the same command, continues where it stopped and repeats nothing it finished.

pub mod runner;
pub mod search;
pub mod state;

pub use search::{Budget, Runner, search};
pub use state::{Request, State, TrainSpec};
