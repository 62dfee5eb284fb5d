//! The Lunar surface rover of the paper (SPEC section 2).

use crate::frame::{Frame, PointMut};
use crate::{
    BlockSpec, EventSpec, Layout, Mission, Ocp, PlanView, Problem, ProblemSettings, Region, Sampler, Scalar,
    SettingSpec, SoftBlock, Stage,
};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, FRAC_PI_8, PI};

/// Constants of the rover problem; [`Default`] is the SPEC's (paper Table 1).
#[derive(Debug, Clone, PartialEq)]
pub struct RoverParams {
    /// Nodes `N` (61: `dt` = 0.5 s).
    pub nodes: usize,
    /// Final time `T_f` in s.
    pub final_time: f64,
    /// Number of obstacles (5); theta has `9 + 2 n_obstacles` numbers.
    pub n_obstacles: usize,
    /// Obstacle clearance radius `r_dist` in m.
    pub r_dist: f64,
    /// Wheelbase `L` in m.
    pub wheelbase: f64,
    /// Steering actuator lag rate `k1` in 1/s.
    pub k1: f64,
    /// Acceleration actuator lag rate `k2` in 1/s.
    pub k2: f64,
    /// Steering bound (states and controls), rad.
    pub delta_max: f64,
    /// Speed bound `[0, v_max]`, m/s.
    pub v_max: f64,
    /// Acceleration bound (states and controls), m/s^2.
    pub a_max: f64,
    /// Weight of the steering-rate (jerk) term.
    pub w_jerk: f64,
    /// Weight of the acceleration term.
    pub w_acc: f64,
}

impl Default for RoverParams {
    fn default() -> Self {
        Self {
            nodes: 61,
            final_time: 30.0,
            n_obstacles: 5,
            r_dist: 0.075,
            wheelbase: 2.7,
            k1: 1.0,
            k2: 1.0,
            delta_max: FRAC_PI_2,
            v_max: 0.2778,
            a_max: 0.3,
            w_jerk: 0.5,
            w_acc: 1.0,
        }
    }
}

/// Kinematic bicycle with first-order steering and acceleration lag, driving to a goal
/// pose among circular obstacles.
///
/// State `z = (x, y, xi, delta, v, a)`, control `u = (delta_in, a_in)`, parameters
/// `theta = (z_init[6], x_g, y_g, xi_g, ox_1, oy_1, ..., ox_n, oy_n)`.
#[derive(Debug, Clone, Default)]
pub struct Rover {
    /// The constants.
    pub params: RoverParams,
}

const X: usize = 0;
const Y: usize = 1;
const XI: usize = 2;
const DELTA: usize = 3;
const V: usize = 4;
const A: usize = 5;
/// Where the goal `(x_g, y_g, xi_g)` sits in theta.
const GOAL_X: usize = 6;
/// A closed loop has arrived within this distance of the goal, m.
pub const ARRIVAL_RADIUS: f64 = 0.05;

/// The exact penalty of the obstacle rows in the closed loop (cost per m^2 of
/// `r_dist^2 - d^2`): about three times the largest obstacle multiplier of the 7,196
/// converged solves of the rover's training dataset (3,463; the 99.9th percentile 705,
/// the median 3.3), so that softening them changes no feasible plan.
pub const OBSTACLE_WEIGHT: f64 = 1e4;

impl Rover {
    /// The rover with the given constants.
    pub fn new(params: RoverParams) -> Self {
        Self { params }
    }

    /// The SPEC rover with another clearance radius.
    pub fn with_r_dist(r_dist: f64) -> Self {
        Self::new(RoverParams { r_dist, ..RoverParams::default() })
    }

    fn dt(&self) -> f64 {
        self.params.final_time / (self.params.nodes - 1) as f64
    }
}

