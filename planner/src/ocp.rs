//! The parametric optimal control problem, described stage by stage.

use crate::frame::{Frame, PointMut};
use crate::{Layout, Mission, PlanView, Sampler, Scalar};
use std::ops::Range;

/// The variables one stage function sees: `z_t`, `u_t` and `z_{t+1}`.
///
/// At the last node `t = N - 1` there is no control and no next state: `u` and `z_next`
/// are empty. Every function of an [`Ocp`] reads only its stage, which keeps each
/// derivative local to at most `2 nx + nu` variables.
#[derive(Debug, Clone, Copy)]
pub struct Stage<'a, D> {
    /// Node index `t`.
    pub t: usize,
    /// States `z_t`.
    pub z: &'a [D],
    /// Controls `u_t` (empty at the last node).
    pub u: &'a [D],
    /// Next states `z_{t+1}` (empty at the last node).
    pub z_next: &'a [D],
}

impl<'a, D> Stage<'a, D> {
    /// Splits the window `layout.window(t)` of `w` into its parts.
    pub fn from_window(layout: &Layout, t: usize, window: &'a [D]) -> Self {
        let (z, rest) = window.split_at(layout.nx);
        let (u, z_next) = rest.split_at(rest.len().min(layout.nu));
        Self { t, z, u, z_next }
    }
}

/// A block of general constraints, `rows` rows at each node of `nodes`.
///
/// Rows of the whole NLP come in block order, node by node inside a block, row by row
/// inside a node: this is how `SPEC.md` section 4 lays them out.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockSpec {
    /// Short name for tables and error messages (`"obstacles"`, `"thrust"`, ...).
    pub name: &'static str,
    /// Rows per node.
    pub rows: usize,
    /// Nodes the block applies to, in order.
    pub nodes: Range<usize>,
    /// Lower bound of each row (`f64::NEG_INFINITY` for none).
    pub lower: Vec<f64>,
    /// Upper bound of each row (`f64::INFINITY` for none; equal to `lower` for equalities).
    pub upper: Vec<f64>,
}

/// A parametric optimal control problem with forward-Euler dynamics: one type holds
/// every fact of a problem, and every part of toast-rt asks it (docs/your-problem.md).
///
/// Required, the NLP: its name, layout, horizon, names, dynamics, stage cost, parameter
/// sampler and cold start. With defaults (none): constraint blocks and simple bounds.
/// Optional, each with a documented default: symmetries ([`frame`](Ocp::frame)), what the
/// problem knows without solving ([`infeasibility`](Ocp::infeasibility)), the selecting
/// predictor's re-timed plan, the KKT regularization, and the closed-loop part
/// ([`mission`](Ocp::mission)). A registry builds it from its settings
/// ([`crate::Problem`]).
///
/// The transcription ([`crate::Nlp`]) adds what every problem shares: the stacking of
/// `w`, the initial-state rows `z_0 - z_init(theta) = 0` and the dynamics rows
/// `z_{t+1} - z_t - dt F(z_t, u_t) = 0`, in that order, before the problem's own
/// [`blocks`](Ocp::blocks).
///
/// Functions generic over [`Scalar`] must be smooth and branch-free in the variables:
/// the sparsity of the derivatives is detected from them at random points, and their
/// derivatives come from evaluating them with dual numbers.
pub trait Ocp: Send + Sync {
    /// Name on the command line and in files (`"rover"`, `"pdg"`): unique in a registry.
    fn name(&self) -> &'static str;

    /// States, controls and nodes.
    fn layout(&self) -> Layout;

    /// Final time `T_f`; the step is `dt = T_f / (N - 1)`.
    fn final_time(&self) -> f64;

    /// Names of the parameters `theta`, in order; their count is the length of `theta`.
    fn theta_names(&self) -> Vec<String>;

