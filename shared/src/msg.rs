//! The three messages: a fixed `#[repr(C)]` header each (iceoryx2's user header) and a
//! slice of `f64` after it, as long as the problem served needs ([`Dims`]): no message
//! is sized for the largest problem. Headers are plain numbers (`Pod`: every bit
//! pattern is a value), so garbage in shared memory is caught by the `check` of each
//! message, never by a crash.
//!
//! | message | header | numbers |
//! |---|---|---|
//! | problem | [`ProblemHeader`] | `theta` |
//! | warm start | [`WarmStartHeader`] | `theta` (echoed), `w`, `lambda`, `nu` |
//! | trajectory | [`TrajectoryHeader`] | `w`, `lambda`, `nu` |
//!
//! Every header carries the run it belongs to (`run`, the simulator's random id, echoed
//! by every answer) and the problem's fingerprint (`problem`, [`Dims::fingerprint`]), so
//! that a process drops what another run, or another problem, sent.

use crate::NAME_LEN;
use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

/// One MPC cycle's problem: its parameters `theta` follow.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Zeroable, Pod)]
#[type_name("toast::ProblemHeader")]
pub struct ProblemHeader {
    /// The run this cycle belongs to: random per simulator run.
    pub run: u64,
    /// Cycle number, increasing from 1 within a run.
    pub seq: u64,
    /// Simulator clock at send ([`crate::clock::now_ns`]).
    pub sent_ns: u64,
    /// Simulator clock by which the trajectory must be back, or the simulator stops
    /// waiting for it (0: no deadline). The solver budgets its solve from it.
    pub deadline_ns: u64,
    /// The problem's fingerprint ([`Dims::fingerprint`]).
    pub problem: u64,
    /// Length of `theta`.
    pub n_theta: u32,
    /// MPC step within the scenario (0 at its start).
    pub mpc_step: u32,
    /// Scenario index within the run.
    pub scenario: u32,
    /// Zero.
    pub reserved: u32,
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

/// A predictor's primal-dual guess for one problem: `theta` (echoed), `w`, `lambda`, `nu`
/// follow.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend, Zeroable, Pod)]
#[type_name("toast::WarmStartHeader")]
pub struct WarmStartHeader {
    /// The problem's `run`, echoed.
    pub run: u64,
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
    /// The problem's fingerprint.
    pub problem: u64,
    /// Length of `theta`.
    pub n_theta: u32,
    /// Length of `w` and `nu`.
    pub n_w: u32,
    /// Length of `lambda`.
    pub n_g: u32,
    /// [`WarmSource`] code.
    pub source: u32,
    /// [`warm_flags`]: what the solver is asked to do with it.
    pub flags: u32,
    /// Zero.
    pub reserved: u32,
    /// Which model or baseline ([`crate::write_name`]).
    pub predictor: [u8; NAME_LEN],
}

/// The flags of a warm start ([`WarmStartHeader::flags`]).
pub mod warm_flags {
    /// Race: the solver starts from its own start (the shift of its last answer, or the
    /// cold start) at once, solves from this warm start as it arrives, and answers with
    /// the first to converge (the portfolio). Without it the solver waits for the warm
    /// start and solves from it alone.
    pub const RACE: u32 = 1;
    /// Not a warm start but a predictor's announcement of its flags, sent when it starts
    /// (`seq` 0, no numbers read): the solver learns the mode before the first problem.
    pub const HELLO: u32 = 2;
}

impl Default for WarmStartHeader {
    fn default() -> Self {
        Self::zeroed()
    }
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
    /// Its own start in a race (the shift of its last answer, or the cold start), which
    /// converged first.
    Own = 4,
}

impl WarmUsed {
    /// The value of a wire code.
    pub fn from_code(code: u32) -> Option<Self> {
        [Self::Predictor, Self::FallbackLate, Self::FallbackInvalid, Self::Own].into_iter().find(|s| *s as u32 == code)
    }

