//! Mars 3-DoF powered descent guidance of the paper (SPEC section 3).

use crate::frame::{Frame, PointMut};
use crate::{BlockSpec, EventSpec, Layout, Mission, Ocp, PlanView, Problem, ProblemSettings, Sampler, Scalar, Stage};
use std::f64::consts::PI;

/// Constants of the powered-descent problem; [`Default`] is the SPEC's (paper
/// Tables 2-3).
#[derive(Debug, Clone, PartialEq)]
pub struct PdgParams {
    /// Nodes `N` (21: `dt` = 1.5 s).
    pub nodes: usize,
    /// Final time `T_f` in s.
    pub final_time: f64,
    /// Mars gravity (pointing down `-z`), m/s^2.
    pub gravity: f64,
    /// Standard gravity for the specific impulse, m/s^2.
    pub g0: f64,
    /// Specific impulse, s.
    pub isp: f64,
    /// Dry mass, kg.
    pub dry_mass: f64,
    /// Thrust magnitude bounds, N.
    pub thrust_min: f64,
    /// Upper thrust magnitude bound (also the component bound), N.
    pub thrust_max: f64,
    /// Speed bound, m/s.
    pub v_max: f64,
    /// Cost scale `w_u`.
    pub w_u: f64,
}

impl Default for PdgParams {
    fn default() -> Self {
        Self {
            nodes: 21,
            final_time: 30.0,
            gravity: 3.72076,
            g0: 9.80665,
            isp: 225.0,
            dry_mass: 2200.0,
            thrust_min: 18e3,
            thrust_max: 48e3,
            v_max: 500.0,
            w_u: 1e6,
        }
    }
}

/// Point-mass lander with a throttleable engine, landing at the origin at rest.
///
/// State `z = (r_x, r_y, r_z, v_x, v_y, v_z, m)`, control `u = T = (T_x, T_y, T_z)`,
/// parameters `theta = z_init`.
#[derive(Debug, Clone, Default)]
pub struct Pdg {
    /// The constants.
    pub params: PdgParams,
}

/// Constant thrust of the straight-line cold start: the mean of the magnitude bounds.
const COLD_THRUST: f64 = 33e3;

/// How much fuel a lander may lack before [`Ocp::infeasibility`] calls it infeasible:
/// IPOPT's acceptable termination allows 0.01 of violation per dynamics row, 0.2 kg over
/// the 20 mass rows, so a smaller shortfall could still end as a success.
pub const FUEL_MARGIN_KG: f64 = 1.0;

impl Pdg {
    /// The lander with the given constants.
    pub fn new(params: PdgParams) -> Self {
        Self { params }
    }
}

