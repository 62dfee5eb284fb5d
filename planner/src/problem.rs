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