    /// Lower-case name for records.
    pub fn name(self) -> &'static str {
        match self {
            Self::Predictor => "predictor",
            Self::FallbackLate => "fallback-late",
            Self::FallbackInvalid => "fallback-invalid",
            Self::Own => "own",
        }
    }
}

/// Lanes a trajectory reports on ([`TrajectoryHeader::lanes`]).
pub const LANES: usize = 4;

/// What one lane of the solver did for a problem: the start it solved from, how it ended
/// (or how far it got when the answer went out), in iterations and time.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Zeroable, Pod)]
#[type_name("toast::LaneReport")]
pub struct LaneReport {
    /// [`WarmSource`] code of its start (0: the lane did not run).
    pub source: u32,
    /// [`LaneState`] code.
    pub state: u32,
    /// IPOPT iterations (so far, where still running).
    pub iterations: u32,
    /// IPOPT wall time, microseconds (so far, where still running).
    pub us: u32,
}

/// How a lane's solve of a problem went.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaneState {
    /// Not run for this problem.
    Idle = 0,
    /// Still solving when the answer went out (stopped at its next iteration).
    Running = 1,
    /// Converged.
    Converged = 2,
    /// Ended without converging (infeasible, out of time, iteration limit).
    Failed = 3,
    /// Stopped because another lane converged first.
    Outrun = 4,
    /// Its start was refused (malformed).
    Refused = 5,
    /// Stopped at its budget (iterations or time) with a feasible iterate
    /// ([`PointKind::FeasibleIterate`]).
    Iterate = 6,
}

impl LaneState {
    /// The state of a wire code.
    pub fn from_code(code: u32) -> Option<Self> {
        [Self::Idle, Self::Running, Self::Converged, Self::Failed, Self::Outrun, Self::Refused, Self::Iterate]
            .into_iter()
            .find(|s| *s as u32 == code)
    }

    /// Lower-case name for records.
    pub fn name(self) -> &'static str {
        match self {
            Self::Idle => "idle",
            Self::Running => "running",
            Self::Converged => "converged",
            Self::Failed => "failed",
            Self::Outrun => "outrun",
            Self::Refused => "refused",
            Self::Iterate => "iterate",
        }
    }
}

/// What the point of a trajectory is ([`TrajectoryHeader::point`]).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointKind {
    /// IPOPT's final point, under the trajectory's status: the optimum where it
    /// converged, else the last iterate (no plan).
    Final = 0,
    /// The solve stopped at its budget (the status says which: iterations or time) and
    /// answers with its best iterate whose constraint violation
    /// ([`TrajectoryHeader::violation`]) is within the problem's iterate tolerance: a plan
    /// the plant may follow.
    FeasibleIterate = 1,
}

impl PointKind {
    /// The kind of a wire code.
    pub fn from_code(code: u32) -> Option<Self> {
        [Self::Final, Self::FeasibleIterate].into_iter().find(|s| *s as u32 == code)
    }

    /// Lower-case name for records.
    pub fn name(self) -> &'static str {
        match self {
            Self::Final => "final",
            Self::FeasibleIterate => "feasible-iterate",
        }
    }
}