impl Ocp for Pdg {
    fn name(&self) -> &'static str {
        "pdg"
    }

    fn layout(&self) -> Layout {
        Layout { nx: 7, nu: 3, nodes: self.params.nodes }
    }

    fn final_time(&self) -> f64 {
        self.params.final_time
    }

    fn theta_names(&self) -> Vec<String> {
        ["r_x0", "r_y0", "r_z0", "v_x0", "v_y0", "v_z0", "m0"].iter().map(|s| s.to_string()).collect()
    }

    fn state_names(&self) -> &'static [&'static str] {
        &["r_x", "r_y", "r_z", "v_x", "v_y", "v_z", "m"]
    }

    fn control_names(&self) -> &'static [&'static str] {
        &["T_x", "T_y", "T_z"]
    }

    fn dynamics<D: Scalar>(&self, z: &[D], u: &[D], _theta: &[f64], dz: &mut [D]) {
        let p = &self.params;
        let inv_m = z[6].recip();
        dz[0] = z[3];
        dz[1] = z[4];
        dz[2] = z[5];
        dz[3] = u[0] * inv_m;
        dz[4] = u[1] * inv_m;
        dz[5] = u[2] * inv_m - p.gravity;
        let thrust = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        dz[6] = -thrust / (p.isp * p.g0);
    }

    fn stage_cost<D: Scalar>(&self, s: &Stage<'_, D>, _theta: &[f64]) -> D {
        let u = s.u;
        if u.is_empty() {
            return D::from(0.0);
        }
        let dt = self.params.final_time / (self.params.nodes - 1) as f64;
        (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * (dt / self.params.w_u)
    }

    fn blocks(&self) -> Vec<BlockSpec> {
        let n = self.params.nodes;
        let ratio = self.params.thrust_min / self.params.thrust_max;
        vec![
            BlockSpec { name: "speed", rows: 1, nodes: 0..n, lower: vec![f64::NEG_INFINITY], upper: vec![1.0] },
            BlockSpec { name: "thrust", rows: 1, nodes: 0..n - 1, lower: vec![ratio * ratio], upper: vec![1.0] },
            BlockSpec { name: "landing", rows: 6, nodes: n - 1..n, lower: vec![0.0; 6], upper: vec![0.0; 6] },
        ]
    }

    fn constraint<D: Scalar>(&self, block: usize, s: &Stage<'_, D>, _theta: &[f64], out: &mut [D]) {
        let p = &self.params;
        match block {
            0 => {
                let v = &s.z[3..6];
                out[0] = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) / (p.v_max * p.v_max);
            }
            1 => {
                let u = s.u;
                out[0] = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) / (p.thrust_max * p.thrust_max);
            }
            _ => out.copy_from_slice(&s.z[..6]),
        }
    }

    /// Rotated about the vertical so that the lander starts in the x-z plane (r_y = 0,
    /// r_x >= 0), reflected so that its cross velocity is `v_y >= 0`. The component
    /// bounds of the thrust are not rotation invariant, but they are implied by
    /// `|T| <= thrust_max`, so the optimum is.
    fn frame(&self, theta: &[f64]) -> Frame {
        let f = Frame::new(theta[1].atan2(theta[0]), [0.0, 0.0]);
        if f.vector_in([theta[3], theta[4]])[1] < 0.0 { f.mirrored() } else { f }
    }

    fn move_theta(&self, f: &Frame, theta: &mut [f64], to_frame: bool) {
        f.rotate_pair(theta, 0, 1, to_frame);
        f.rotate_pair(theta, 3, 4, to_frame);
    }

    fn move_point(&self, f: &Frame, p: PointMut<'_>, to_frame: bool) {
        let layout = self.layout();
        for t in 0..layout.nodes {
            let s = layout.state(t);
            for x in [&mut *p.w, &mut *p.nu] {
                f.rotate_pair(x, s, s + 1, to_frame);
                f.rotate_pair(x, s + 3, s + 4, to_frame);
            }
            if t + 1 < layout.nodes {
                let c = layout.control(t);
                f.rotate_pair(p.w, c, c + 1, to_frame);
                f.rotate_pair(p.nu, c, c + 1, to_frame);
            }
        }
        let nx = layout.nx;
        for node in 0..layout.nodes {
            f.rotate_pair(p.lambda, node * nx, node * nx + 1, to_frame);
            f.rotate_pair(p.lambda, node * nx + 3, node * nx + 4, to_frame);
        }
        // Speed and thrust rows are norms; the landing rows are r then v.
        let landing = layout.nodes * nx + layout.nodes + (layout.nodes - 1);
        f.rotate_pair(p.lambda, landing, landing + 1, to_frame);
        f.rotate_pair(p.lambda, landing + 3, landing + 4, to_frame);
    }

    fn state_bounds(&self, t: usize, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(f64::NEG_INFINITY);
        upper.fill(f64::INFINITY);
        // Altitude at the inner nodes only: at the last node r_z = 0 is a row already.
        if t + 1 < self.params.nodes {
            lower[2] = 0.0;
        }
        lower[6] = self.params.dry_mass;
    }

    fn control_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.fill(-self.params.thrust_max);
        upper.fill(self.params.thrust_max);
    }

    /// Uniform over the SPEC's ranges, in the order of theta.
    fn sample_theta(&self, rng: &mut Sampler) -> Vec<f64> {
        vec![
            rng.uniform(-2500.0, 2500.0),
            rng.uniform(-2500.0, 2500.0),
            rng.uniform(500.0, 2000.0),
            rng.uniform(-80.0, 80.0),
            rng.uniform(-80.0, 80.0),
            rng.uniform(-100.0, 0.0),
            rng.uniform(2200.0, 6600.0),
        ]
    }

    /// The fuel: every interval burns at least the minimum thrust, so the lander needs
    /// `T_f T_min / (Isp g0)` (245 kg) above its dry mass. Reported when it lacks more
    /// than [`FUEL_MARGIN_KG`].
    fn infeasibility(&self, theta: &[f64]) -> Option<String> {
        let p = &self.params;
        let needed = p.final_time * p.thrust_min / (p.isp * p.g0);
        let propellant = theta.get(6)? - p.dry_mass;
        (propellant < needed - FUEL_MARGIN_KG).then(|| {
            format!("{propellant:.1} kg of propellant, the minimum thrust over {} s burns {needed:.1}", p.final_time)
        })
    }

    fn retimed_plans(&self) -> bool {
        true
    }

    fn kkt_static_regularization(&self) -> f64 {
        1e-8
    }

    fn mission(&self) -> Option<&dyn Mission> {
        Some(self)
    }

    /// Altitude against the horizontal distance to the site (the paper's Fig. 8).
    fn plan_view(&self, _theta: &[f64]) -> Option<PlanView> {
        Some(PlanView {
            x_label: "horizontal distance to the site (m)",
            y_label: "altitude (m)",
            equal_axes: false,
            point: |z| [z[0].hypot(z[1]), z[2]],
            regions: Vec::new(),
        })
    }

    /// Positions and velocities linear from `z_init` to zero, thrust `(0, 0, 33 kN)`,
    /// mass propagated with that thrust.
    fn cold_start(&self, theta: &[f64], w: &mut [f64]) {
        let p = &self.params;
        let layout = self.layout();
        let dt = p.final_time / (p.nodes - 1) as f64;
        let last = (p.nodes - 1) as f64;
        let mut m = theta[6];
        for t in 0..p.nodes {
            let s = 1.0 - t as f64 / last;
            let z = &mut w[layout.states(t)];
            for i in 0..6 {
                z[i] = s * theta[i];
            }
            z[6] = m;
            if t + 1 < p.nodes {
                w[layout.controls(t)].copy_from_slice(&[0.0, 0.0, COLD_THRUST]);
                m -= dt * COLD_THRUST / (p.isp * p.g0);
            }
        }
    }
}

