//! A problem's own settings (the rover's clearance radius `r_dist`): declared by the
//! problem ([`Problem::settings`](crate::Problem::settings)), given on any command as
//! `--set NAME=VALUE`, checked by the problem when it is built, and recorded in every
//! file made with them (instance files, datasets, models), so that a file always says
//! which problem it belongs to.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// One setting a problem declares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettingSpec {
    /// Name on the command line and in files (`r_dist`).
    pub name: &'static str,
    /// The value where none is given.
    pub default: f64,
    /// What it is, with its unit, for `problems` listings and errors.
    pub about: &'static str,
}

/// Keys of instance files and instance lists that are not settings: a problem may not
/// declare a setting of these names (they sit beside the settings in one JSON object).
pub const RESERVED_NAMES: [&str; 5] = ["problem", "theta", "group", "step", "event"];

/// Settings by name: what a user gave (some names), or what a problem was built with
/// (every name it declares, defaults filled in: [`resolve`](Self::resolve)).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ProblemSettings(BTreeMap<String, f64>);

/// Settings refused by a problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// A name the problem does not declare.
    #[error("{problem} has no setting `{name}` ({})", known_list(known))]
    Unknown {
        /// The problem.
        problem: String,
        /// The name given.
        name: String,
        /// The names it has.
        known: Vec<&'static str>,
    },
    /// NaN or infinite.
    #[error("setting {name} = {value} is not a finite number")]
    NotFinite {
        /// The setting.
        name: String,
        /// The value.
        value: f64,
    },
    /// `--set` text that is not `NAME=NUMBER`.
    #[error("`{0}` is not NAME=NUMBER (e.g. r_dist=0.1)")]
    Syntax(String),
    /// Two sources give different values.
    #[error("setting {name} is {a} in {a_from} but {b} in {b_from}")]
    Conflict {
        /// The setting.
        name: String,
        /// One value.
        a: f64,
        /// Where it comes from.
        a_from: String,
        /// The other.
        b: f64,
        /// Where that comes from.
        b_from: String,
    },
    /// The problem's own check refused a value.
    #[error("{problem}: {reason}")]
    Invalid {
        /// The problem.
        problem: String,
        /// Why.
        reason: String,
    },
}

fn known_list(known: &[&str]) -> String {
    if known.is_empty() { "it has none".into() } else { format!("it has {}", known.join(", ")) }
}

impl ProblemSettings {
    /// No settings.
    pub fn new() -> Self {
        Self::default()
    }

    /// The value of `name`, if given.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.get(name).copied()
    }

    /// The value of a setting the problem declares: after [`resolve`](Self::resolve)
    /// every declared name is present; `default` otherwise.
    pub fn value(&self, name: &str, default: f64) -> f64 {
        self.get(name).unwrap_or(default)
    }

    /// Sets `name`.
    pub fn insert(&mut self, name: &str, value: f64) {
        self.0.insert(name.to_string(), value);
    }

    /// Whether none is given.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Name and value pairs, by name.
    pub fn iter(&self) -> impl Iterator<Item = (&str, f64)> {
        self.0.iter().map(|(k, v)| (k.as_str(), *v))
    }

    /// Parses the `--set` values `NAME=NUMBER` (one per item).
    pub fn parse<S: AsRef<str>>(items: &[S]) -> Result<Self, SettingsError> {
        let mut out = Self::new();
        for item in items {
            let s = item.as_ref();
            let (name, value) = s.split_once('=').ok_or_else(|| SettingsError::Syntax(s.into()))?;
            let value: f64 = value.trim().parse().map_err(|_| SettingsError::Syntax(s.into()))?;
            let name = name.trim();
            if name.is_empty() {
                return Err(SettingsError::Syntax(s.into()));
            }
            if let Some(old) = out.get(name).filter(|old| old.to_bits() != value.to_bits()) {
                return Err(SettingsError::Conflict {
                    name: name.into(),
                    a: old,
                    a_from: "--set".into(),
                    b: value,
                    b_from: "--set".into(),
                });
            }
            out.insert(name, value);
        }
        Ok(out)
    }

    /// These settings with `over`'s on top: `over` wins where both give a name.
    pub fn overridden_by(&self, over: &ProblemSettings) -> Self {
        let mut out = self.clone();
        for (k, v) in over.iter() {
            out.insert(k, v);
        }
        out
    }

    /// These settings and `other`'s together, refusing a name the two give different
    /// values (`self` comes from `from`, `other` from `other_from`).
    pub fn merged(&self, from: &str, other: &ProblemSettings, other_from: &str) -> Result<Self, SettingsError> {
        let mut out = self.clone();
        for (k, v) in other.iter() {
            match self.get(k) {
                Some(a) if a.to_bits() != v.to_bits() => {
                    return Err(SettingsError::Conflict {
                        name: k.into(),
                        a,
                        a_from: from.into(),
                        b: v,
                        b_from: other_from.into(),
                    });
                }
                _ => out.insert(k, v),
            }
        }
        Ok(out)
    }

    /// Every setting of `declared`: the given value, or its default. Refuses names not
    /// declared and values that are not finite (the problem checks the rest when it is
    /// built).
    pub fn resolve(&self, problem: &str, declared: &[SettingSpec]) -> Result<Self, SettingsError> {
        if let Some(name) = self.0.keys().find(|k| !declared.iter().any(|d| d.name == k.as_str())) {
            return Err(SettingsError::Unknown {
                problem: problem.into(),
                name: name.clone(),
                known: declared.iter().map(|d| d.name).collect(),
            });
        }
        let mut out = Self::new();
        for d in declared {
            let value = self.value(d.name, d.default);
            if !value.is_finite() {
                return Err(SettingsError::NotFinite { name: d.name.into(), value });
            }
            out.insert(d.name, value);
        }
        Ok(out)
    }

    /// Older files wrote the rover's clearance radius as its own field `r_dist`: these
    /// settings with it added (refused where both give it, differently).
    pub fn with_legacy_r_dist(self, r_dist: Option<f64>) -> Result<Self, SettingsError> {
        match r_dist {
            None => Ok(self),
            Some(r) => {
                let mut legacy = Self::new();
                legacy.insert("r_dist", r);
                self.merged("settings", &legacy, "r_dist")
            }
        }
    }
}