/// The solver's answer to one problem: `w`, `lambda`, `nu` follow.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend, Zeroable, Pod)]
#[type_name("toast::TrajectoryHeader")]
pub struct TrajectoryHeader {
    /// The problem's `run`, echoed.
    pub run: u64,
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
    /// The problem's fingerprint.
    pub problem: u64,
    /// IPOPT status code (`toast_solver::SolveStatus::code`).
    pub status: i32,
    /// IPOPT iterations.
    pub iterations: u32,
    /// Length of `w` and `nu`.
    pub n_w: u32,
    /// Length of `lambda`.
    pub n_g: u32,
    /// [`WarmUsed`] code.
    pub warm: u32,
    /// [`WarmSource`] code of the warm start used (0 if none).
    pub warm_source: u32,
    /// The solve's wall-time budget, microseconds (0: none; saturates at `u32::MAX`).
    pub budget_us: u32,
    /// The lane whose solve this is (0: the solver's own, 1: the predictor's).
    pub lane: u32,
    /// The predictor serving the solver: the one whose warm start was used, else the one
    /// that last announced itself or sent a warm start (empty if none has).
    pub predictor: [u8; NAME_LEN],
    /// What each lane did for this problem, when the answer went out.
    pub lanes: [LaneReport; LANES],
    /// The constraint violation of `w` as the solver measured it (the largest excess of
    /// any row or variable over its bounds, in the problem's units; infinite where the
    /// solver had no point). At least 0, never NaN.
    pub violation: f64,
    /// [`PointKind`] code: what `w` is.
    pub point: u32,
    /// IPOPT's time before its first iterate (its set-up, the start's evaluations, the
    /// initial multipliers: `toast_solver::SolveWork::setup`), microseconds, saturating.
    pub setup_us: u32,
    /// How far `w` violates the rows the solver was allowed to soften (the problem's
    /// soft blocks, solved elastic: the largest excess over their bounds, in the
    /// problem's units; `violation` counts them only beyond their slacks). 0 for a hard
    /// solve; infinite where the solver had no point. Never NaN.
    pub slack: f64,
}

impl Default for TrajectoryHeader {
    fn default() -> Self {
        Self::zeroed()
    }
}

/// Why a message is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Malformed {
    /// A length field, or the number of numbers, does not match the problem.
    #[error("{field} is {got}, expected {expected}")]
    Length {
        /// Field name.
        field: &'static str,
        /// Value found.
        got: u64,
        /// Value expected.
        expected: u64,
    },
    /// Another problem's message (settings, sizes or name differ).
    #[error("problem fingerprint {got:016x}, expected {expected:016x} (another problem or settings)")]
    Problem {
        /// Value found.
        got: u64,
        /// Value expected.
        expected: u64,
    },
    /// Another run's message.
    #[error("run {got:016x}, expected {expected:016x} (another pipeline's message)")]
    Run {
        /// Value found.
        got: u64,
        /// Value expected.
        expected: u64,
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
    /// A number outside the range its field allows.
    #[error("{field} is {value}, outside its range ({range})")]
    Range {
        /// Field name.
        field: &'static str,
        /// Value found.
        value: f64,
        /// The range allowed.
        range: &'static str,
    },
    /// An unknown code.
    #[error("unknown {field} code {code}")]
    Code {
        /// Field name.
        field: &'static str,
        /// Value found.
        code: u32,
    },
}

fn length(field: &'static str, got: u64, expected: usize) -> Result<(), Malformed> {
    if got == expected as u64 { Ok(()) } else { Err(Malformed::Length { field, got, expected: expected as u64 }) }
}

fn finite(field: &'static str, values: &[f64]) -> Result<(), Malformed> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(Malformed::NotFinite { field, index }),
    }
}

/// The sizes of one problem's messages, and its fingerprint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dims {
    /// [`Dims::fingerprint`] of the problem.
    pub problem: u64,
    /// Length of `theta`.
    pub n_theta: usize,
    /// Length of `w`.
    pub n_w: usize,
    /// Length of `g`.
    pub n_g: usize,
}

impl Dims {
    /// The sizes of problem `name` built with `settings` (name and value pairs).
    pub fn new<'a>(
        name: &str,
        settings: impl IntoIterator<Item = (&'a str, f64)>,
        n_theta: usize,
        n_w: usize,
        n_g: usize,
    ) -> Self {
        Self { problem: Self::fingerprint(name, settings, n_theta, n_w, n_g), n_theta, n_w, n_g }
    }

