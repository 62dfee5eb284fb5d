//! The predictor process's policy, without IPC: what warm start answers each problem
//! (a trained network's prediction, or a baseline), and what it remembers of the
//! solver's trajectories. The `serve` command only carries the messages.

use crate::infer::Predictor;
use toast_planner::{Nlp, Ocp, SolveStatus, ThetaError};
use toast_shared::msg::{Dims, Malformed};
use toast_shared::{ProblemMsg, TrajectoryMsg, WarmSource, WarmStartMsg, write_name};

/// What produces the warm starts.
pub enum Source<P: Ocp> {
    /// A trained network, its rollout and its conditioning.
    Network(Box<Predictor<P>>),
    /// The problem's SPEC cold start (what the solver would use anyway): the baseline
    /// that costs the whole pipeline but saves nothing.
    Cold,
    /// The previous cycle's converged trajectory shifted by one node (classic MPC warm
    /// starting); the cold start where there is none.
    Shift,
}

/// The last converged trajectory, for the shift baseline (buffers allocated once).
struct LastPlan {
    seq: Option<u64>,
    w: Vec<f64>,
    lambda: Vec<f64>,
    nu: Vec<f64>,
}

/// Why a problem got no warm start.
#[derive(Debug, thiserror::Error)]
pub enum Refusal {
    /// The message does not fit the problem.
    #[error(transparent)]
    Malformed(#[from] Malformed),
    /// The parameters are refused by the problem.
    #[error(transparent)]
    Theta(#[from] ThetaError),
}

/// The predictor process's algorithm: one warm start per problem, from its [`Source`].
pub struct WarmStarter<P: Ocp> {
    source: Source<P>,
    nlp: Nlp<P>,
    dims: Dims,
    name: String,
    last: LastPlan,
}

impl<P: Ocp + Clone> WarmStarter<P> {
    /// The warm starter of `problem` from `source`, sending `name` with every warm start.
    pub fn new(problem: P, source: Source<P>, name: &str) -> Result<Self, String> {
        let nlp = Nlp::new(problem).map_err(|e| e.to_string())?;
        let dims = Dims::new(nlp.problem().name(), nlp.n_theta(), nlp.n_w(), nlp.n_g())
            .ok_or_else(|| format!("{} has no wire code", nlp.problem().name()))?;
        let last = LastPlan { seq: None, w: vec![0.0; dims.n_w], lambda: vec![0.0; dims.n_g], nu: vec![0.0; dims.n_w] };
        Ok(Self { source, nlp, dims, name: name.to_string(), last })
    }
}

impl<P: Ocp> WarmStarter<P> {
    /// The message sizes of this problem.
    pub fn dims(&self) -> &Dims {
        &self.dims
    }

    /// The problem.
    pub fn problem(&self) -> &P {
        self.nlp.problem()
    }

    /// The name sent with every warm start.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether this source reads the solver's trajectories.
    pub fn wants_trajectories(&self) -> bool {
        matches!(self.source, Source::Shift)
    }

    /// Takes note of a trajectory the solver sent: a well-formed, converged one becomes
    /// the plan the next cycle's shift starts from; anything else is ignored, so a
    /// failed or cut-short solve never seeds a warm start.
    pub fn observe(&mut self, t: &TrajectoryMsg) {
        if t.check(&self.dims).is_err() || !SolveStatus::code_is_success(t.status) {
            return;
        }
        let n = self.dims;
        self.last.w.copy_from_slice(&t.w[..n.n_w]);
        self.last.lambda.copy_from_slice(&t.lambda[..n.n_g]);
        self.last.nu.copy_from_slice(&t.nu[..n.n_w]);
        self.last.seq = Some(t.seq);
    }

    /// Writes the warm start of problem `p` into `m`: everything but the process's clock
    /// readings (`received_ns`, `sent_ns`, `compute_ns`). Returns its source.
    pub fn answer(&mut self, p: &ProblemMsg, m: &mut WarmStartMsg) -> Result<WarmSource, Refusal> {
        p.check(&self.dims)?;
        let n = self.dims;
        m.seq = p.seq;
        m.problem_sent_ns = p.sent_ns;
        m.problem = n.problem;
        m.n_theta = p.n_theta;
        (m.n_w, m.n_g) = (n.n_w as u32, n.n_g as u32);
        m.theta = p.theta;
        write_name(&mut m.predictor, &self.name);
        let theta = &p.theta[..n.n_theta];
        let (w, lambda, nu) = (&mut m.w[..n.n_w], &mut m.lambda[..n.n_g], &mut m.nu[..n.n_w]);
        // The shift needs the plan of the cycle just before, in the same scenario.
        let fresh = p.mpc_step > 0 && self.last.seq.is_some_and(|s| s + 1 == p.seq);
        let source = match &mut self.source {
            Source::Network(pred) => {
                pred.predict(theta)?;
                w.copy_from_slice(&pred.w);
                lambda.copy_from_slice(&pred.lambda);
                nu.copy_from_slice(&pred.nu);
                WarmSource::Network
            }
            Source::Shift if fresh => {
                self.nlp.shift(&self.last.w, &self.last.lambda, &self.last.nu, w, lambda, nu);
                WarmSource::Shift
            }
            Source::Shift | Source::Cold => {
                self.nlp.set_theta(theta)?;
                self.nlp.cold_start(w);
                lambda.fill(0.0);
                nu.fill(0.0);
                WarmSource::Cold
            }
        };
        m.source = source as u32;
        Ok(source)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use toast_planner::{Rover, Sampler};

    fn problem(dims: &Dims, seq: u64, step: u32) -> Box<ProblemMsg> {
        let theta = Rover::default().sample_theta(&mut Sampler::for_sample(4, seq));
        let mut p: Box<ProblemMsg> = bytemuck::zeroed_box();
        (p.seq, p.mpc_step, p.problem, p.n_theta) = (seq, step, dims.problem, dims.n_theta as u32);
        p.theta[..theta.len()].copy_from_slice(&theta);
        p
    }

    fn trajectory(dims: &Dims, seq: u64, status: i32, fill: f64) -> Box<TrajectoryMsg> {
        let mut t: Box<TrajectoryMsg> = bytemuck::zeroed_box();
        (t.seq, t.status, t.problem) = (seq, status, dims.problem);
        (t.n_w, t.n_g) = (dims.n_w as u32, dims.n_g as u32);
        t.warm = toast_shared::WarmUsed::Predictor as u32;
        t.w[..dims.n_w].fill(fill);
        t
    }

    #[test]
    fn shift_starts_from_the_last_converged_plan_of_the_cycle_before() {
        let mut s = WarmStarter::new(Rover::default(), Source::Shift, "shift").unwrap();
        let d = *s.dims();
        assert!(s.wants_trajectories());
        let mut m: Box<WarmStartMsg> = bytemuck::zeroed_box();
        // First cycle of a scenario: the cold start.
        assert_eq!(s.answer(&problem(&d, 1, 0), &mut m).unwrap(), WarmSource::Cold);
        assert_eq!(toast_shared::read_name(&m.predictor), "shift");
        // A converged plan of cycle 1 is shifted into cycle 2.
        s.observe(&trajectory(&d, 1, 0, 0.5));
        assert_eq!(s.answer(&problem(&d, 2, 1), &mut m).unwrap(), WarmSource::Shift);
        assert_eq!(m.w[0], 0.5);
        // A failed solve of cycle 2 is not shifted into cycle 3, nor is a plan two cycles old.
        s.observe(&trajectory(&d, 2, -1, 9.0));
        assert_eq!(s.answer(&problem(&d, 3, 2), &mut m).unwrap(), WarmSource::Cold);
        // A garbage trajectory is ignored.
        let mut bad = trajectory(&d, 3, 0, 1.0);
        bad.n_w = 7;
        s.observe(&bad);
        assert_eq!(s.answer(&problem(&d, 4, 3), &mut m).unwrap(), WarmSource::Cold);
        // A new scenario starts cold even after a converged plan.
        s.observe(&trajectory(&d, 4, 1, 2.0));
        assert_eq!(s.answer(&problem(&d, 5, 0), &mut m).unwrap(), WarmSource::Cold);
    }

    #[test]
    fn the_cold_baseline_sends_the_spec_cold_start_and_malformed_problems_are_refused() {
        let mut s = WarmStarter::new(Rover::default(), Source::Cold, "cold").unwrap();
        let d = *s.dims();
        assert!(!s.wants_trajectories());
        let p = problem(&d, 1, 3);
        let mut m: Box<WarmStartMsg> = bytemuck::zeroed_box();
        assert_eq!(s.answer(&p, &mut m).unwrap(), WarmSource::Cold);
        let mut cold = vec![0.0; d.n_w];
        Rover::default().cold_start(&p.theta[..d.n_theta], &mut cold);
        assert_eq!(&m.w[..d.n_w], &cold[..]);
        assert_eq!((m.seq, m.theta), (1, p.theta));
        let mut bad = problem(&d, 2, 0);
        bad.theta[0] = f64::NAN;
        assert!(s.answer(&bad, &mut m).is_err());
    }
}
