//! What a closed loop asks of a problem beyond its NLP: the optional part of a problem.
//!
//! A problem without it ([`Ocp::mission`](crate::Ocp::mission) is `None`) runs every
//! command that does not need it, and the closed loop too, with the defaults each method
//! documents: no distance to report, no arrival (a scenario runs to its cycle limit),
//! the zero command clipped to the control bounds when there is no plan, no process
//! noise and no events. A command that needs a fact it lacks (`--noise`, `--events`)
//! says so and stops.

use crate::{EventSpec, Sampler};

/// The default of [`Mission::near_goal_distance`], in the problem's length unit: 3, the
/// rover sampler's least goal distance in metres.
pub const NEAR_GOAL_DISTANCE: f64 = 3.0;

/// The default of [`Mission::iterate_tolerance`]: 1e-4, IPOPT's own `constr_viol_tol`,
/// the largest constraint violation (unscaled) IPOPT accepts at an optimum it reports as
/// `Solve_Succeeded`. A feasible iterate is then as feasible as a converged answer.
pub const ITERATE_TOLERANCE: f64 = 1e-4;

/// A constraint block that a real-time solve may soften ([`Mission::soft_blocks`]), and
/// the price of softening it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftBlock {
    /// The block's name among the problem's [`Ocp::blocks`](crate::Ocp::blocks).
    pub block: &'static str,
    /// The exact L1 penalty of a row's violation, in the cost's units per unit of the
    /// row: finite and positive. Above every multiplier the row takes at a feasible
    /// optimum, the elastic problem's optimum is the hard one wherever the hard problem is
    /// feasible (the exact penalty); choose it from the multipliers of a dataset's
    /// validation solves.
    pub weight: f64,
}

/// The closed-loop facts of a problem. Object-safe (plain `f64` slices), so that the
/// simulator asks any problem through `Option<&dyn Mission>`.
pub trait Mission {
    /// Distance from state `z` to the goal of instance `theta`, in the problem's length
    /// unit (rover: metres to the goal position; lander: metres to the landing site). The
    /// closed loop records it every cycle, and its reports split cycles near the goal.
    fn goal_distance(&self, theta: &[f64], z: &[f64]) -> f64;

    /// The distance to the goal (in [`goal_distance`](Mission::goal_distance)'s unit)
    /// within which a cycle after a scenario's start falls in the closed-loop report's
    /// `near-goal` class: the states the problem's sampler draws no start near, where a
    /// network trained on sampled instances alone is outside its data. Each cycle's
    /// record carries it. Default: [`NEAR_GOAL_DISTANCE`], 3 (the rover's 3 m); choose
    /// yours from your sampler's least goal distance.
    fn near_goal_distance(&self) -> f64 {
        NEAR_GOAL_DISTANCE
    }

    /// The largest constraint violation ([`Nlp::constraint_violation`](crate::Nlp::constraint_violation),
    /// in the units of the problem's rows and variables) at which the iterate of a solve
    /// stopped by its budget (iterations or time) still answers its cycle as a plan: the
    /// solver marks the best such iterate as a feasible iterate, and the closed loop
    /// follows it instead of the rest of its last plan. Default: [`ITERATE_TOLERANCE`],
    /// 1e-4 (IPOPT's `constr_viol_tol`); a problem whose rows are in large units (metres
    /// of kilometre-long approaches) may allow more, one whose constraints guard safety
    /// at a finer scale less. Zero: only an exactly feasible iterate answers; below zero,
    /// none does (a budget stop is then never followed, as before this fact).
    fn iterate_tolerance(&self) -> f64 {
        ITERATE_TOLERANCE
    }

    /// The constraint blocks a real-time solve may soften. The serving solver then solves
    /// the elastic problem: each row of these blocks gets a slack variable with the
    /// block's exact L1 penalty ([`SoftBlock::weight`]), so that an event that leaves no
    /// feasible plan (an obstacle that appears too close to pass) gives the plan of least
    /// weighted violation within the cycle's budget instead of IPOPT's proof of
    /// infeasibility, and the record says how far the plan violates them. Offline solves
    /// (datasets, benches, evaluations) stay hard. Default: none (every block hard).
    fn soft_blocks(&self) -> Vec<SoftBlock> {
        Vec::new()
    }

    /// Whether a closed-loop run of instance `theta` is over at state `z`. Default:
    /// never, so that a scenario runs to its cycle limit.
    fn arrived(&self, _theta: &[f64], _z: &[f64]) -> bool {
        false
    }

    /// The command a plant applies at state `z` when it has no plan left, before it is
    /// clipped to the control bounds (rover: brake, holding the steering; lander: hold its
    /// weight). Default: zero.
    fn safe_control(&self, _theta: &[f64], _z: &[f64], u: &mut [f64]) {
        u.fill(0.0);
    }

    /// Typical magnitude of each state: the unit of process noise in a closed loop (zero
    /// for a state that no disturbance moves, such as the lander's mass). Default: empty,
    /// and a closed loop with noise refuses the problem.
    fn state_scale(&self) -> &[f64] {
        &[]
    }

    /// The scenario events this problem has ([`apply_event`](Mission::apply_event)), in
    /// the order a cycle applies those due together. Default: none.
    fn events(&self) -> &'static [EventSpec] {
        &[]
    }

    /// Applies the event named `event` (one of [`events`](Mission::events)) to a closed
    /// loop: changes the instance `theta` and the true state `z` as the event does,
    /// drawing from `rng`. `plan` holds the states of the plan being followed, from the
    /// current node on (`nx` numbers a node; empty without a plan). Returns `false`,
    /// changing nothing, where the event cannot happen now.
    fn apply_event(&self, _event: &str, _rng: &mut Sampler, _plan: &[f64], _theta: &mut [f64], _z: &mut [f64]) -> bool {
        false
    }
}
