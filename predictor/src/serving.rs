//! The predictor process's policy, without IPC: what warm start answers each problem
//! (a trained network's prediction, or a baseline), and what it remembers of the
//! solver's trajectories. The `serve` command only carries the messages.

use crate::infer::Predictor;
use toast_planner::{Merit, MeritWork, Nlp, Ocp, Scratch, SolveStatus, ThetaError};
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
    /// The best of several candidates by their [`Merit`] at the new `theta`: the
    /// network's prediction, and where the previous cycle converged, its shifted
    /// trajectory and its shifted controls rolled out from the current state (and where
    /// the problem asks for it, [`Ocp::retimed_plans`], the trajectory re-timed over the
    /// new horizon, [`Nlp::stretch`]). The plans are ranked by their primal part and the
    /// network needs a clearly lower merit ([`selected`]), so that where the last plan
    /// is good the baseline is kept.
    Select(Box<Predictor<P>>),
}

/// The network's prediction is sent over the last plan's candidates only when its merit
/// is below this share of theirs: on steady cycles the shift is nearly optimal and the
/// merit's ties are not exact. Chosen on the merit validation seed (`toast-lab
/// candidates --seed 1`, goal every 10 cycles; docs/closed-loop.md), never the A/B seed.
pub const NETWORK_MERIT_SHARE: f64 = 0.2;

/// Which of `candidates` the selecting predictor sends: among the last plan's, the one of
/// least primal part (the first of equals), or the network's prediction where its merit
/// is below [`NETWORK_MERIT_SHARE`] of that plan's; the network's alone where there is
/// no plan.
///
/// Why the plans by their primal part: they all re-use one converged solution, so what
/// tells them apart is how each moved its states and controls (the shift's padded last
/// interval, the rollout's miss of the end conditions, the re-timing's small dynamics
/// errors); their dual and complementarity parts follow from the same multipliers moved
/// with them. On the validation seed the lander's re-timed plan, which the full merit
/// ranked below the shifted rollout by its complementarity, took 0.69x the shift's
/// iterations chosen so, against 0.79x; on the rover both rules chose the same plan in
/// every cycle of its validation records (docs/closed-loop.md).
pub fn selected(candidates: &[Candidate]) -> usize {
    let value = |k: usize| candidates[k].merit.value();
    // A NaN anywhere makes a candidate's merit infinite: it is then never preferred.
    let primal = |k: usize| if value(k).is_finite() { candidates[k].merit.primal } else { f64::INFINITY };
    // The first of least key among the network's (or among the plan's) candidates.
    let best = |network: bool, key: &dyn Fn(usize) -> f64| {
        (0..candidates.len())
            .filter(|&k| (candidates[k].source == WarmSource::Network) == network)
            .reduce(|b, k| if key(k) < key(b) { k } else { b })
    };
    match (best(false, &primal), best(true, &value)) {
        (Some(p), Some(n)) if value(n) < NETWORK_MERIT_SHARE * value(p) => n,
        (Some(p), _) => p,
        (None, n) => n.unwrap_or(0),
    }
}

/// One candidate warm start for a problem and its merit at the problem's `theta`
/// (computed for [`Source::Select`] only; the default elsewhere).
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Where it comes from.
    pub source: WarmSource,
    /// Primal guess.
    pub w: Vec<f64>,
    /// Constraint multipliers.
    pub lambda: Vec<f64>,
    /// Bound multipliers.
    pub nu: Vec<f64>,
    /// How far it is from a KKT point of the problem.
    pub merit: Merit,
}

/// Candidates at most: the network's and three re-uses of the last plan.
const MAX_CANDIDATES: usize = 4;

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
    /// Candidate buffers, allocated once; the first `count` are this problem's.
    candidates: Vec<Candidate>,
    count: usize,
    scratch: Scratch,
    merit_work: MeritWork,
}

