//! The three payloads. Fixed size (sized by the `MAX_*` constants), `#[repr(C)]`, plain
//! numbers only: every process maps the same bytes, and garbage in them is caught by the
//! `check` of each message, never by a crash. `Pod` (checked by its derive: no padding,
//! every bit pattern valid) makes any bytes a value, so garbage cannot be undefined. Lengths travel in the message; entries
//! past them are zero.

use crate::{MAX_G, MAX_THETA, MAX_W, NAME_LEN};
use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

/// One MPC cycle's problem: the parameters `theta` (current state, goal, obstacles).
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend, Zeroable, Pod)]
#[type_name("toast::ProblemMsg")]
pub struct ProblemMsg {
    /// Cycle number, increasing from 1 within a run.
    pub seq: u64,
    /// Simulator clock at send ([`crate::clock::now_ns`]).
    pub sent_ns: u64,
    /// Simulator clock by which the trajectory must be back, or the simulator stops
    /// waiting for it (0: no deadline). The solver budgets its solve from it.
    pub deadline_ns: u64,
    /// [`crate::problem_id`] code.
    pub problem: u32,
    /// Used entries of `theta`.
    pub n_theta: u32,
    /// MPC step within the scenario (0 at its start).
    pub mpc_step: u32,
    /// Scenario index within the run.
    pub scenario: u32,
    /// The parameters.
    pub theta: [f64; MAX_THETA],
}

/// Where a warm start comes from.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WarmSource {
    /// A trained network and its rollout.
    Network = 1,
    /// The problem's cold start (SPEC), sent by the predictor process: the baseline.
    Cold = 2,
    /// The previous trajectory shifted by one node (classic MPC).
    Shift = 3,
    /// The previous trajectory's controls shifted by one node and rolled out from the
    /// current state (its multipliers shifted).
    ShiftRollout = 4,
    /// What is left of the previous trajectory re-timed over the new horizon.
    Stretch = 5,
}

impl WarmSource {
    /// The source of a wire code.
    pub fn from_code(code: u32) -> Option<Self> {
        [Self::Network, Self::Cold, Self::Shift, Self::ShiftRollout, Self::Stretch]
            .into_iter()
            .find(|s| *s as u32 == code)
    }

    /// Lower-case name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Network => "network",
            Self::Cold => "cold",
            Self::Shift => "shift",
            Self::ShiftRollout => "shift-rollout",
            Self::Stretch => "stretch",
        }
    }
}

/// A predictor's primal-dual guess for one problem.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend, Zeroable, Pod)]
#[type_name("toast::WarmStartMsg")]
pub struct WarmStartMsg {
    /// The `seq` of the problem answered.
    pub seq: u64,
    /// The problem's `sent_ns`, echoed.
    pub problem_sent_ns: u64,
    /// Predictor clock when it took the problem.
    pub received_ns: u64,
    /// Predictor clock at send.
    pub sent_ns: u64,
    /// Prediction time (network + rollout), nanoseconds.
    pub compute_ns: u64,
    /// [`crate::problem_id`] code.
    pub problem: u32,
    /// Used entries of `theta`.
    pub n_theta: u32,
    /// Used entries of `w` and `nu`.
    pub n_w: u32,
    /// Used entries of `lambda`.
    pub n_g: u32,
    /// [`WarmSource`] code.
    pub source: u32,
    /// Zero.
    pub reserved: u32,
    /// Which model or baseline ([`crate::write_name`]).
    pub predictor: [u8; NAME_LEN],
    /// The problem's `theta`, echoed (the solver checks it).
    pub theta: [f64; MAX_THETA],
    /// Primal guess.
    pub w: [f64; MAX_W],
    /// Constraint multipliers.
    pub lambda: [f64; MAX_G],
    /// Bound multipliers.
    pub nu: [f64; MAX_W],
}

/// What the solver started from.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WarmUsed {
    /// The predictor's warm start.
    Predictor = 1,
    /// Its own cold start: no warm start by the deadline.
    FallbackLate = 2,
    /// Its own cold start: the warm start was malformed.
    FallbackInvalid = 3,
}

impl WarmUsed {
    /// The value of a wire code.
    pub fn from_code(code: u32) -> Option<Self> {
        [Self::Predictor, Self::FallbackLate, Self::FallbackInvalid].into_iter().find(|s| *s as u32 == code)
    }

    /// Lower-case name for records.
    pub fn name(self) -> &'static str {
        match self {
            Self::Predictor => "predictor",
            Self::FallbackLate => "fallback-late",
            Self::FallbackInvalid => "fallback-invalid",
        }
    }
}

