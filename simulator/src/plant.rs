//! The problem-specific side of the plant: when a scenario is done, and the command
//! applied when no trajectory is at hand.

use toast_planner::{ProblemKind, Sampler};

/// The plant of one problem.
#[derive(Debug, Clone, Copy)]
pub struct Plant {
    /// Which problem.
    pub kind: ProblemKind,
    /// Standard deviation of the additive Gaussian noise on every state, per step, as a
    /// fraction of the state's typical scale (0: none).
    pub noise: f64,
}

/// Typical magnitude of each state, for noise.
fn scale(kind: ProblemKind) -> &'static [f64] {
    match kind {
        ProblemKind::Rover => &[1.0, 1.0, 1.0, 0.1, 0.1, 0.05],
        ProblemKind::Pdg => &[100.0, 100.0, 100.0, 10.0, 10.0, 10.0, 0.0],
    }
}

impl Plant {
    /// Distance to the goal (rover: metres to the goal position; pdg: metres to the
    /// landing site).
    pub fn distance(&self, theta: &[f64], z: &[f64]) -> f64 {
        match self.kind {
            ProblemKind::Rover => (z[0] - theta[6]).hypot(z[1] - theta[7]),
            ProblemKind::Pdg => (z[0] * z[0] + z[1] * z[1] + z[2] * z[2]).sqrt(),
        }
    }

    /// Whether the scenario is over: the rover within 5 cm of its goal; the lander within
    /// 1 m of the site at under 0.5 m/s.
    pub fn reached(&self, theta: &[f64], z: &[f64]) -> bool {
        match self.kind {
            ProblemKind::Rover => self.distance(theta, z) < 0.05,
            ProblemKind::Pdg => self.distance(theta, z) < 1.0 && (z[3] * z[3] + z[4] * z[4] + z[5] * z[5]).sqrt() < 0.5,
        }
    }

    /// The command when no plan is left: rover brakes to a stop holding its steering;
    /// lander holds its weight with vertical thrust (both clipped to the control bounds).
    pub fn safe_control(&self, z: &[f64], dt: f64, lower: &[f64], upper: &[f64], u: &mut [f64]) {
        match self.kind {
            ProblemKind::Rover => {
                u[0] = z[3];
                u[1] = -z[4] / dt;
            }
            ProblemKind::Pdg => {
                u[0] = 0.0;
                u[1] = 0.0;
                u[2] = z[6] * 3.72076;
            }
        }
        for ((u, lo), hi) in u.iter_mut().zip(lower).zip(upper) {
            *u = u.clamp(*lo, *hi);
        }
    }

    /// Adds the process noise to `z`.
    pub fn disturb(&self, rng: &mut Sampler, z: &mut [f64]) {
        if self.noise == 0.0 {
            return;
        }
        for (z, s) in z.iter_mut().zip(scale(self.kind)) {
            // Box-Muller from two uniforms.
            let (a, b) = (rng.uniform(f64::MIN_POSITIVE, 1.0), rng.uniform(0.0, 1.0));
            *z += self.noise * s * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
        }
    }
}
