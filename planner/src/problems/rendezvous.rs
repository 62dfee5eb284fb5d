//! Spacecraft rendezvous and proximity operations in the Hill frame (SPEC section 9):
//! a servicer on a passively safe relative orbit around a space station transfers, in
//! one orbit, to a hold point on the docking axis, outside a keep-out ellipsoid and
//! inside an approach cone for its final approach, on the least fuel. The scenario of
//! the ART benchmark (Guffanti et al., IEEE Aerospace 2024: the ISS orbit, the station's
//! keep-out ellipsoid, the docking axis and cone, the initial relative orbits), with
//! continuous thrust and the Clohessy-Wiltshire dynamics.
//!
//! Units: lengths in m; time in radians of the target's orbit (`t n`, so one orbit is
//! `2 pi`); velocities in m/rad, accelerations in m/rad^2 (multiply by `n`, `n^2` for SI).

use crate::{
    BlockSpec, EventSpec, Layout, Mission, Ocp, PlanView, Problem, ProblemSettings, Region, Sampler, Scalar,
    SettingSpec, Stage,
};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Earth's gravitational parameter, m^3/s^2 (ART's `mu_E`).
const MU_EARTH: f64 = 3.986_004_415e14;
/// Earth's radius, m (ART's `R_E`).
const R_EARTH: f64 = 6.378_136_3e6;
/// The station's altitude, m (ART's ISS reference orbit: `a = R_E + 416 km`).
const ALTITUDE: f64 = 416e3;

/// Constants of the rendezvous problem; [`Default`] is the SPEC's.
#[derive(Debug, Clone, PartialEq)]
pub struct RendezvousParams {
    /// Nodes `N` (101: 100 intervals over one orbit, ART's 100 time samples).
    pub nodes: usize,
    /// Nodes at the end of the horizon that fly the approach cone instead of keeping out
    /// of the ellipsoid (the last of them is the hold point itself).
    pub cone_nodes: usize,
    /// Semi-axes of the keep-out ellipsoid (radial, along-track, cross-track), m: the
    /// station's height, length and width plus margins (ART: 45 + 15, 74 + 20, 108 + 15).
    pub keep_out: [f64; 3],
    /// The docking port on the along-track axis, m (ART: the station's length, 74 m).
    pub port: f64,
    /// Half-angle of the approach cone about the docking axis (+along-track), rad.
    pub cone_angle: f64,
    /// Thrust acceleration bound per axis, m/s^2.
    pub u_max_si: f64,
    /// Smoothing of the fuel cost's norm, as a share of the thrust bound.
    pub smoothing: f64,
}

impl Default for RendezvousParams {
    fn default() -> Self {
        Self {
            nodes: 101,
            cone_nodes: 10,
            keep_out: [60.0, 94.0, 123.0],
            port: 74.0,
            cone_angle: 30f64.to_radians(),
            u_max_si: 1e-4,
            smoothing: 1e-2,
        }
    }
}

/// Rendezvous with a space station in its Hill frame (Clohessy-Wiltshire).
///
/// State `z = (x, y, z, vx, vy, vz)` (radial, along-track, cross-track position and
/// velocity), control `u = (ux, uy, uz)` (thrust acceleration), parameters
/// `theta = (z_init[6], d_hold, eta)`: the hold point's distance beyond the docking port
/// along the docking axis, and the thrusters' efficiency (1: nominal).
#[derive(Debug, Clone, Default)]
pub struct Rendezvous {
    /// The constants.
    pub params: RendezvousParams,
}

/// Where `d_hold` and `eta` sit in theta.
const D_HOLD: usize = 6;
const ETA: usize = 7;
/// The sampled ranges of `d_hold` (m) and `eta`.
const HOLD_RANGE: (f64, f64) = (20.0, 40.0);
const ETA_RANGE: (f64, f64) = (0.5, 1.0);

impl Rendezvous {
    /// The problem with the given constants.
    pub fn new(params: RendezvousParams) -> Self {
        Self { params }
    }