impl Ocp for Rover {
    fn name(&self) -> &'static str {
        "rover"
    }

    fn layout(&self) -> Layout {
        Layout { nx: 6, nu: 2, nodes: self.params.nodes }
    }

    fn final_time(&self) -> f64 {
        self.params.final_time
    }

    fn theta_names(&self) -> Vec<String> {
        let mut names: Vec<String> =
            ["x0", "y0", "xi0", "delta0", "v0", "a0", "x_g", "y_g", "xi_g"].iter().map(|s| s.to_string()).collect();
        for i in 1..=self.params.n_obstacles {
            names.push(format!("ox_{i}"));
            names.push(format!("oy_{i}"));
        }
        names
    }

    fn state_names(&self) -> &'static [&'static str] {
        &["x", "y", "xi", "delta", "v", "a"]
    }

    fn control_names(&self) -> &'static [&'static str] {
        &["delta_in", "a_in"]
    }

    fn dynamics<D: Scalar>(&self, z: &[D], u: &[D], _theta: &[f64], dz: &mut [D]) {
        let p = &self.params;
        let (sin_xi, cos_xi) = z[XI].sin_cos();
        dz[X] = z[V] * cos_xi;
        dz[Y] = z[V] * sin_xi;
        dz[XI] = z[V] * z[DELTA].tan() / p.wheelbase;
        dz[DELTA] = (u[0] - z[DELTA]) * p.k1;
        dz[V] = z[A];
        dz[A] = (u[1] - z[A]) * p.k2;
    }

    fn stage_cost<D: Scalar>(&self, s: &Stage<'_, D>, _theta: &[f64]) -> D {
        let p = &self.params;
        let acc = s.z[A] * s.z[A] * p.w_acc;
        match s.z_next.get(DELTA) {
            Some(&next) => {
                let rate = next - s.z[DELTA];
                acc + rate * rate * p.w_jerk
            }
            None => acc,
        }
    }

    fn blocks(&self) -> Vec<BlockSpec> {
        let n = self.params.nodes;
        let k = self.params.n_obstacles;
        vec![
            BlockSpec {
                name: "obstacles",
                rows: k,
                nodes: 1..n,
                lower: vec![f64::NEG_INFINITY; k],
                upper: vec![0.0; k],
            },
            BlockSpec { name: "goal", rows: 3, nodes: n - 1..n, lower: vec![0.0; 3], upper: vec![0.0; 3] },
        ]
    }

    fn constraint<D: Scalar>(&self, block: usize, s: &Stage<'_, D>, theta: &[f64], out: &mut [D]) {
        match block {
            0 => {
                let r2 = self.params.r_dist * self.params.r_dist;
                for (i, o) in out.iter_mut().enumerate() {
                    let dx = s.z[X] - theta[9 + 2 * i];
                    let dy = s.z[Y] - theta[10 + 2 * i];
                    *o = -(dx * dx + dy * dy) + r2;
                }
            }
            _ => {
                out[0] = s.z[X] - theta[6];
                out[1] = s.z[Y] - theta[7];
                out[2] = s.z[XI] - theta[8];
            }
        }
    }

    fn state_bounds(&self, _t: usize, lower: &mut [f64], upper: &mut [f64]) {
        let p = &self.params;
        lower.copy_from_slice(&[f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY, -p.delta_max, 0.0, -p.a_max]);
        upper.copy_from_slice(&[f64::INFINITY, f64::INFINITY, f64::INFINITY, p.delta_max, p.v_max, p.a_max]);
    }

    fn control_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        let p = &self.params;
        lower.copy_from_slice(&[-p.delta_max, -p.a_max]);
        upper.copy_from_slice(&[p.delta_max, p.a_max]);
    }

    /// SPEC section 2, in its draw order: x0, y0, xi0, delta0, v0, a0, goal distance,
    /// bearing offset, goal-heading offset, then (along, cross) per obstacle.
    fn sample_theta(&self, rng: &mut Sampler) -> Vec<f64> {
        let p = &self.params;
        let dt = self.dt();
        let x0 = rng.uniform(-1.0, 1.0);
        let y0 = rng.uniform(-1.0, 1.0);
        let xi0 = rng.uniform(-PI, PI);
        let delta0 = rng.uniform(-0.2, 0.2);
        let v0 = rng.uniform(0.0, p.v_max);
        // Keeps v_1 = v0 + dt a0 inside the speed bounds.
        let a0 = rng.uniform((-0.1_f64).max(-v0 / dt), 0.1_f64.min((p.v_max - v0) / dt));
        let d = rng.uniform(3.0, 6.0);
        let beta = xi0 + rng.uniform(-FRAC_PI_4, FRAC_PI_4);
        let xi_g = beta + rng.uniform(-FRAC_PI_8, FRAC_PI_8);
        let (sb, cb) = beta.sin_cos();
        let mut theta = vec![x0, y0, xi0, delta0, v0, a0, x0 + d * cb, y0 + d * sb, xi_g];
        for _ in 0..p.n_obstacles {
            let along = rng.uniform(0.15, 0.85) * d;
            let cross = rng.uniform(-0.3, 0.3);
            theta.push(x0 + along * cb - cross * sb);
            theta.push(y0 + along * sb + cross * cb);
        }
        theta
    }

    /// Node 0 at `z_init`; then x, y, xi linear in t to the goal, delta = a = 0,
    /// v = distance / T_f; controls zero.
    /// The start pose: origin at `(x0, y0)`, x axis along `xi0`, reflected so that the
    /// goal lies to the left (`y_g >= 0`: the problem is symmetric under reflection,
    /// with the steering angles, headings and their rows changing sign); obstacles by
    /// their along-track distance in that frame.
    fn frame(&self, theta: &[f64]) -> Frame {
        let mut f = Frame::new(theta[XI], [theta[X], theta[Y]]);
        if f.point_in([theta[6], theta[7]])[1] < 0.0 {
            f = f.mirrored();
        }
        let k = self.params.n_obstacles.min(crate::frame::MAX_ORDERED);
        let along = |i: usize| f.point_in([theta[9 + 2 * i], theta[10 + 2 * i]]);
        let mut order: Vec<usize> = (0..k).collect();
        order.sort_by(|&a, &b| along(a)[0].total_cmp(&along(b)[0]).then(along(a)[1].total_cmp(&along(b)[1])));
        f.with_order(&order)
    }

    fn move_theta(&self, f: &Frame, theta: &mut [f64], to_frame: bool) {
        f.move_point(theta, X, Y, to_frame);
        theta[XI] = f.angle_of(theta[XI], to_frame);
        theta[DELTA] = f.signed(theta[DELTA]);
        f.move_point(theta, 6, 7, to_frame);
        theta[8] = f.angle_of(theta[8], to_frame);
        let k = self.params.n_obstacles;
        for i in 0..k {
            f.move_point(theta, 9 + 2 * i, 10 + 2 * i, to_frame);
        }
        f.reorder(theta, 9, k, 2, to_frame);
    }

    fn move_point(&self, f: &Frame, p: PointMut<'_>, to_frame: bool) {
        let layout = self.layout();
        for t in 0..layout.nodes {
            let s = layout.state(t);
            f.move_point(p.w, s + X, s + Y, to_frame);
            p.w[s + XI] = f.angle_of(p.w[s + XI], to_frame);
            p.w[s + DELTA] = f.signed(p.w[s + DELTA]);
            f.rotate_pair(p.nu, s + X, s + Y, to_frame);
            p.nu[s + XI] = f.signed(p.nu[s + XI]);
            p.nu[s + DELTA] = f.signed(p.nu[s + DELTA]);
            if t + 1 < layout.nodes {
                // delta_in: its bounds are symmetric, so its multiplier flips with it.
                let c = layout.control(t);
                p.w[c] = f.signed(p.w[c]);
                p.nu[c] = f.signed(p.nu[c]);
            }
        }
        // Initial-state and dynamics rows: nx per node; position residuals rotate,
        // heading and steering residuals change sign under the reflection.
        let nx = layout.nx;
        for node in 0..layout.nodes {
            f.rotate_pair(p.lambda, node * nx + X, node * nx + Y, to_frame);
            p.lambda[node * nx + XI] = f.signed(p.lambda[node * nx + XI]);
            p.lambda[node * nx + DELTA] = f.signed(p.lambda[node * nx + DELTA]);
        }
        let k = self.params.n_obstacles;
        let obstacles = layout.nodes * nx;
        for t in 0..layout.nodes - 1 {
            f.reorder(p.lambda, obstacles + t * k, k, 1, to_frame);
        }
        let goal = obstacles + (layout.nodes - 1) * k;
        f.rotate_pair(p.lambda, goal, goal + 1, to_frame);
        p.lambda[goal + 2] = f.signed(p.lambda[goal + 2]);
    }

    fn mission(&self) -> Option<&dyn Mission> {
        Some(self)
    }

    /// The ground plane, the obstacles as discs of radius `r_dist`.
    fn plan_view(&self, theta: &[f64]) -> Option<PlanView> {
        let r = self.params.r_dist;
        let regions = (0..self.params.n_obstacles)
            .filter_map(|i| {
                Some(Region { center: [*theta.get(9 + 2 * i)?, *theta.get(10 + 2 * i)?], semi_axes: [r, r] })
            })
            .collect();
        Some(PlanView { x_label: "x (m)", y_label: "y (m)", equal_axes: true, point: |z| [z[X], z[Y]], regions })
    }

    fn cold_start(&self, theta: &[f64], w: &mut [f64]) {
        let layout = self.layout();
        let (x0, y0, xi0) = (theta[0], theta[1], theta[2]);
        let (xg, yg, xig) = (theta[6], theta[7], theta[8]);
        let v = (xg - x0).hypot(yg - y0) / self.params.final_time;
        w.fill(0.0);
        w[layout.states(0)].copy_from_slice(&theta[..6]);
        let last = (layout.nodes - 1) as f64;
        for t in 1..layout.nodes {
            let s = t as f64 / last;
            let z = &mut w[layout.states(t)];
            z[X] = x0 + s * (xg - x0);
            z[Y] = y0 + s * (yg - y0);
            z[XI] = xi0 + s * (xig - xi0);
            z[V] = v;
        }
    }
}