    /// FNV-1a (64 bits) of the problem's name, its settings' names and values (bits) and
    /// its sizes: two processes serve the same problem when their fingerprints agree.
    pub fn fingerprint<'a>(
        name: &str,
        settings: impl IntoIterator<Item = (&'a str, f64)>,
        n_theta: usize,
        n_w: usize,
        n_g: usize,
    ) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        eat(name.as_bytes());
        for (k, v) in settings {
            eat(&[0]);
            eat(k.as_bytes());
            eat(&v.to_bits().to_le_bytes());
        }
        for n in [n_theta, n_w, n_g] {
            eat(&(n as u64).to_le_bytes());
        }
        h
    }

    /// Numbers after a problem header.
    pub fn problem_len(&self) -> usize {
        self.n_theta
    }

    /// Numbers after a warm-start header.
    pub fn warm_len(&self) -> usize {
        self.n_theta + 2 * self.n_w + self.n_g
    }

    /// Numbers after a trajectory header.
    pub fn trajectory_len(&self) -> usize {
        2 * self.n_w + self.n_g
    }
}

/// A problem in place: its header and `theta`.
#[derive(Debug, Clone, Copy)]
pub struct ProblemRef<'a> {
    /// The header.
    pub header: &'a ProblemHeader,
    /// The parameters.
    pub theta: &'a [f64],
}

/// A problem being written.
#[derive(Debug)]
pub struct ProblemMut<'a> {
    /// The header.
    pub header: &'a mut ProblemHeader,
    /// The parameters.
    pub theta: &'a mut [f64],
}

/// A warm start in place.
#[derive(Debug, Clone, Copy)]
pub struct WarmStartRef<'a> {
    /// The header.
    pub header: &'a WarmStartHeader,
    /// The problem's theta, echoed.
    pub theta: &'a [f64],
    /// Primal guess.
    pub w: &'a [f64],
    /// Constraint multipliers.
    pub lambda: &'a [f64],
    /// Bound multipliers.
    pub nu: &'a [f64],
}

/// A warm start being written.
#[derive(Debug)]
pub struct WarmStartMut<'a> {
    /// The header.
    pub header: &'a mut WarmStartHeader,
    /// The problem's theta, echoed.
    pub theta: &'a mut [f64],
    /// Primal guess.
    pub w: &'a mut [f64],
    /// Constraint multipliers.
    pub lambda: &'a mut [f64],
    /// Bound multipliers.
    pub nu: &'a mut [f64],
}

/// A trajectory in place.
#[derive(Debug, Clone, Copy)]
pub struct TrajectoryRef<'a> {
    /// The header.
    pub header: &'a TrajectoryHeader,
    /// Optimal (or last) primal point.
    pub w: &'a [f64],
    /// Its constraint multipliers.
    pub lambda: &'a [f64],
    /// Its bound multipliers.
    pub nu: &'a [f64],
}

/// A trajectory being written.
#[derive(Debug)]
pub struct TrajectoryMut<'a> {
    /// The header.
    pub header: &'a mut TrajectoryHeader,
    /// Optimal (or last) primal point.
    pub w: &'a mut [f64],
    /// Its constraint multipliers.
    pub lambda: &'a mut [f64],
    /// Its bound multipliers.
    pub nu: &'a mut [f64],
}

fn numbers(got: usize, expected: usize) -> Result<(), Malformed> {
    length("numbers", got as u64, expected)
}

impl<'a> ProblemRef<'a> {
    /// The problem of `header` and `numbers`, if their sizes are `dims`' (checks the
    /// header's problem fingerprint, lengths and finite theta).
    pub fn new(header: &'a ProblemHeader, numbers_: &'a [f64], dims: &Dims) -> Result<Self, Malformed> {
        if header.problem != dims.problem {
            return Err(Malformed::Problem { got: header.problem, expected: dims.problem });
        }
        length("n_theta", u64::from(header.n_theta), dims.n_theta)?;
        numbers(numbers_.len(), dims.problem_len())?;
        finite("theta", numbers_)?;
        Ok(Self { header, theta: numbers_ })
    }
}