    /// The target's mean motion, rad/s: `sqrt(mu / a^3)`.
    pub fn mean_motion() -> f64 {
        let a = R_EARTH + ALTITUDE;
        (MU_EARTH / (a * a * a)).sqrt()
    }

    /// The thrust bound in problem units (m/rad^2).
    pub fn u_max(&self) -> f64 {
        let n = Self::mean_motion();
        self.params.u_max_si / (n * n)
    }

    fn dt(&self) -> f64 {
        TAU / (self.params.nodes - 1) as f64
    }

    /// The hold point of instance `theta`: on the docking axis, `d_hold` beyond the port.
    fn hold(&self, theta: &[f64]) -> [f64; 3] {
        [0.0, self.params.port + theta[D_HOLD], 0.0]
    }

    /// The last node that keeps out of the ellipsoid (the cone's nodes follow it).
    fn last_keep_out_node(&self) -> usize {
        self.params.nodes - 1 - self.params.cone_nodes
    }
}

impl Ocp for Rendezvous {
    fn name(&self) -> &'static str {
        "rendezvous"
    }

    fn layout(&self) -> Layout {
        Layout { nx: 6, nu: 3, nodes: self.params.nodes }
    }

    fn final_time(&self) -> f64 {
        TAU
    }

    fn theta_names(&self) -> Vec<String> {
        ["x0", "y0", "z0", "vx0", "vy0", "vz0", "d_hold", "eta"].iter().map(|s| s.to_string()).collect()
    }

    fn state_names(&self) -> &'static [&'static str] {
        &["x", "y", "z", "vx", "vy", "vz"]
    }

    fn control_names(&self) -> &'static [&'static str] {
        &["ux", "uy", "uz"]
    }

    /// Clohessy-Wiltshire in orbit time: `x'' = 3x + 2y' + eta ux`, `y'' = -2x' + eta uy`,
    /// `z'' = -z + eta uz`.
    fn dynamics<D: Scalar>(&self, z: &[D], u: &[D], theta: &[f64], dz: &mut [D]) {
        let eta = theta[ETA];
        dz[0] = z[3];
        dz[1] = z[4];
        dz[2] = z[5];
        dz[3] = z[0] * 3.0 + z[4] * 2.0 + u[0] * eta;
        dz[4] = z[3] * -2.0 + u[1] * eta;
        dz[5] = -z[2] + u[2] * eta;
    }

    /// Fuel: `dt (sqrt(|u_t|^2 + eps^2) - eps)`, the commanded velocity change of the
    /// interval with its norm smoothed at zero (`eps` a hundredth of the thrust bound).
    fn stage_cost<D: Scalar>(&self, s: &Stage<'_, D>, _theta: &[f64]) -> D {
        let u = s.u;
        if u.is_empty() {
            return D::from(0.0);
        }
        let eps = self.params.smoothing * self.u_max();
        let norm = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2] + eps * eps).sqrt();
        (norm - eps) * self.dt()
    }

    fn blocks(&self) -> Vec<BlockSpec> {
        let n = self.params.nodes;
        let k = self.last_keep_out_node();
        vec![
            BlockSpec { name: "keep-out", rows: 1, nodes: 1..k + 1, lower: vec![f64::NEG_INFINITY], upper: vec![0.0] },
            BlockSpec {
                name: "cone",
                rows: 2,
                nodes: k + 1..n - 1,
                lower: vec![f64::NEG_INFINITY; 2],
                upper: vec![0.0; 2],
            },
            BlockSpec { name: "hold", rows: 6, nodes: n - 1..n, lower: vec![0.0; 6], upper: vec![0.0; 6] },
        ]
    }

    fn constraint<D: Scalar>(&self, block: usize, s: &Stage<'_, D>, theta: &[f64], out: &mut [D]) {
        let p = &self.params;
        let z = s.z;
        match block {
            // Outside the ellipsoid: 1 - sum (p_i / a_i)^2 <= 0.
            0 => {
                let [a, b, c] = p.keep_out;
                out[0] = -((z[0] / a).powi(2) + (z[1] / b).powi(2) + (z[2] / c).powi(2)) + 1.0;
            }
            // Inside the cone about +y with its apex at the port: cos^2 |d|^2 <= d_y^2,
            // on its forward side d_y >= 0.
            1 => {
                let along = z[1] - p.port;
                let c2 = p.cone_angle.cos().powi(2);
                out[0] = (z[0] * z[0] + along * along + z[2] * z[2]) * c2 - along * along;
                out[1] = -along;
            }
            // At the hold point, at rest.
            _ => {
                let hold = self.hold(theta);
                for i in 0..3 {
                    out[i] = z[i] - hold[i];
                    out[3 + i] = z[3 + i];
                }
            }
        }
    }

    fn control_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        let u = self.u_max();
        lower.fill(-u);
        upper.fill(u);
    }

    /// ART's passively safe relative orbits about the station, as relative orbital
    /// elements: `da ~ U(-5, 5)`, `dlambda ~ U(-100, 100)`, `de ~ U(65, 90)` and
    /// `di ~ U(128, 153)` m, their phases `pi/2 + U(-5, 5) deg`, at an argument of
    /// latitude `u0 ~ U(0, 2 pi)`, mapped to the Hill frame; then `d_hold ~ U(20, 40)` m
    /// and `eta ~ U(0.5, 1)`. Draw order: da, dlambda, de, phase_e, di, phase_i, u0,
    /// d_hold, eta.
    fn sample_theta(&self, rng: &mut Sampler) -> Vec<f64> {
        let five = 5f64.to_radians();
        let da = rng.uniform(-5.0, 5.0);
        let dl = rng.uniform(-100.0, 100.0);
        let de = rng.uniform(65.0, 90.0);
        let phase_e = FRAC_PI_2 + rng.uniform(-five, five);
        let di = rng.uniform(128.0, 153.0);
        let phase_i = FRAC_PI_2 + rng.uniform(-five, five);
        let u0 = rng.uniform(0.0, TAU);
        let (ex, ey) = (de * phase_e.cos(), de * phase_e.sin());
        let (ix, iy) = (di * phase_i.cos(), di * phase_i.sin());
        let (s, c) = u0.sin_cos();
        let mut theta = vec![
            da - ex * c - ey * s,
            dl + 2.0 * ex * s - 2.0 * ey * c,
            ix * s - iy * c,
            ex * s - ey * c,
            -1.5 * da + 2.0 * ex * c + 2.0 * ey * s,
            ix * c + iy * s,
        ];
        theta.push(rng.uniform(HOLD_RANGE.0, HOLD_RANGE.1));
        theta.push(rng.uniform(ETA_RANGE.0, ETA_RANGE.1));
        theta
    }

    /// Coasting: the thrusters off, the states the natural relative motion from
    /// `z_init` (a passively safe orbit, outside the ellipsoid but not at the hold point).
    fn cold_start(&self, theta: &[f64], w: &mut [f64]) {
        let layout = self.layout();
        w.fill(0.0);
        w[layout.states(0)].copy_from_slice(&theta[..6]);
        let (zero, mut dz) = ([0.0; 3], [0.0; 6]);
        for t in 0..layout.nodes - 1 {
            let z: Vec<f64> = w[layout.states(t)].to_vec();
            self.dynamics(&z, &zero, theta, &mut dz);
            for (i, next) in w[layout.states(t + 1)].iter_mut().enumerate() {
                *next = z[i] + self.dt() * dz[i];
            }
        }
    }

    fn mission(&self) -> Option<&dyn Mission> {
        Some(self)
    }

    /// The orbit plane as the field draws it: along-track (V-bar) across, radial (R-bar)
    /// up, the keep-out ellipse in it.
    fn plan_view(&self, _theta: &[f64]) -> Option<PlanView> {
        let [a, b, _] = self.params.keep_out;
        Some(PlanView {
            x_label: "along-track y (m)",
            y_label: "radial x (m)",
            equal_axes: true,
            point: |z| [z[1], z[0]],
            regions: vec![Region { center: [0.0, 0.0], semi_axes: [b, a] }],
        })
    }
}