/// The rover's scenario events, in the order a cycle applies those due together.
const ROVER_EVENTS: [EventSpec; 3] = [
    EventSpec { name: "goal", about: "a new goal 3-6 m ahead" },
    EventSpec { name: "obstacle", about: "an obstacle appears on the plan, 0.3-1.2 m ahead" },
    EventSpec { name: "slip", about: "the wheels slip: a jump of 5-20 cm and up to 0.2 rad" },
];

/// The rover's one setting.
const ROVER_SETTINGS: [SettingSpec; 1] =
    [SettingSpec { name: "r_dist", default: 0.075, about: "obstacle clearance radius, m (>= 0)" }];

impl Problem for Rover {
    fn about() -> &'static str {
        "the paper's Lunar surface rover: to a goal around obstacles with smooth steering and little acceleration (SPEC section 2)"
    }

    fn settings() -> &'static [SettingSpec] {
        &ROVER_SETTINGS
    }

    fn build(settings: &ProblemSettings) -> Result<Self, String> {
        let r = settings.value("r_dist", ROVER_SETTINGS[0].default);
        if !(r.is_finite() && r >= 0.0) {
            return Err(format!("r_dist {r} is not a finite length >= 0 (m)"));
        }
        Ok(Self::with_r_dist(r))
    }
}

