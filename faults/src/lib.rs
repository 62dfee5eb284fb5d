//! # toast-faults: the tools of the fault suite (`scripts/faults.sh`)
//!
//! - `toast-rogue`: a process of no run that publishes well-formed messages of another
//!   run (the real wire types of [`toast_shared::msg`]) on a pipeline's services, to
//!   show that no process uses them.
//! - `toast-bad-inputs`: random bytes and random field values for every file the
//!   binaries read, and generated values for their flags, run through the real binaries;
//!   counts panics, exit statuses and multi-line errors ([`mutate`] makes the inputs).
#![forbid(unsafe_code)]

pub mod mutate;
