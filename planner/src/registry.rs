//! The problems a set of binaries serves: a list of types, and how a command runs its
//! generic work on the one a name picks.
//!
//! Every command of toast-rt is written once, generic over the problem
//! ([`ProblemTask`]); a registry is a type-level list of [`Problem`]s
//! ([`problems!`](crate::problems)) that turns a name from the command line or a file
//! into a call of that work on the problem's type, built with its settings. The binaries
//! of this workspace serve [`Builtin`](crate::Builtin); a user's crate serves its own
//! list with the same commands (docs/your-problem.md):
//!
//! ```ignore
//! type Problems = toast_planner::problems![MyProblem, toast_planner::Rover];
//! fn main() -> std::process::ExitCode { toast_solver::cli::main::<Problems>() }
//! ```

use crate::settings::{ProblemSettings, RESERVED_NAMES, SettingSpec, SettingsError};
use crate::{Nlp, Ocp};

/// A problem a registry can build: an [`Ocp`] and its settings.
pub trait Problem: Ocp + Clone + 'static {
    /// What the problem is, in one line (`toast-solver problems`; default: nothing said).
    fn about() -> &'static str {
        ""
    }

    /// The settings this problem declares, with their defaults (default: none).
    fn settings() -> &'static [SettingSpec] {
        &[]
    }

    /// The problem with `settings`: every name of [`settings`](Problem::settings), each
    /// finite (the registry resolves them). Refuses values it cannot take, saying why.
    fn build(settings: &ProblemSettings) -> Result<Self, String>;
}

/// Work to do on whichever problem a name picks: a generic function in trait form, so
/// that command-line code is written once for every problem.
pub trait ProblemTask {
    /// What the work returns.
    type Output;
    /// Does the work on `problem`, built with `settings` (every setting it declares:
    /// what files made with it record).
    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Self::Output;
}

/// A problem that cannot be had.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProblemError {
    /// No problem of the registry has this name.
    #[error("unknown problem `{name}` (known: {})", known.join(", "))]
    Unknown {
        /// The name given.
        name: String,
        /// The registry's names.
        known: Vec<&'static str>,
    },
    /// The settings are refused.
    #[error(transparent)]
    Settings(#[from] SettingsError),
}

/// What a registry says of one of its problems (`toast-solver problems`).
#[derive(Debug, Clone, PartialEq)]
pub struct ProblemInfo {
    /// Its name.
    pub name: &'static str,
    /// What it is, in one line ([`Problem::about`]).
    pub about: &'static str,
    /// States, controls, nodes.
    pub layout: crate::Layout,
    /// Lengths of theta, w and g.
    pub n_theta: usize,
    /// Length of w.
    pub n_w: usize,
    /// Length of g.
    pub n_g: usize,
    /// Its settings.
    pub settings: &'static [SettingSpec],
    /// Whether it has the closed-loop part ([`crate::Mission`]).
    pub mission: bool,
    /// Its scenario events.
    pub events: Vec<&'static str>,
}

/// A type-level list of problems: `()` or `(P, Rest)`; written with
/// [`problems!`](crate::problems).
pub trait Registry: 'static {
    /// Runs `task` on the problem named `name`, built with the settings `given` (any
    /// others at their defaults).
    fn run<T: ProblemTask>(name: &str, given: &ProblemSettings, task: T) -> Result<T::Output, ProblemError> {
        match Self::dispatch(name, given, task) {
            Ok(out) => out,
            Err(_) => Err(ProblemError::Unknown { name: name.into(), known: Self::names() }),
        }
    }

    /// The names of the problems, in list order.
    fn names() -> Vec<&'static str>;

    /// What each problem is, in list order (each built with its default settings).
    fn describe() -> Result<Vec<ProblemInfo>, String>;

    /// Checks the list once, where a binary starts: every problem builds with its
    /// default settings and transcribes, no two share a name, and no setting takes a
    /// name that files use for something else ([`RESERVED_NAMES`]).
    fn check() -> Result<(), String> {
        let infos = Self::describe()?;
        for (i, a) in infos.iter().enumerate() {
            if infos[..i].iter().any(|b| b.name == a.name) {
                return Err(format!("two problems of this registry are named `{}`", a.name));
            }
            if let Some(s) = a.settings.iter().find(|s| RESERVED_NAMES.contains(&s.name)) {
                return Err(format!("{}: setting `{}` takes a name files use for something else", a.name, s.name));
            }
        }
        Ok(())
    }

    /// Runs `task` if this list has `name`; gives it back otherwise.
    #[doc(hidden)]
    fn dispatch<T: ProblemTask>(
        name: &str,
        given: &ProblemSettings,
        task: T,
    ) -> Result<Result<T::Output, ProblemError>, T>;
}