/// The rendezvous problem's one setting.
const SETTINGS: [SettingSpec; 1] =
    [SettingSpec { name: "u_max", default: 1e-4, about: "thrust acceleration bound per axis, m/s^2 (> 0)" }];

impl Problem for Rendezvous {
    fn about() -> &'static str {
        "spacecraft rendezvous in the Hill frame: to a hold point on the docking axis in one orbit, on least fuel (SPEC section 9)"
    }

    fn settings() -> &'static [SettingSpec] {
        &SETTINGS
    }

    fn build(settings: &ProblemSettings) -> Result<Self, String> {
        let u = settings.value("u_max", SETTINGS[0].default);
        if !(u.is_finite() && u > 0.0) {
            return Err(format!("u_max {u} is not a positive acceleration (m/s^2)"));
        }
        Ok(Self::new(RendezvousParams { u_max_si: u, ..RendezvousParams::default() }))
    }
}

/// The rendezvous's scenario events, in the order a cycle applies those due together.
const EVENTS: [EventSpec; 3] = [
    EventSpec { name: "hold", about: "a new hold point on the docking axis, 20-40 m beyond the port" },
    EventSpec { name: "thruster", about: "the thrusters lose 10-40% of their efficiency (not below 0.5)" },
    EventSpec { name: "nav", about: "a navigation update moves the estimate 1-5 m and 0.5-2 m/rad" },
];