impl<'a> ProblemMut<'a> {
    /// `numbers` (of [`Dims::problem_len`]) as the parts of a problem; sets the header's
    /// fingerprint and length.
    pub fn new(header: &'a mut ProblemHeader, numbers: &'a mut [f64], dims: &Dims) -> Self {
        header.problem = dims.problem;
        header.n_theta = dims.n_theta as u32;
        Self { header, theta: numbers }
    }
}

impl<'a> WarmStartRef<'a> {
    /// The warm start of `header` and `numbers` for `problem`, if it answers it: the same
    /// run, cycle and problem, `dims`' lengths, a known source, the theta echoed bit for
    /// bit, finite numbers.
    pub fn new(
        header: &'a WarmStartHeader,
        numbers_: &'a [f64],
        problem: &ProblemRef<'_>,
        dims: &Dims,
    ) -> Result<Self, Malformed> {
        let p = problem.header;
        if header.run != p.run {
            return Err(Malformed::Run { got: header.run, expected: p.run });
        }
        if header.seq != p.seq {
            return Err(Malformed::Sequence { got: header.seq, expected: p.seq });
        }
        if header.problem != dims.problem {
            return Err(Malformed::Problem { got: header.problem, expected: dims.problem });
        }
        length("n_theta", u64::from(header.n_theta), dims.n_theta)?;
        length("n_w", u64::from(header.n_w), dims.n_w)?;
        length("n_g", u64::from(header.n_g), dims.n_g)?;
        numbers(numbers_.len(), dims.warm_len())?;
        if WarmSource::from_code(header.source).is_none() {
            return Err(Malformed::Code { field: "source", code: header.source });
        }
        let (theta, rest) = numbers_.split_at(dims.n_theta);
        let (w, rest) = rest.split_at(dims.n_w);
        let (lambda, nu) = rest.split_at(dims.n_g);
        if let Some(i) = (0..dims.n_theta).find(|&i| theta[i].to_bits() != problem.theta[i].to_bits()) {
            return Err(Malformed::Theta(i));
        }
        finite("w", w)?;
        finite("lambda", lambda)?;
        finite("nu", nu)?;
        Ok(Self { header, theta, w, lambda, nu })
    }
}

impl<'a> WarmStartMut<'a> {
    /// `numbers` (of [`Dims::warm_len`]) as the parts of a warm start; sets the header's
    /// fingerprint and lengths.
    pub fn new(header: &'a mut WarmStartHeader, numbers: &'a mut [f64], dims: &Dims) -> Self {
        header.problem = dims.problem;
        (header.n_theta, header.n_w, header.n_g) = (dims.n_theta as u32, dims.n_w as u32, dims.n_g as u32);
        let (theta, rest) = numbers.split_at_mut(dims.n_theta);
        let (w, rest) = rest.split_at_mut(dims.n_w);
        let (lambda, nu) = rest.split_at_mut(dims.n_g);
        Self { header, theta, w, lambda, nu }
    }
}

impl<'a> TrajectoryRef<'a> {
    /// The trajectory of `header` and `numbers`, if it is one of `dims`' problem (the
    /// fingerprint, lengths, known warm and point codes, a violation and a slack of at
    /// least 0 and not NaN, finite numbers); its run and cycle are the reader's to judge.
    pub fn new(header: &'a TrajectoryHeader, numbers_: &'a [f64], dims: &Dims) -> Result<Self, Malformed> {
        if header.problem != dims.problem {
            return Err(Malformed::Problem { got: header.problem, expected: dims.problem });
        }
        length("n_w", u64::from(header.n_w), dims.n_w)?;
        length("n_g", u64::from(header.n_g), dims.n_g)?;
        numbers(numbers_.len(), dims.trajectory_len())?;
        if WarmUsed::from_code(header.warm).is_none() {
            return Err(Malformed::Code { field: "warm", code: header.warm });
        }
        if PointKind::from_code(header.point).is_none() {
            return Err(Malformed::Code { field: "point", code: header.point });
        }
        for (field, value) in [("violation", header.violation), ("slack", header.slack)] {
            if value.is_nan() || value < 0.0 {
                return Err(Malformed::Range { field, value, range: ">= 0, not NaN" });
            }
        }
        let (w, rest) = numbers_.split_at(dims.n_w);
        let (lambda, nu) = rest.split_at(dims.n_g);
        finite("w", w)?;
        finite("lambda", lambda)?;
        finite("nu", nu)?;
        Ok(Self { header, w, lambda, nu })
    }
}

