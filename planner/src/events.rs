//! Scenario events: the sudden changes of a closed loop's problem that make the last
//! plan stale (a new goal, a new obstacle, a slip; a divert, a velocity kick). Each
//! problem says which it has and how one changes its instance ([`Ocp::apply_event`]);
//! a schedule says when they happen.
//!
//! [`Ocp::apply_event`]: crate::Ocp::apply_event

use std::fmt;
use std::str::FromStr;

/// A change of the problem a closed loop is solving.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Event {
    /// Rover: a new goal pose, drawn relative to the current pose as the sampler draws
    /// goals.
    Goal,
    /// Rover: an obstacle appears on or near the plan being followed.
    Obstacle,
    /// Rover: the wheels slip (a jump of position and heading).
    Slip,
    /// Lander: the landing site is re-designated (hazard detection), up to a few
    /// hundred metres away.
    Divert,
    /// Lander: a sudden velocity change (a gust, an engine transient).
    Kick,
}

impl Event {
    /// Every event, in schedule order.
    pub const ALL: [Event; 5] = [Event::Goal, Event::Obstacle, Event::Slip, Event::Divert, Event::Kick];

    /// The name used in options and records.
    pub fn name(self) -> &'static str {
        match self {
            Self::Goal => "goal",
            Self::Obstacle => "obstacle",
            Self::Slip => "slip",
            Self::Divert => "divert",
            Self::Kick => "kick",
        }
    }
}

impl fmt::Display for Event {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A malformed event schedule.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ScheduleError(String);

/// When events happen: event `e` at every step that is a positive multiple of its
/// period (0: never). Parsed from `goal=10,obstacle=15,slip=0`.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EventSchedule {
    every: Vec<(Event, u32)>,
}

impl EventSchedule {
    /// No events.
    pub fn none() -> Self {
        Self::default()
    }

    /// The events due at MPC step `step` of a scenario, in [`Event::ALL`] order (none at
    /// step 0: the first problem of a scenario is its start).
    pub fn due(&self, step: u32) -> impl Iterator<Item = Event> + '_ {
        self.every.iter().filter(move |(_, k)| *k > 0 && step > 0 && step % k == 0).map(|(e, _)| *e)
    }

    /// The events that ever happen.
    pub fn events(&self) -> impl Iterator<Item = Event> + '_ {
        self.every.iter().filter(|(_, k)| *k > 0).map(|(e, _)| *e)
    }

    /// Whether no event ever happens.
    pub fn is_empty(&self) -> bool {
        self.events().next().is_none()
    }
}

impl FromStr for EventSchedule {
    type Err = ScheduleError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut every = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty() && *p != "none") {
            let (name, k) = part
                .split_once('=')
                .ok_or_else(|| ScheduleError(format!("`{part}` is not NAME=CYCLES (e.g. goal=10)")))?;
            let event = Event::ALL.into_iter().find(|e| e.name() == name.trim()).ok_or_else(|| {
                let names: Vec<&str> = Event::ALL.iter().map(|e| e.name()).collect();
                ScheduleError(format!("unknown event `{}` (one of {})", name.trim(), names.join(", ")))
            })?;
            let k: u32 = k
                .trim()
                .parse()
                .map_err(|_| ScheduleError(format!("`{part}`: the period must be a whole number of cycles")))?;
            if every.iter().any(|(e, _)| *e == event) {
                return Err(ScheduleError(format!("`{name}` is given twice")));
            }
            every.push((event, k));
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
        assert_eq!(s.due(0).count(), 0);
        assert_eq!(s.due(10).collect::<Vec<_>>(), [Event::Goal]);
        assert_eq!(s.due(30).collect::<Vec<_>>(), [Event::Goal, Event::Obstacle]);
        assert_eq!(s.due(7).count(), 0);
        assert_eq!(s.events().collect::<Vec<_>>(), [Event::Goal, Event::Obstacle]);
        assert!("none".parse::<EventSchedule>().unwrap().is_empty());
        assert!("".parse::<EventSchedule>().unwrap().is_empty());
        for bad in ["goal", "goal=x", "goal=-1", "teleport=3", "goal=1,goal=2"] {
            assert!(bad.parse::<EventSchedule>().is_err(), "{bad}");
        }
    }
}
