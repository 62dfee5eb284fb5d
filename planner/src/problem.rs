//! The problems this crate knows, by name.

use std::fmt;
use std::str::FromStr;

/// One of the paper's problems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ProblemKind {
    /// The Lunar rover ([`crate::Rover`]).
    Rover,
    /// Mars powered descent ([`crate::Pdg`]).
    Pdg,
}

impl ProblemKind {
    /// Every problem.
    pub const ALL: [ProblemKind; 2] = [ProblemKind::Rover, ProblemKind::Pdg];

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ProblemKind::Rover => "rover",
            ProblemKind::Pdg => "pdg",
        }
    }
}

impl fmt::Display for ProblemKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A problem name that is not one of [`ProblemKind::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown problem `{0}` (known: rover, pdg)")]
pub struct UnknownProblem(pub String);

impl FromStr for ProblemKind {
    type Err = UnknownProblem;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ProblemKind::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| UnknownProblem(s.to_string()))
    }
}

/// Work to do on whichever problem a [`ProblemKind`] names: a generic function in trait
/// form, so that command-line code is written once for every problem.
pub trait ProblemTask {
    /// What the work returns.
    type Output;
    /// Does the work on `problem`.
    fn run<P: crate::Ocp + Clone + 'static>(self, problem: P) -> Self::Output;
}

impl ProblemKind {
    /// Runs `task` on this problem with the SPEC constants (and, for the rover, the given
    /// clearance radius; `None` keeps the SPEC default).
    pub fn run<T: ProblemTask>(self, r_dist: Option<f64>, task: T) -> T::Output {
        match self {
            ProblemKind::Rover => task.run(r_dist.map_or_else(crate::Rover::default, crate::Rover::with_r_dist)),
            ProblemKind::Pdg => task.run(crate::Pdg::default()),
        }
    }
}