impl<P: Ocp + Clone> WarmStarter<P> {
    /// The warm starter of `problem` from `source`, sending `name` with every warm start.
    pub fn new(problem: P, source: Source<P>, name: &str) -> Result<Self, String> {
        let nlp = Nlp::new(problem).map_err(|e| e.to_string())?;
        let dims = Dims::new(nlp.problem().name(), nlp.n_theta(), nlp.n_w(), nlp.n_g())
            .ok_or_else(|| format!("{} has no wire code", nlp.problem().name()))?;
        let last = LastPlan { seq: None, w: vec![0.0; dims.n_w], lambda: vec![0.0; dims.n_g], nu: vec![0.0; dims.n_w] };
        let candidate = Candidate {
            source: WarmSource::Cold,
            w: vec![0.0; dims.n_w],
            lambda: vec![0.0; dims.n_g],
            nu: vec![0.0; dims.n_w],
            merit: Merit::default(),
        };
        Ok(Self {
            source,
            dims,
            name: name.to_string(),
            last,
            candidates: vec![candidate; MAX_CANDIDATES],
            count: 0,
            scratch: nlp.scratch(),
            merit_work: nlp.merit_work(),
            nlp,
        })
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
        matches!(self.source, Source::Shift | Source::Select(_))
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

    /// The candidate warm starts of problem `seq` (step `mpc_step` of its scenario) with
    /// parameters `theta`, their merits computed where the source selects; the first is
    /// the one [`answer`](Self::answer) sends unless the source selects.
    pub fn candidates(&mut self, seq: u64, mpc_step: u32, theta: &[f64]) -> Result<&[Candidate], ThetaError> {
        self.nlp.set_theta(theta)?;
        // The shift needs the plan of the cycle just before, in the same scenario.
        let fresh = mpc_step > 0 && self.last.seq.is_some_and(|s| s + 1 == seq);
        let mut count = 0;
        let (nlp, last) = (&self.nlp, &self.last);
        let mut push = |source: WarmSource, fill: &mut dyn FnMut(&mut Candidate)| {
            let c = &mut self.candidates[count];
            c.source = source;
            fill(c);
            count += 1;
        };
        let shifted =
            |c: &mut Candidate| nlp.shift(&last.w, &last.lambda, &last.nu, &mut c.w, &mut c.lambda, &mut c.nu);
        let mut cold = |c: &mut Candidate| {
            nlp.cold_start(&mut c.w);
            c.lambda.fill(0.0);
            c.nu.fill(0.0);
        };
        match &mut self.source {
            Source::Network(pred) => {
                pred.predict(theta)?;
                push(WarmSource::Network, &mut |c| copy_prediction(pred, c));
            }
            Source::Shift if fresh => push(WarmSource::Shift, &mut |c| shifted(c)),
            Source::Shift | Source::Cold => push(WarmSource::Cold, &mut cold),
            Source::Select(pred) => {
                if fresh {
                    push(WarmSource::Shift, &mut |c| shifted(c));
                    push(WarmSource::ShiftRollout, &mut |c| {
                        shifted(c);
                        nlp.rollout_in_place(&mut c.w);
                    });
                }
                if fresh && nlp.problem().retimed_plans() {
                    push(WarmSource::Stretch, &mut |c| {
                        nlp.stretch(&last.w, &last.lambda, &last.nu, &mut c.w, &mut c.lambda, &mut c.nu)
                    });
                }
                pred.predict(theta)?;
                push(WarmSource::Network, &mut |c| copy_prediction(pred, c));
            }
        }
        self.count = count;
        if matches!(self.source, Source::Select(_)) {
            for c in &mut self.candidates[..count] {
                c.merit = self.nlp.merit(&c.w, &c.lambda, &c.nu, &mut self.scratch, &mut self.merit_work);
            }
        }
        Ok(&self.candidates[..count])
    }

    /// Writes the warm start of problem `p` into `m`: everything but the process's clock
    /// readings (`received_ns`, `sent_ns`, `compute_ns`). Returns its source: for
    /// [`Source::Select`], the candidate [`selected`] picks.
    pub fn answer(&mut self, p: &ProblemMsg, m: &mut WarmStartMsg) -> Result<WarmSource, Refusal> {
        p.check(&self.dims)?;
        let n = self.dims;
        self.candidates(p.seq, p.mpc_step, &p.theta[..n.n_theta])?;
        // The other sources give one candidate, which `selected` returns.
        let best = selected(&self.candidates[..self.count]);
        let c = &self.candidates[best];
        m.seq = p.seq;
        m.problem_sent_ns = p.sent_ns;
        m.problem = n.problem;
        m.n_theta = p.n_theta;
        (m.n_w, m.n_g) = (n.n_w as u32, n.n_g as u32);
        m.theta = p.theta;
        write_name(&mut m.predictor, &self.name);
        m.w[..n.n_w].copy_from_slice(&c.w);
        m.lambda[..n.n_g].copy_from_slice(&c.lambda);
        m.nu[..n.n_w].copy_from_slice(&c.nu);
        m.source = c.source as u32;
        Ok(c.source)
    }
}

fn copy_prediction<P: Ocp>(pred: &Predictor<P>, c: &mut Candidate) {
    c.w.copy_from_slice(&pred.w);
    c.lambda.copy_from_slice(&pred.lambda);
    c.nu.copy_from_slice(&pred.nu);
}

#[cfg(test)]
mod tests {
    use super::*;
    use toast_planner::{Pdg, Rover, Sampler};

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