impl fmt::Display for ProblemSettings {
    /// `r_dist=0.075,...`, or `none`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return f.write_str("none");
        }
        let parts: Vec<String> = self.iter().map(|(k, v)| format!("{k}={v}")).collect();
        f.write_str(&parts.join(","))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DECLARED: [SettingSpec; 1] = [SettingSpec { name: "r_dist", default: 0.075, about: "m" }];

    #[test]
    fn settings_parse_resolve_with_defaults_and_refuse_nonsense() {
        let given = ProblemSettings::parse(&["r_dist=0.1"]).unwrap();
        assert_eq!(given.resolve("rover", &DECLARED).unwrap().get("r_dist"), Some(0.1));
        let none = ProblemSettings::new().resolve("rover", &DECLARED).unwrap();
        assert_eq!((none.get("r_dist"), none.to_string().as_str()), (Some(0.075), "r_dist=0.075"));
        for bad in ["r_dist", "r_dist=x", "=1", "r_dist=0.1=2"] {
            assert!(ProblemSettings::parse(&[bad]).is_err(), "{bad}");
        }
        assert!(ProblemSettings::parse(&["r_dist=1", "r_dist=2"]).is_err());
        let unknown = ProblemSettings::parse(&["radius=1"]).unwrap().resolve("rover", &DECLARED).unwrap_err();
        assert_eq!(unknown.to_string(), "rover has no setting `radius` (it has r_dist)");
        let nan = ProblemSettings::parse(&["r_dist=NaN"]).unwrap();
        assert!(matches!(nan.resolve("rover", &DECLARED), Err(SettingsError::NotFinite { .. })));
        let e = ProblemSettings::parse(&["a=1"]).unwrap().resolve("pdg", &[]).unwrap_err();
        assert_eq!(e.to_string(), "pdg has no setting `a` (it has none)");
    }

    #[test]
    fn the_legacy_field_merges_and_conflicts_are_named() {
        let s = ProblemSettings::new().with_legacy_r_dist(Some(0.075)).unwrap();
        assert_eq!(s.get("r_dist"), Some(0.075));
        let e = ProblemSettings::parse(&["r_dist=0.1"]).unwrap().with_legacy_r_dist(Some(0.075)).unwrap_err();
        assert!(e.to_string().contains("0.1 in settings but 0.075 in r_dist"), "{e}");
        let over = ProblemSettings::parse(&["r_dist=0.2"]).unwrap();
        assert_eq!(s.overridden_by(&over).get("r_dist"), Some(0.2));
    }
}
