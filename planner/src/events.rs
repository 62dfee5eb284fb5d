//! Scenario events: the sudden changes of a closed loop's problem that make its last plan
//! stale (the rover's new goal, new obstacle or slip; the lander's divert or velocity
//! kick). Each problem declares the events it has and how one changes its instance
//! ([`Mission::events`](crate::Mission::events),
//! [`Mission::apply_event`](crate::Mission::apply_event)); a schedule says when they
//! happen, by name, and the closed loop checks its names against the problem's.

use std::fmt;
use std::str::FromStr;

/// An event a problem declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EventSpec {
    /// Name in schedules and records (`goal`, `kick`): lower-case letters, digits, `-`
    /// and `_`.
    pub name: &'static str,
    /// What it does, for `--help`-like listings.
    pub about: &'static str,
}

/// A malformed event schedule.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ScheduleError(String);

/// When events happen: event `e` at every step that is a positive multiple of its
/// period (0: never). Parsed from `goal=10,obstacle=15,slip=0`; the names are the
/// problem's ([`EventSpec::name`]), checked when a closed loop takes the schedule.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EventSchedule {
    /// By name.
    every: Vec<(String, u32)>,
}

fn is_event_name(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'_')
}

impl EventSchedule {
    /// No events.
    pub fn none() -> Self {
        Self::default()
    }

    /// The period of `name` (0: never, or not in the schedule).
    pub fn period(&self, name: &str) -> u32 {
        self.every.iter().find(|(e, _)| e == name).map_or(0, |(_, k)| *k)
    }

    /// Whether `name` is due at MPC step `step` of a scenario (never at step 0: the first
    /// problem of a scenario is its start).
    pub fn is_due(&self, name: &str, step: u32) -> bool {
        let k = self.period(name);
        k > 0 && step > 0 && step % k == 0
    }

    /// The names of the events that ever happen, by name.
    pub fn events(&self) -> impl Iterator<Item = &str> + '_ {
        self.every.iter().filter(|(_, k)| *k > 0).map(|(e, _)| e.as_str())
    }

    /// Whether no event ever happens.
    pub fn is_empty(&self) -> bool {
        self.events().next().is_none()
    }
}

impl FromStr for EventSchedule {
    type Err = ScheduleError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut every: Vec<(String, u32)> = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty() && *p != "none") {
            let (name, k) = part
                .split_once('=')
                .ok_or_else(|| ScheduleError(format!("`{part}` is not NAME=CYCLES (e.g. goal=10)")))?;
            let name = name.trim();
            if !is_event_name(name) {
                return Err(ScheduleError(format!(
                    "`{name}` is not an event name (lower-case letters, digits, - and _)"
                )));
            }
            let k: u32 = k
                .trim()
                .parse()
                .map_err(|_| ScheduleError(format!("`{part}`: the period must be a whole number of cycles")))?;
            if every.iter().any(|(e, _)| e == name) {
                return Err(ScheduleError(format!("`{name}` is given twice")));
            }
            every.push((name.to_string(), k));
        }
        every.sort();
        Ok(Self { every })
    }
}

impl fmt::Display for EventSchedule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = self.every.iter().map(|(e, k)| format!("{e}={k}")).collect();
        if parts.is_empty() { f.write_str("none") } else { f.write_str(&parts.join(",")) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_schedule_parses_fires_on_positive_multiples_and_refuses_nonsense() {
        let s: EventSchedule = "slip=0, goal=10,obstacle=15".parse().unwrap();
        assert_eq!(s.to_string(), "goal=10,obstacle=15,slip=0");
        assert!(!s.is_due("goal", 0) && s.is_due("goal", 10) && s.is_due("goal", 30));
        assert!(s.is_due("obstacle", 30) && !s.is_due("obstacle", 10));
        assert!(!s.is_due("slip", 7) && !s.is_due("kick", 10));
        assert_eq!(s.events().collect::<Vec<_>>(), ["goal", "obstacle"]);
        assert!("none".parse::<EventSchedule>().unwrap().is_empty());
        assert!("".parse::<EventSchedule>().unwrap().is_empty());
        for bad in ["goal", "goal=x", "goal=-1", "Goal=3", "go al=3", "goal=1,goal=2", "=4"] {
            assert!(bad.parse::<EventSchedule>().is_err(), "{bad}");
        }
    }
}