    fn shipped(problem: Rover) -> Box<Predictor<Rover>> {
        let stem = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse");
        Box::new(Predictor::load(&stem, problem).unwrap())
    }

    #[test]
    fn select_sends_the_candidate_of_least_merit_and_keeps_a_good_shift() {
        let mut s = WarmStarter::new(Rover::default(), Source::Select(shipped(Rover::default())), "sel").unwrap();
        let d = *s.dims();
        assert!(s.wants_trajectories());
        let mut m: Box<WarmStartMsg> = bytemuck::zeroed_box();
        // No plan yet: the network alone.
        let p1 = problem(&d, 1, 0);
        assert_eq!(s.answer(&p1, &mut m).unwrap(), WarmSource::Network);
        assert_eq!(s.candidates(1, 0, &p1.theta[..d.n_theta]).unwrap().len(), 1);
        // The cycle before "converged" (here: to the network's prediction): the next
        // cycle has three candidates.
        let mut t = trajectory(&d, 1, 0, 0.0);
        t.w[..d.n_w].copy_from_slice(&m.w[..d.n_w]);
        s.observe(&t);
        let p2 = problem(&d, 2, 1);
        let cands = s.candidates(2, 1, &p2.theta[..d.n_theta]).unwrap().to_vec();
        let sources: Vec<WarmSource> = cands.iter().map(|c| c.source).collect();
        assert_eq!(sources, [WarmSource::Shift, WarmSource::ShiftRollout, WarmSource::Network]);
        // The plan of least primal part, unless the network's merit is below a fifth of its merit.
        let plan = if cands[1].merit.primal < cands[0].merit.primal { &cands[1] } else { &cands[0] };
        let net = &cands[2];
        let sent = s.answer(&p2, &mut m).unwrap();
        let chosen = cands.iter().find(|c| c.source == sent).unwrap();
        let expected = if net.merit.value() < NETWORK_MERIT_SHARE * plan.merit.value() { net } else { plan };
        assert_eq!(chosen.source, expected.source);
        assert_eq!(&m.w[..d.n_w], &chosen.w[..]);
        // The rollout meets the new initial state, which the plain shift does not.
        let rollout = &cands[1];
        assert_eq!(&rollout.w[..6], &p2.theta[..6]);
        assert!(cands.iter().all(|c| c.merit.value().is_finite()));
    }

