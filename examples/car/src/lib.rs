//! A car that drives to the origin around one obstacle: the problem of the template,
//! defined outside toast-rt and served by its commands (docs/your-problem.md).

use toast_planner::{
    BlockSpec, Layout, Mission, Ocp, PlanView, Problem, ProblemSettings, Region, Sampler, Scalar, SettingSpec, Stage,
};

/// The problems this crate's binaries serve.
pub type Problems = toast_planner::problems![Car];

/// State `(x, y, heading, speed)`, control `(acceleration, turn rate)`, parameters
/// `theta = (x0, y0, heading0, speed0, ox, oy)`: the start and the obstacle's centre.
#[derive(Debug, Clone)]
pub struct Car {
    /// The obstacle's radius, m (its one setting).
    pub radius: f64,
}

const NODES: usize = 31;
const HORIZON: f64 = 10.0;

impl Ocp for Car {
    fn name(&self) -> &'static str {
        "car"
    }
    fn layout(&self) -> Layout {
        Layout { nx: 4, nu: 2, nodes: NODES }
    }
    fn final_time(&self) -> f64 {
        HORIZON
    }
    fn theta_names(&self) -> Vec<String> {
        ["x0", "y0", "heading0", "speed0", "ox", "oy"].map(String::from).to_vec()
    }
    fn state_names(&self) -> &'static [&'static str] {
        &["x", "y", "heading", "speed"]
    }
    fn control_names(&self) -> &'static [&'static str] {
        &["acceleration", "turn"]
    }
    fn dynamics<D: Scalar>(&self, z: &[D], u: &[D], _theta: &[f64], dz: &mut [D]) {
        let (s, c) = z[2].sin_cos();
        dz[0] = z[3] * c;
        dz[1] = z[3] * s;
        dz[2] = u[1];
        dz[3] = u[0];
    }
    /// Effort: squared acceleration and turn rate.
    fn stage_cost<D: Scalar>(&self, s: &Stage<'_, D>, _theta: &[f64]) -> D {
        match s.u {
            [a, w] => *a * *a + *w * *w,
            _ => D::from(0.0),
        }
    }
    /// Clear of the obstacle at every node after the start; at the origin, at rest, at the end.
    fn blocks(&self) -> Vec<BlockSpec> {
        let inf = f64::NEG_INFINITY;
        vec![
            BlockSpec { name: "obstacle", rows: 1, nodes: 1..NODES, lower: vec![inf], upper: vec![0.0] },
            BlockSpec { name: "goal", rows: 3, nodes: NODES - 1..NODES, lower: vec![0.0; 3], upper: vec![0.0; 3] },
        ]
    }
    fn constraint<D: Scalar>(&self, block: usize, s: &Stage<'_, D>, theta: &[f64], out: &mut [D]) {
        if block == 0 {
            let (dx, dy) = (s.z[0] - theta[4], s.z[1] - theta[5]);
            out[0] = -(dx * dx + dy * dy) + self.radius * self.radius;
        } else {
            out.copy_from_slice(&[s.z[0], s.z[1], s.z[3]]);
        }
    }
    fn control_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        lower.copy_from_slice(&[-1.0, -1.0]);
        upper.copy_from_slice(&[1.0, 1.0]);
    }
    /// A start 4-6 m from the origin, roughly facing it, at rest; the obstacle near the
    /// straight line between them.
    fn sample_theta(&self, rng: &mut Sampler) -> Vec<f64> {
        let (d, bearing) = (rng.uniform(4.0, 6.0), rng.uniform(-std::f64::consts::PI, std::f64::consts::PI));
        let (x0, y0) = (d * bearing.cos(), d * bearing.sin());
        let heading = (-y0).atan2(-x0) + rng.uniform(-0.5, 0.5);
        let (along, cross) = (rng.uniform(0.3, 0.7), rng.uniform(-0.3, 0.3));
        let (ox, oy) = (x0 * (1.0 - along) - cross * bearing.sin(), y0 * (1.0 - along) + cross * bearing.cos());
        vec![x0, y0, heading, 0.0, ox, oy]
    }
    /// The start, then the straight line to the origin at constant speed; controls zero.
    fn cold_start(&self, theta: &[f64], w: &mut [f64]) {
        let l = self.layout();
        w.fill(0.0);
        w[l.states(0)].copy_from_slice(&theta[..4]);
        for t in 1..NODES {
            let s = 1.0 - t as f64 / (NODES - 1) as f64;
            let speed = theta[0].hypot(theta[1]) / HORIZON;
            w[l.states(t)].copy_from_slice(&[s * theta[0], s * theta[1], theta[2], speed]);
        }
    }
    fn plan_view(&self, theta: &[f64]) -> Option<PlanView> {
        Some(PlanView {
            x_label: "x (m)",
            y_label: "y (m)",
            equal_axes: true,
            point: |z| [z[0], z[1]],
            regions: vec![Region { center: [theta[4], theta[5]], semi_axes: [self.radius, self.radius] }],
        })
    }
    fn mission(&self) -> Option<&dyn Mission> {
        Some(self)
    }
}

impl Mission for Car {
    fn goal_distance(&self, _theta: &[f64], z: &[f64]) -> f64 {
        z[0].hypot(z[1])
    }
    fn arrived(&self, _theta: &[f64], z: &[f64]) -> bool {
        z[0].hypot(z[1]) < 0.1 && z[3].abs() < 0.1
    }
}

const SETTINGS: [SettingSpec; 1] = [SettingSpec { name: "radius", default: 0.5, about: "obstacle radius, m (> 0)" }];

impl Problem for Car {
    fn about() -> &'static str {
        "the template's car: to the origin around one obstacle (docs/your-problem.md)"
    }
    fn settings() -> &'static [SettingSpec] {
        &SETTINGS
    }
    fn build(settings: &ProblemSettings) -> Result<Self, String> {
        let radius = settings.value("radius", SETTINGS[0].default);
        if radius > 0.0 { Ok(Self { radius }) } else { Err(format!("radius {radius} is not positive")) }
    }
}
