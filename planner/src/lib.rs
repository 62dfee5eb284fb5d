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
//! * [`problems`]: the problems shipped, one file each ([`Rover`] and [`Pdg`], the
//!   Lunar rover and Mars 3-DoF powered descent of the paper), and [`Builtin`], the
//!   registry the binaries serve; [`Problem`], [`Registry`], [`problems!`]: how a list
//!   of problem types, a user's included, becomes the commands' problems, built from
//!   their [`ProblemSettings`]. [`Mission`]: a problem's optional closed-loop part.
//! * [`rollout`](Nlp::rollout), [`lagrangian`](Nlp::lagrangian),
//!   [`violations`](Nlp::violations): what the predictor, the losses and the evaluation
//!   tables need.
//! * [`files`]: the instance and solution JSON files of `SPEC.md` section 5;
//!   [`dataset`]: the safetensors datasets of solved instances.
//! * [`Merit`]: how far a warm start is from a KKT point, as IPOPT measures it.
//! * [`EventSpec`], [`EventSchedule`]: the changes of a closed loop's problem that make
//!   its last plan stale (declared by each problem's [`Mission`]), and when they happen.
//! * [`SolveStatus`]: how a solve ended (IPOPT's codes, as stored in datasets and sent on
//!   the wire) and the one rule of what counts as solved.
#![forbid(unsafe_code)]

pub mod check;
pub mod dataset;
mod events;
pub mod files;
pub mod frame;
mod lagrangian;
mod layout;
mod merit;
mod metrics;
mod mission;
mod nlp;
mod ocp;
mod plan_view;
pub mod problems;
mod registry;
mod repair;
mod rollout;
mod sampling;
mod scalar;
mod settings;
mod shift;
mod sparsity;
mod status;

pub use events::{EventSchedule, EventSpec, ScheduleError};
pub use layout::Layout;
pub use merit::{Merit, MeritWork};
pub use metrics::{DualSignReport, Violations};
pub use metrics::{KktReport, LAGRANGIAN_GAP_TOLERANCE, VIOLATION_TOLERANCE};
pub use mission::{ITERATE_TOLERANCE, NEAR_GOAL_DISTANCE};
pub use mission::{Mission, SoftBlock};
pub use nlp::{BlockInfo, BlockKind, BuildError, Nlp, Scratch, ThetaError};
pub use ocp::{BlockSpec, Ocp, Stage};
pub use plan_view::{PlanView, Region};
pub use problems::{Builtin, FUEL_MARGIN_KG, Pdg, PdgParams, Rover, RoverParams};
pub use registry::{Problem, ProblemError, ProblemInfo, ProblemTask, Registry};
pub use repair::{ACTIVE_TOL, DUAL_FLOOR, MAX_REPAIR_ROWS, MAX_REPAIR_STEPS, RepairWork};
pub use sampling::Sampler;
pub use scalar::Scalar;
pub use settings::{ProblemSettings, RESERVED_NAMES, SettingSpec, SettingsError};
pub use status::{SolveStatus, UnknownStatus};