impl<'a> TrajectoryMut<'a> {
    /// `numbers` (of [`Dims::trajectory_len`]) as the parts of a trajectory; sets the
    /// header's fingerprint and lengths.
    pub fn new(header: &'a mut TrajectoryHeader, numbers: &'a mut [f64], dims: &Dims) -> Self {
        header.problem = dims.problem;
        (header.n_w, header.n_g) = (dims.n_w as u32, dims.n_g as u32);
        let (w, rest) = numbers.split_at_mut(dims.n_w);
        let (lambda, nu) = rest.split_at_mut(dims.n_g);
        Self { header, w, lambda, nu }
    }
}

/// A message held in memory (a copy kept past its sample, or made in a test): its header
/// and its numbers.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Owned<H> {
    /// The header.
    pub header: H,
    /// The numbers after it.
    pub numbers: Vec<f64>,
}

impl<H: Copy> Owned<H> {
    /// A message of `len` zero numbers and `header`.
    pub fn new(header: H, len: usize) -> Self {
        Self { header, numbers: vec![0.0; len] }
    }

    /// Copies `header` and `numbers` in, reusing the buffer.
    pub fn copy_from(&mut self, header: &H, numbers: &[f64]) {
        self.header = *header;
        self.numbers.clear();
        self.numbers.extend_from_slice(numbers);
    }
}

impl Owned<ProblemHeader> {
    /// The problem, checked ([`ProblemRef::new`]).
    pub fn view(&self, dims: &Dims) -> Result<ProblemRef<'_>, Malformed> {
        ProblemRef::new(&self.header, &self.numbers, dims)
    }

    /// The problem's parts for writing (`numbers` resized to `dims`).
    pub fn view_mut(&mut self, dims: &Dims) -> ProblemMut<'_> {
        self.numbers.resize(dims.problem_len(), 0.0);
        ProblemMut::new(&mut self.header, &mut self.numbers, dims)
    }
}

impl Owned<WarmStartHeader> {
    /// The warm start for `problem`, checked ([`WarmStartRef::new`]).
    pub fn view<'a>(&'a self, problem: &ProblemRef<'_>, dims: &Dims) -> Result<WarmStartRef<'a>, Malformed> {
        WarmStartRef::new(&self.header, &self.numbers, problem, dims)
    }

    /// The warm start's parts for writing (`numbers` resized to `dims`).
    pub fn view_mut(&mut self, dims: &Dims) -> WarmStartMut<'_> {
        self.numbers.resize(dims.warm_len(), 0.0);
        WarmStartMut::new(&mut self.header, &mut self.numbers, dims)
    }
}

impl Owned<TrajectoryHeader> {
    /// The trajectory, checked ([`TrajectoryRef::new`]).
    pub fn view(&self, dims: &Dims) -> Result<TrajectoryRef<'_>, Malformed> {
        TrajectoryRef::new(&self.header, &self.numbers, dims)
    }

    /// The trajectory's parts for writing (`numbers` resized to `dims`).
    pub fn view_mut(&mut self, dims: &Dims) -> TrajectoryMut<'_> {
        self.numbers.resize(dims.trajectory_len(), 0.0);
        TrajectoryMut::new(&mut self.header, &mut self.numbers, dims)
    }
}