impl Mission for Rover {
    fn goal_distance(&self, theta: &[f64], z: &[f64]) -> f64 {
        (z[X] - theta[GOAL_X]).hypot(z[Y] - theta[GOAL_X + 1])
    }

    /// Within 5 cm of the goal position.
    fn arrived(&self, theta: &[f64], z: &[f64]) -> bool {
        self.goal_distance(theta, z) < ARRIVAL_RADIUS
    }

    /// Brake to a stop within one step, holding the steering angle.
    fn safe_control(&self, _theta: &[f64], z: &[f64], u: &mut [f64]) {
        u[0] = z[DELTA];
        u[1] = -z[V] / self.dt();
    }

    fn state_scale(&self) -> &[f64] {
        &[1.0, 1.0, 1.0, 0.1, 0.1, 0.05]
    }

    /// The obstacles: one that appears too close to steer around leaves the least
    /// penetration plan; the goal stays hard.
    fn soft_blocks(&self) -> Vec<SoftBlock> {
        vec![SoftBlock { block: "obstacles", weight: OBSTACLE_WEIGHT }]
    }

    fn events(&self) -> &'static [EventSpec] {
        &ROVER_EVENTS
    }

    /// Goal: a new goal pose drawn from the current pose as [`Ocp::sample_theta`] draws
    /// one from the start (3-6 m away, within 45 degrees of the heading). Obstacle: the
    /// obstacle farthest behind the rover moves onto the plan, 0.3-1.2 m ahead along it
    /// (the straight line to the goal without one), up to 5 cm off it, never within
    /// 0.25 m of the rover or the goal. Slip: the rover jumps 5-20 cm in any direction
    /// and turns by up to 0.2 rad.
    fn apply_event(&self, event: &str, rng: &mut Sampler, plan: &[f64], theta: &mut [f64], z: &mut [f64]) -> bool {
        match event {
            "goal" => {
                let d = rng.uniform(3.0, 6.0);
                let beta = z[XI] + rng.uniform(-FRAC_PI_4, FRAC_PI_4);
                let xi_g = beta + rng.uniform(-FRAC_PI_8, FRAC_PI_8);
                theta[GOAL_X] = z[X] + d * beta.cos();
                theta[GOAL_X + 1] = z[Y] + d * beta.sin();
                theta[GOAL_X + 2] = xi_g;
                true
            }
            "obstacle" => {
                let (ahead, cross) = (rng.uniform(0.3, 1.2), rng.uniform(-0.05, 0.05));
                let nx = self.layout().nx;
                let goal = [theta[GOAL_X], theta[GOAL_X + 1]];
                // The path: the plan's positions, or the straight line to the goal.
                let points: Vec<[f64; 2]> = if plan.len() >= 2 * nx {
                    plan.chunks_exact(nx).map(|s| [s[X], s[Y]]).collect()
                } else {
                    vec![[z[X], z[Y]], goal]
                };
                let Some((point, dir)) = along(&points, ahead) else { return false };
                let at = [point[0] - cross * dir[1], point[1] + cross * dir[0]];
                let clear = |p: [f64; 2]| (at[0] - p[0]).hypot(at[1] - p[1]) >= 0.25;
                if !clear([z[X], z[Y]]) || !clear(goal) {
                    return false;
                }
                if self.params.n_obstacles == 0 {
                    return false;
                }
                let (s, c) = z[XI].sin_cos();
                let behind = (0..self.params.n_obstacles)
                    .min_by(|&a, &b| {
                        let along = |i: usize| (theta[9 + 2 * i] - z[X]) * c + (theta[10 + 2 * i] - z[Y]) * s;
                        along(a).total_cmp(&along(b))
                    })
                    .unwrap_or(0);
                theta[9 + 2 * behind] = at[0];
                theta[10 + 2 * behind] = at[1];
                true
            }
            "slip" => {
                let (d, dir, turn) = (rng.uniform(0.05, 0.2), rng.uniform(-PI, PI), rng.uniform(-0.2, 0.2));
                z[X] += d * dir.cos();
                z[Y] += d * dir.sin();
                z[XI] += turn;
                true
            }
            _ => false,
        }
    }
}

/// The point at arc length `s` along the polyline `points` and the unit direction of its
/// segment (the last point if the line is shorter); `None` for a line of no length.
fn along(points: &[[f64; 2]], mut s: f64) -> Option<([f64; 2], [f64; 2])> {
    let mut last = None;
    for pair in points.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        if len < 1e-9 {
            continue;
        }
        let dir = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        if s <= len {
            return Some(([a[0] + s * dir[0], a[1] + s * dir[1]], dir));
        }
        s -= len;
        last = Some((b, dir));
    }
    last
}