    #[test]
    fn the_lander_is_also_offered_its_last_plan_re_timed() {
        let stem = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/pdg-transformer-lagrangian-mse");
        let model = Box::new(Predictor::load(&stem, Pdg::default()).unwrap());
        let mut s = WarmStarter::new(Pdg::default(), Source::Select(model), "sel").unwrap();
        let d = *s.dims();
        let mut m: Box<WarmStartMsg> = bytemuck::zeroed_box();
        let lander = |seq: u64, step: u32| {
            let mut p = problem(&d, seq, step);
            let theta = Pdg::default().sample_theta(&mut Sampler::for_sample(4, seq));
            p.theta[..theta.len()].copy_from_slice(&theta);
            p
        };
        let p1 = lander(1, 0);
        s.answer(&p1, &mut m).unwrap();
        let mut t = trajectory(&d, 1, 0, 0.0);
        t.w[..d.n_w].copy_from_slice(&m.w[..d.n_w]);
        s.observe(&t);
        let p2 = lander(2, 1);
        let cands = s.candidates(2, 1, &p2.theta[..d.n_theta]).unwrap().to_vec();
        let sources: Vec<WarmSource> = cands.iter().map(|c| c.source).collect();
        assert_eq!(sources, [WarmSource::Shift, WarmSource::ShiftRollout, WarmSource::Stretch, WarmSource::Network]);
        let l = s.nlp.layout();
        // Re-timed: it starts where the plan stood a node later and lands where it landed.
        assert_eq!(cands[2].w[l.states(0)], m.w[l.states(1)]);
        assert_eq!(cands[2].w[l.states(l.nodes - 1)], m.w[l.states(l.nodes - 1)]);
        assert!(cands.iter().all(|c| c.merit.value().is_finite()));
        let sent = s.answer(&p2, &mut m).unwrap();
        assert_eq!(sent, cands[selected(&cands)].source);
    }

    #[test]
    fn the_network_needs_a_clearly_lower_merit_than_the_last_plan() {
        let c = |source, m: f64| Candidate {
            source,
            w: Vec::new(),
            lambda: Vec::new(),
            nu: Vec::new(),
            merit: Merit { primal: m, ..Merit::default() },
        };
        let (s, r, n) = (WarmSource::Shift, WarmSource::ShiftRollout, WarmSource::Network);
        // The rollout is the better plan (0.8); the network's 0.5 is not below a fifth of it.
        assert_eq!(selected(&[c(s, 1.0), c(r, 0.8), c(n, 0.5)]), 1);
        assert_eq!(selected(&[c(s, 1.0), c(r, 0.8), c(n, 0.17)]), 1);
        assert_eq!(selected(&[c(s, 1.0), c(r, 0.8), c(n, 0.15)]), 2);
        // The dual error that a change of the equality multipliers removes does not count.
        let mut costates = c(n, 0.1);
        costates.merit.dual = 50.0;
        assert_eq!(selected(&[c(s, 1.0), c(r, 0.8), costates.clone()]), 2);
        costates.merit.dual_corrected = 50.0;
        assert_eq!(selected(&[c(s, 1.0), c(r, 0.8), costates]), 1);
        // Equal plans: the first (the shift); no plan: the network; a broken network
        // (NaN merit is infinite) never.
        assert_eq!(selected(&[c(s, 0.2), c(r, 0.2), c(n, 0.15)]), 0);
        assert_eq!(selected(&[c(n, 7.0)]), 0);
        assert_eq!(selected(&[c(s, 0.2), c(r, 0.3), c(n, f64::NAN)]), 0);
        // Plans by their primal part alone: a larger complementarity does not move the
        // choice between them, but the network is compared with the chosen plan's merit.
        let mut stretch = c(WarmSource::Stretch, 0.5);
        stretch.merit.complementarity = 3.0;
        assert_eq!(selected(&[c(s, 1.0), c(r, 0.8), stretch.clone(), c(n, 0.7)]), 2);
        assert_eq!(selected(&[c(s, 1.0), c(r, 0.8), stretch.clone(), c(n, 0.5)]), 3);
        // A plan with a NaN anywhere is never chosen.
        stretch.merit.dual_corrected = f64::NAN;
        assert_eq!(selected(&[c(s, 1.0), stretch, c(r, 0.8), c(n, 0.7)]), 2);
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
