//! The rover with closed-loop facts of the test's choosing (`Mission::iterate_tolerance`,
//! `Mission::soft_blocks`), set as a user's problem would set them: shared by the tests
//! of those facts.

use toast_planner::{BlockSpec, ITERATE_TOLERANCE, Layout, Mission, Ocp, Rover, Sampler, Scalar, SoftBlock, Stage};

/// The rover's NLP with these closed-loop facts.
#[derive(Clone)]
pub struct RoverWith {
    pub rover: Rover,
    pub iterate_tolerance: f64,
    pub soft_blocks: Vec<SoftBlock>,
}

impl RoverWith {
    /// Another iterate tolerance, every block hard.
    #[allow(dead_code)]
    pub fn tolerance(iterate_tolerance: f64) -> Self {
        Self { rover: Rover::default(), iterate_tolerance, soft_blocks: Vec::new() }
    }

    /// Other soft blocks, the default tolerance.
    #[allow(dead_code)]
    pub fn soft(soft_blocks: Vec<SoftBlock>) -> Self {
        Self { rover: Rover::default(), iterate_tolerance: ITERATE_TOLERANCE, soft_blocks }
    }
}

impl Ocp for RoverWith {
    fn name(&self) -> &'static str {
        "rover-with"
    }
    fn layout(&self) -> Layout {
        self.rover.layout()
    }
    fn final_time(&self) -> f64 {
        self.rover.final_time()
    }
    fn theta_names(&self) -> Vec<String> {
        self.rover.theta_names()
    }
    fn state_names(&self) -> &'static [&'static str] {
        self.rover.state_names()
    }
    fn control_names(&self) -> &'static [&'static str] {
        self.rover.control_names()
    }
    fn dynamics<D: Scalar>(&self, z: &[D], u: &[D], theta: &[f64], dz: &mut [D]) {
        self.rover.dynamics(z, u, theta, dz)
    }
    fn stage_cost<D: Scalar>(&self, stage: &Stage<'_, D>, theta: &[f64]) -> D {
        self.rover.stage_cost(stage, theta)
    }
    fn blocks(&self) -> Vec<BlockSpec> {
        self.rover.blocks()
    }
    fn constraint<D: Scalar>(&self, block: usize, stage: &Stage<'_, D>, theta: &[f64], out: &mut [D]) {
        self.rover.constraint(block, stage, theta, out)
    }
    fn state_bounds(&self, t: usize, lower: &mut [f64], upper: &mut [f64]) {
        self.rover.state_bounds(t, lower, upper)
    }
    fn control_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.rover.control_bounds(lower, upper)
    }
    fn sample_theta(&self, rng: &mut Sampler) -> Vec<f64> {
        self.rover.sample_theta(rng)
    }
    fn cold_start(&self, theta: &[f64], w: &mut [f64]) {
        self.rover.cold_start(theta, w)
    }
    fn mission(&self) -> Option<&dyn Mission> {
        Some(self)
    }
}

impl Mission for RoverWith {
    fn goal_distance(&self, theta: &[f64], z: &[f64]) -> f64 {
        self.rover.goal_distance(theta, z)
    }
    fn iterate_tolerance(&self) -> f64 {
        self.iterate_tolerance
    }
    fn soft_blocks(&self) -> Vec<SoftBlock> {
        self.soft_blocks.clone()
    }
}