/// The lander's scenario events, in the order a cycle applies those due together.
const PDG_EVENTS: [EventSpec; 2] = [
    EventSpec { name: "divert", about: "the landing site moves 100-300 m" },
    EventSpec { name: "kick", about: "the velocity jumps 2-8 m/s" },
];

impl Problem for Pdg {
    fn about() -> &'static str {
        "the paper's Mars powered descent guidance, 3-DoF: a soft landing on the least thrust energy (SPEC section 3)"
    }

    fn build(_: &ProblemSettings) -> Result<Self, String> {
        Ok(Self::default())
    }
}

impl Mission for Pdg {
    fn goal_distance(&self, _theta: &[f64], z: &[f64]) -> f64 {
        (z[0] * z[0] + z[1] * z[1] + z[2] * z[2]).sqrt()
    }

    /// Within 1 m of the site at under 0.5 m/s.
    fn arrived(&self, theta: &[f64], z: &[f64]) -> bool {
        self.goal_distance(theta, z) < 1.0 && (z[3] * z[3] + z[4] * z[4] + z[5] * z[5]).sqrt() < 0.5
    }

    /// Vertical thrust that holds the lander's weight.
    fn safe_control(&self, _theta: &[f64], z: &[f64], u: &mut [f64]) {
        u[0] = 0.0;
        u[1] = 0.0;
        u[2] = z[6] * self.params.gravity;
    }

    fn state_scale(&self) -> &[f64] {
        &[100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 0.0]
    }

    fn events(&self) -> &'static [EventSpec] {
        &PDG_EVENTS
    }

    /// Divert: the landing site moves 100-300 m in any horizontal direction (so the
    /// lander's position relative to it moves the other way). Kick: the velocity jumps
    /// by 2-8 m/s in any direction.
    fn apply_event(&self, event: &str, rng: &mut Sampler, _plan: &[f64], _theta: &mut [f64], z: &mut [f64]) -> bool {
        match event {
            "divert" => {
                let (d, dir) = (rng.uniform(100.0, 300.0), rng.uniform(-PI, PI));
                z[0] -= d * dir.cos();
                z[1] -= d * dir.sin();
                true
            }
            "kick" => {
                let (d, dir, up) = (rng.uniform(2.0, 8.0), rng.uniform(-PI, PI), rng.uniform(-1.0, 1.0));
                let flat = (1.0 - up * up).sqrt();
                z[3] += d * flat * dir.cos();
                z[4] += d * flat * dir.sin();
                z[5] += d * up;
                true
            }
            _ => false,
        }
    }
}
