//! # toast-planner: the optimal-control core of toast-rt
//!
//! Everything the other crates know about a trajectory optimization problem lives here,
//! written once: the solver feeds IPOPT from it, the predictor rolls its controls out
//! through it, the simulator steps its dynamics, and the trainer differentiates its
//! Lagrangian. Pure Rust: no IPOPT, no IPC, no network code.
//!
//! * [`Ocp`]: a parametric optimal control problem described stage by stage (continuous
//!   dynamics, stage costs, constraint blocks, bounds, the sampling of its parameters
//!   `theta` and its cold start). Generic over the number type, so one definition is
//!   evaluated with `f64` and with the dual numbers of `num-dual`.
//! * [`Nlp`]: the transcription of an [`Ocp`] into the NLP of `SPEC.md` section 1
//!   (stacked `w = (z_0, u_0, ..., z_{N-1})`, forward-Euler dynamics, the row order of
//!   section 4) with exact, sparse first and second derivatives whose cost grows
//!   linearly with the horizon.
//! * [`Rover`] and [`Pdg`]: the Lunar rover and Mars 3-DoF powered descent of the paper.
//! * [`rollout`](Nlp::rollout), [`lagrangian`](Nlp::lagrangian),
//!   [`violations`](Nlp::violations): what the predictor, the losses and the evaluation
//!   tables need.
//! * [`files`]: the instance and solution JSON files of `SPEC.md` section 5;
//!   [`dataset`]: the safetensors datasets of solved instances.
//! * [`Merit`]: how far a warm start is from a KKT point, as IPOPT measures it.
//! * [`Event`], [`EventSchedule`]: the changes of a closed loop's problem that make its
//!   last plan stale, and when they happen.
//! * [`SolveStatus`]: how a solve ended (IPOPT's codes, as stored in datasets and sent on
//!   the wire) and the one rule of what counts as solved.
#![forbid(unsafe_code)]

pub mod dataset;
mod events;
pub mod files;
pub mod frame;
mod lagrangian;
mod layout;
mod merit;
mod metrics;
mod nlp;
mod ocp;
mod pdg;
mod problem;
mod repair;
mod rollout;
mod rover;
mod sampling;
mod scalar;
mod shift;
mod sparsity;
mod status;

pub use events::{Event, EventSchedule, ScheduleError};
pub use layout::Layout;
pub use merit::{Merit, MeritWork};
pub use metrics::{DualSignReport, Violations};
pub use metrics::{KktReport, LAGRANGIAN_GAP_TOLERANCE, VIOLATION_TOLERANCE};
pub use nlp::{BlockInfo, BlockKind, BuildError, Nlp, Scratch, ThetaError};
pub use ocp::{BlockSpec, Ocp, Stage};
pub use pdg::{FUEL_MARGIN_KG, Pdg, PdgParams};
pub use problem::{ProblemError, ProblemKind, ProblemTask, UnknownProblem};
pub use repair::{ACTIVE_TOL, DUAL_FLOOR, MAX_REPAIR_ROWS, RepairWork};
pub use rover::{Rover, RoverParams};
pub use sampling::Sampler;
pub use scalar::Scalar;
pub use status::{SolveStatus, UnknownStatus};