impl Registry for () {
    fn names() -> Vec<&'static str> {
        Vec::new()
    }

    fn describe() -> Result<Vec<ProblemInfo>, String> {
        Ok(Vec::new())
    }

    fn dispatch<T: ProblemTask>(_: &str, _: &ProblemSettings, task: T) -> Result<Result<T::Output, ProblemError>, T> {
        Err(task)
    }
}

/// `P` with its default settings.
fn by_default<P: Problem>() -> Result<P, String> {
    let defaults = ProblemSettings::new().resolve("problem", P::settings()).map_err(|e| e.to_string())?;
    P::build(&defaults).map_err(|e| format!("a problem does not build with its default settings: {e}"))
}

impl<P: Problem, R: Registry> Registry for (P, R) {
    fn names() -> Vec<&'static str> {
        let mut names: Vec<&'static str> = by_default::<P>().map(|p| p.name()).into_iter().collect();
        names.extend(R::names());
        names
    }

    fn describe() -> Result<Vec<ProblemInfo>, String> {
        let p = by_default::<P>()?;
        let name = p.name();
        let events = p.mission().map(|m| m.events().iter().map(|e| e.name).collect()).unwrap_or_default();
        let mission = p.mission().is_some();
        let nlp = Nlp::new(p).map_err(|e| e.to_string())?;
        let mut infos = vec![ProblemInfo {
            name,
            about: P::about(),
            layout: nlp.layout(),
            n_theta: nlp.n_theta(),
            n_w: nlp.n_w(),
            n_g: nlp.n_g(),
            settings: P::settings(),
            mission,
            events,
        }];
        infos.extend(R::describe()?);
        Ok(infos)
    }

    fn dispatch<T: ProblemTask>(
        name: &str,
        given: &ProblemSettings,
        task: T,
    ) -> Result<Result<T::Output, ProblemError>, T> {
        let Ok(default) = by_default::<P>() else { return R::dispatch(name, given, task) };
        if default.name() != name {
            return R::dispatch(name, given, task);
        }
        let settings = match given.resolve(name, P::settings()) {
            Ok(s) => s,
            Err(e) => return Ok(Err(e.into())),
        };
        Ok(match P::build(&settings) {
            Ok(problem) => Ok(task.run(problem, &settings)),
            Err(reason) => Err(SettingsError::Invalid { problem: name.into(), reason }.into()),
        })
    }
}

/// A registry of the problem types given: `problems![Rover, Pdg]` is `(Rover, (Pdg, ()))`.
#[macro_export]
macro_rules! problems {
    () => { () };
    ($p:ty $(, $rest:ty)* $(,)?) => { ($p, $crate::problems!($($rest),*)) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Builtin, Pdg, Rover};

    struct Name;
    impl ProblemTask for Name {
        type Output = (&'static str, String);
        fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Self::Output {
            (problem.name(), settings.to_string())
        }
    }

    #[test]
    fn a_name_picks_its_problem_built_with_checked_settings() {
        let none = ProblemSettings::new();
        let r = |s: &str| ProblemSettings::parse(&[s]).unwrap();
        assert_eq!(Builtin::run("rover", &none, Name), Ok(("rover", "r_dist=0.075".into())));
        assert_eq!(Builtin::run("rover", &r("r_dist=0.1"), Name), Ok(("rover", "r_dist=0.1".into())));
        assert_eq!(Builtin::run("pdg", &none, Name), Ok(("pdg", "none".into())));
        assert!(matches!(Builtin::run("pdg", &r("r_dist=0.1"), Name), Err(ProblemError::Settings(_))));
        for bad in ["r_dist=-1", "r_dist=inf"] {
            assert!(matches!(Builtin::run("rover", &r(bad), Name), Err(ProblemError::Settings(_))), "{bad}");
        }
        let e = Builtin::run("boat", &none, Name).unwrap_err();
        assert!(e.to_string().starts_with("unknown problem `boat` (known: rover, pdg"), "{e}");
        // A registry of one, and a user's list that adds to the built-in one.
        type Mine = crate::problems![Pdg];
        assert!(Mine::run("rover", &none, Name).is_err());
        type Both = (Rover, Mine);
        assert_eq!(Both::names(), ["rover", "pdg"]);
        Builtin::check().unwrap();
        assert!(<(Rover, Builtin)>::check().unwrap_err().contains("two problems"));
    }
}