/// The solver's answer to one problem.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend, Zeroable, Pod)]
#[type_name("toast::TrajectoryMsg")]
pub struct TrajectoryMsg {
    /// The `seq` of the problem answered.
    pub seq: u64,
    /// The problem's `sent_ns`, echoed.
    pub problem_sent_ns: u64,
    /// Solver clock when it took the problem.
    pub problem_received_ns: u64,
    /// The warm start's `sent_ns` (0 if none was used).
    pub warm_sent_ns: u64,
    /// Solver clock when it took the warm start (0 if none).
    pub warm_received_ns: u64,
    /// Solver clock at send.
    pub sent_ns: u64,
    /// Time spent waiting for the warm start, nanoseconds.
    pub wait_ns: u64,
    /// IPOPT wall time, nanoseconds.
    pub ipopt_ns: u64,
    /// The warm start's prediction time (0 if none).
    pub predictor_compute_ns: u64,
    /// Objective at `w`.
    pub cost: f64,
    /// IPOPT status code (`toast_solver::SolveStatus::code`).
    pub status: i32,
    /// IPOPT iterations.
    pub iterations: u32,
    /// [`crate::problem_id`] code.
    pub problem: u32,
    /// Used entries of `w` and `nu`.
    pub n_w: u32,
    /// Used entries of `lambda`.
    pub n_g: u32,
    /// [`WarmUsed`] code.
    pub warm: u32,
    /// [`WarmSource`] code of the warm start used (0 if none).
    pub warm_source: u32,
    /// The solve's wall-time budget, microseconds (0: none; saturates at `u32::MAX`).
    pub budget_us: u32,
    /// The predictor whose warm start was used (empty if none).
    pub predictor: [u8; NAME_LEN],
    /// Optimal (or last) primal point.
    pub w: [f64; MAX_W],
    /// Its constraint multipliers.
    pub lambda: [f64; MAX_G],
    /// Its bound multipliers.
    pub nu: [f64; MAX_W],
}

/// Why a message is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Malformed {
    /// A length field does not match the problem.
    #[error("{field} is {got}, expected {expected}")]
    Length {
        /// Field name.
        field: &'static str,
        /// Value found.
        got: u32,
        /// Value expected.
        expected: u32,
    },
    /// Another cycle's message.
    #[error("sequence {got}, expected {expected}")]
    Sequence {
        /// Value found.
        got: u64,
        /// Value expected.
        expected: u64,
    },
    /// NaN or infinity.
    #[error("{field}[{index}] is not finite")]
    NotFinite {
        /// Field name.
        field: &'static str,
        /// Entry.
        index: usize,
    },
    /// The echoed theta differs from the problem's.
    #[error("theta echo differs from the problem's at entry {0}")]
    Theta(usize),
    /// An unknown code.
    #[error("unknown {field} code {code}")]
    Code {
        /// Field name.
        field: &'static str,
        /// Value found.
        code: u32,
    },
}

fn length(field: &'static str, got: u32, expected: usize) -> Result<(), Malformed> {
    if got as usize == expected { Ok(()) } else { Err(Malformed::Length { field, got, expected: expected as u32 }) }
}

fn finite(field: &'static str, values: &[f64]) -> Result<(), Malformed> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(Malformed::NotFinite { field, index }),
    }
}

/// The dimensions a message must have for one problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dims {
    /// [`crate::problem_id`] code.
    pub problem: u32,
    /// Length of `theta`.
    pub n_theta: usize,
    /// Length of `w`.
    pub n_w: usize,
    /// Length of `g`.
    pub n_g: usize,
}

impl Dims {
    /// The dimensions of problem `name` (`"rover"`, `"pdg"`); `None` for a problem
    /// without a wire code.
    pub fn new(name: &str, n_theta: usize, n_w: usize, n_g: usize) -> Option<Self> {
        Some(Self { problem: crate::problem_id::of(name)?, n_theta, n_w, n_g })
    }
}

impl ProblemMsg {
    /// Checks lengths and values against `dims`.
    pub fn check(&self, dims: &Dims) -> Result<(), Malformed> {
        length("problem", self.problem, dims.problem as usize)?;
        length("n_theta", self.n_theta, dims.n_theta)?;
        finite("theta", &self.theta[..dims.n_theta])
    }

    /// The used part of `theta` (empty if `n_theta` is out of range).
    pub fn theta(&self) -> &[f64] {
        self.theta.get(..self.n_theta as usize).unwrap_or(&[])
    }
}

impl WarmStartMsg {
    /// Checks that this answers `problem` (sequence, theta echo), with `dims`' lengths
    /// and finite numbers.
    pub fn check(&self, problem: &ProblemMsg, dims: &Dims) -> Result<(), Malformed> {
        if self.seq != problem.seq {
            return Err(Malformed::Sequence { got: self.seq, expected: problem.seq });
        }
        length("problem", self.problem, dims.problem as usize)?;
        length("n_theta", self.n_theta, dims.n_theta)?;
        length("n_w", self.n_w, dims.n_w)?;
        length("n_g", self.n_g, dims.n_g)?;
        if WarmSource::from_code(self.source).is_none() {
            return Err(Malformed::Code { field: "source", code: self.source });
        }
        if let Some(i) = (0..dims.n_theta).find(|&i| self.theta[i].to_bits() != problem.theta[i].to_bits()) {
            return Err(Malformed::Theta(i));
        }
        finite("w", &self.w[..dims.n_w])?;
        finite("lambda", &self.lambda[..dims.n_g])?;
        finite("nu", &self.nu[..dims.n_w])
    }
}

impl TrajectoryMsg {
    /// Checks lengths and values against `dims` (not the sequence: the reader decides).
    pub fn check(&self, dims: &Dims) -> Result<(), Malformed> {
        length("problem", self.problem, dims.problem as usize)?;
        length("n_w", self.n_w, dims.n_w)?;
        length("n_g", self.n_g, dims.n_g)?;
        if WarmUsed::from_code(self.warm).is_none() {
            return Err(Malformed::Code { field: "warm", code: self.warm });
        }
        finite("w", &self.w[..dims.n_w])?;
        finite("lambda", &self.lambda[..dims.n_g])?;
        finite("nu", &self.nu[..dims.n_w])
    }
}
