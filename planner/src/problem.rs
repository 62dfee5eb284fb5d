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

/// A problem that cannot be built from the settings given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProblemError {
    /// A clearance radius for a problem without obstacles.
    #[error("r_dist applies to the rover only, not to {0}")]
    RDistNotApplicable(ProblemKind),
    /// A clearance radius that is not a positive, finite length.
    #[error("r_dist {0} is not a finite length >= 0 (m)")]
    BadRDist(f64),
}

impl ProblemKind {
    /// Checks the settings of this problem: the rover's clearance radius `r_dist`, if
    /// given, is a finite length `>= 0`; no other problem takes one.
    pub fn check(self, r_dist: Option<f64>) -> Result<(), ProblemError> {
        match (self, r_dist) {
            (_, None) => Ok(()),
            (ProblemKind::Rover, Some(r)) if r.is_finite() && r >= 0.0 => Ok(()),
            (ProblemKind::Rover, Some(r)) => Err(ProblemError::BadRDist(r)),
            (kind, Some(_)) => Err(ProblemError::RDistNotApplicable(kind)),
        }
    }

    /// Runs `task` on this problem with the SPEC constants (and, for the rover, the given
    /// clearance radius; `None` keeps the SPEC default), once [`check`](Self::check)
    /// has accepted them. Every command builds its problem here.
    pub fn run<T: ProblemTask>(self, r_dist: Option<f64>, task: T) -> Result<T::Output, ProblemError> {
        self.check(r_dist)?;
        Ok(match self {
            ProblemKind::Rover => task.run(r_dist.map_or_else(crate::Rover::default, crate::Rover::with_r_dist)),
            ProblemKind::Pdg => task.run(crate::Pdg::default()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Name;
    impl ProblemTask for Name {
        type Output = &'static str;
        fn run<P: crate::Ocp + Clone + 'static>(self, problem: P) -> &'static str {
            problem.name()
        }
    }

    #[test]
    fn r_dist_is_checked_once_for_every_command() {
        assert_eq!(ProblemKind::Rover.run(Some(0.1), Name), Ok("rover"));
        assert_eq!(ProblemKind::Pdg.run(None, Name), Ok("pdg"));
        assert_eq!(ProblemKind::Pdg.run(Some(0.1), Name), Err(ProblemError::RDistNotApplicable(ProblemKind::Pdg)));
        assert_eq!(ProblemKind::Rover.run(Some(0.0), Name), Ok("rover"));
        for bad in [-1.0, f64::INFINITY] {
            assert_eq!(ProblemKind::Rover.run(Some(bad), Name), Err(ProblemError::BadRDist(bad)));
        }
        assert!(matches!(ProblemKind::Rover.run(Some(f64::NAN), Name), Err(ProblemError::BadRDist(_))));
    }
}