impl Mission for Rendezvous {
    /// Metres to the hold point.
    fn goal_distance(&self, theta: &[f64], z: &[f64]) -> f64 {
        let h = self.hold(theta);
        ((z[0] - h[0]).powi(2) + (z[1] - h[1]).powi(2) + (z[2] - h[2]).powi(2)).sqrt()
    }

    /// Within a metre of the hold point, under 0.5 m/rad (about 0.6 mm/s).
    fn arrived(&self, theta: &[f64], z: &[f64]) -> bool {
        self.goal_distance(theta, z) < 1.0 && (z[3] * z[3] + z[4] * z[4] + z[5] * z[5]).sqrt() < 0.5
    }

    /// A metre of position and half a metre per radian of velocity: navigation errors.
    fn state_scale(&self) -> &[f64] {
        &[1.0, 1.0, 1.0, 0.5, 0.5, 0.5]
    }

    fn events(&self) -> &'static [EventSpec] {
        &EVENTS
    }

    fn apply_event(&self, event: &str, rng: &mut Sampler, _plan: &[f64], theta: &mut [f64], z: &mut [f64]) -> bool {
        match event {
            "hold" => {
                theta[D_HOLD] = rng.uniform(HOLD_RANGE.0, HOLD_RANGE.1);
                true
            }
            "thruster" => {
                theta[ETA] = (theta[ETA] * rng.uniform(0.6, 0.9)).max(ETA_RANGE.0);
                true
            }
            "nav" => {
                let (d, v) = (rng.uniform(1.0, 5.0), rng.uniform(0.5, 2.0));
                let (a, b) = (rng.uniform(-PI, PI), rng.uniform(-1.0, 1.0));
                let (c, e) = (rng.uniform(-PI, PI), rng.uniform(-1.0, 1.0));
                let unit = |az: f64, up: f64| {
                    let flat = (1.0 - up * up).sqrt();
                    [flat * az.cos(), flat * az.sin(), up]
                };
                let (p, q) = (unit(a, b), unit(c, e));
                for i in 0..3 {
                    z[i] += d * p[i];
                    z[3 + i] += v * q[i];
                }
                true
            }
            _ => false,
        }
    }
}