    /// Names of the states, in order.
    fn state_names(&self) -> &'static [&'static str];

    /// Names of the controls, in order.
    fn control_names(&self) -> &'static [&'static str];

    /// Continuous dynamics `dz = F(z, u; theta)`.
    fn dynamics<D: Scalar>(&self, z: &[D], u: &[D], theta: &[f64], dz: &mut [D]);

    /// The cost term of node `t` (the objective is the sum over all nodes).
    fn stage_cost<D: Scalar>(&self, stage: &Stage<'_, D>, theta: &[f64]) -> D;

    /// The problem's constraint blocks, in row order, after the initial-state and
    /// dynamics rows. Default: none.
    fn blocks(&self) -> Vec<BlockSpec> {
        Vec::new()
    }

    /// Rows of block `block` (an index into [`blocks`](Ocp::blocks)) at `stage.t`.
    /// Default: nothing (there are no blocks).
    fn constraint<D: Scalar>(&self, _block: usize, _stage: &Stage<'_, D>, _theta: &[f64], _out: &mut [D]) {}

    /// Simple bounds of the states at node `t` (infinite where there is none). Default:
    /// none.
    fn state_bounds(&self, _t: usize, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }

    /// Simple bounds of the controls (the same at every interval). Default: none.
    fn control_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
    }

    /// The initial state `z_init(theta)`: the first `nx` parameters.
    fn initial_state<'a>(&self, theta: &'a [f64]) -> &'a [f64] {
        &theta[..self.layout().nx]
    }

    /// Draws one parameter vector from the problem's distribution.
    fn sample_theta(&self, rng: &mut Sampler) -> Vec<f64>;

    /// The problem's cold-start primal guess (its multipliers are zero).
    fn cold_start(&self, theta: &[f64], w: &mut [f64]);

    /// The canonical frame of instance `theta` ([`crate::frame`]); the identity for a
    /// problem without symmetries.
    fn frame(&self, _theta: &[f64]) -> Frame {
        Frame::IDENTITY
    }

    /// Moves `theta` into `frame` (`to_frame`) or back to the world, in place.
    fn move_theta(&self, _frame: &Frame, _theta: &mut [f64], _to_frame: bool) {}

    /// Moves a primal-dual point into `frame` (`to_frame`) or back, in place, so that
    /// cost, constraints and Lagrangian are the same as those of the moved `theta`.
    fn move_point(&self, _frame: &Frame, _point: PointMut<'_>, _to_frame: bool) {}

    /// Number of parameters.
    fn n_theta(&self) -> usize {
        self.theta_names().len()
    }

    /// Why instance `theta` has no feasible point, where a necessary condition of
    /// feasibility that the problem knows fails by more than IPOPT's tolerances could
    /// hide; `None` otherwise (which proves nothing). Lets a real-time solver skip a
    /// solve that could only run to its budget ([`Nlp::infeasibility`](crate::Nlp::infeasibility)
    /// adds the initial state's bounds).
    fn infeasibility(&self, _theta: &[f64]) -> Option<String> {
        None
    }

    /// Whether the selecting predictor also offers the rest of the last plan re-timed
    /// over the new horizon ([`Nlp::stretch`](crate::Nlp::stretch)). Chosen per problem
    /// on the merit validation seed (docs/history/closed-loop.md): it pays where the shift's
    /// padded last interval is far from the dynamics (the lander's landing burn), and
    /// it costs where interpolated positions move the rover against its obstacles (its
    /// small primal part would have it chosen in most cycles, 1.12-1.14x the shift's
    /// iterations on steady cycles).
    fn retimed_plans(&self) -> bool {
        false
    }

    /// The closed-loop part of this problem ([`Mission`]: goal distance, arrival, safe
    /// command, noise scale, scenario events), if it has one. Default: none; the closed
    /// loop then runs with [`Mission`]'s documented defaults.
    fn mission(&self) -> Option<&dyn Mission> {
        None
    }

    /// The plane this problem's trajectories are drawn in, and the regions instance
    /// `theta` keeps out of ([`PlanView`]). Default: none (figures of trajectories are
    /// left out).
    fn plan_view(&self, _theta: &[f64]) -> Option<PlanView> {
        None
    }

    /// The static regularization of the constraint rows in the `faer` KKT factorizations
    /// of this problem's NLP (toast-kkt): a numerical fact of the problem, found by
    /// measurement against MUMPS (docs/linear-solver.md). Default `1e-10` (the rover's);
    /// the lander needs `1e-8`.
    fn kkt_static_regularization(&self) -> f64 {
        1e-10
    }
}
