//! The predictor process's policy, without IPC: what warm start answers each problem
//! (a trained network's prediction, or a baseline), and what it remembers of the
//! solver's trajectories. The `serve` command only carries the messages.

use crate::infer::Predictor;
use toast_planner::{Merit, MeritWork, Nlp, Ocp, ProblemSettings, Scratch, SolveStatus, ThetaError};
use toast_shared::msg::{Dims, Malformed, ProblemRef, TrajectoryRef, WarmStartMut};
use toast_shared::{TrajectoryHeader, WarmSource, warm_flags, write_name};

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
/// candidates --seed 1`, goal every 10 cycles; docs/history/closed-loop.md), never the A/B seed.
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
/// every cycle of its validation records (docs/history/closed-loop.md).
pub fn selected(candidates: &[Candidate]) -> usize {
    selected_among(candidates, &|_| true)
}

/// Which of `candidates` a racing selector sends: [`selected`] among all but the shift,
/// which the solver's own lane already solves on the other core (the re-timed plan, the
/// shifted controls' rollout, the network's prediction).
pub fn selected_for_race(candidates: &[Candidate]) -> usize {
    selected_among(candidates, &|c| c.source != WarmSource::Shift)
}

/// [`selected`]'s rule over the candidates `allowed` admits (the first candidate where
/// it admits none).
fn selected_among(candidates: &[Candidate], allowed: &dyn Fn(&Candidate) -> bool) -> usize {
    let value = |k: usize| candidates[k].merit.value();
    // A NaN anywhere makes a candidate's merit infinite: it is then never preferred.
    let primal = |k: usize| if value(k).is_finite() { candidates[k].merit.primal } else { f64::INFINITY };
    // The first of least key among the network's (or among the plan's) candidates.
    let best = |network: bool, key: &dyn Fn(usize) -> f64| {
        (0..candidates.len())
            .filter(|&k| allowed(&candidates[k]))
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
    /// Every start for these parameters overflowed (parameters far outside any the
    /// problem samples): the solver would refuse what it got.
    #[error("no finite warm start for these parameters (the cold start overflowed too)")]
    NotFinite,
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
    /// [`warm_flags`] sent with every warm start.
    flags: u32,
    /// The run of the last problem answered: only its trajectories are observed.
    run: u64,
}

impl<P: Ocp + Clone> WarmStarter<P> {
    /// The warm starter of `problem` (built with `settings`) from `source`, sending
    /// `name` with every warm start.
    pub fn new(problem: P, settings: &ProblemSettings, source: Source<P>, name: &str) -> Result<Self, String> {
        let nlp = Nlp::new(problem).map_err(|e| e.to_string())?;
        let dims = Dims::new(nlp.problem().name(), settings.iter(), nlp.n_theta(), nlp.n_w(), nlp.n_g());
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
            flags: 0,
            run: 0,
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

    /// The same starter asking the solver to race its warm starts against the solver's
    /// own start ([`warm_flags::RACE`]: the portfolio), or not.
    pub fn racing(mut self, race: bool) -> Self {
        self.flags = if race { warm_flags::RACE } else { 0 };
        self
    }

    /// The flags its warm starts carry.
    pub fn flags(&self) -> u32 {
        self.flags
    }

    /// Writes the announcement a predictor sends when it starts ([`warm_flags::HELLO`]):
    /// its flags and name, so that the solver serves the first problem as asked.
    pub fn hello(&self, m: WarmStartMut<'_>) {
        m.header.flags = self.flags | warm_flags::HELLO;
        write_name(&mut m.header.predictor, &self.name);
    }

    /// Whether this source reads the solver's trajectories.
    pub fn wants_trajectories(&self) -> bool {
        matches!(self.source, Source::Shift | Source::Select(_))
    }

    /// Takes note of a trajectory the solver sent (`header` and `numbers`): a
    /// well-formed, converged one becomes the plan the next cycle's shift starts from;
    /// anything else is ignored, so a failed or cut-short solve never seeds a warm start.
    pub fn observe(&mut self, header: &TrajectoryHeader, numbers: &[f64]) {
        let Ok(t) = TrajectoryRef::new(header, numbers, &self.dims) else { return };
        // Another run's (another pipeline on this prefix, a rogue) is never a plan here.
        if !SolveStatus::code_is_success(header.status) || header.run != self.run {
            return;
        }
        self.last.w.copy_from_slice(t.w);
        self.last.lambda.copy_from_slice(t.lambda);
        self.last.nu.copy_from_slice(t.nu);
        self.last.seq = Some(header.seq);
    }

    /// The candidate warm starts of problem `seq` (step `mpc_step` of its scenario) with
    /// parameters `theta`, their merits computed where the source selects; the first is
    /// the one [`answer`](Self::answer) sends unless the source selects.
    pub fn candidates(&mut self, seq: u64, mpc_step: u32, theta: &[f64]) -> Result<&[Candidate], ThetaError> {
        self.nlp.set_theta(theta)?;
        // The shift needs the plan of the cycle just before, in the same scenario (the seq
        // is the wire's: u64::MAX has no next cycle).
        let fresh = mpc_step > 0 && self.last.seq.is_some_and(|s| s.checked_add(1) == Some(seq));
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

    /// Writes the warm start of problem `p` (checked: [`ProblemRef::new`]) into `m`:
    /// everything but the process's clock readings (`received_ns`, `sent_ns`,
    /// `compute_ns`). Returns its source: for [`Source::Select`], the candidate
    /// [`selected`] picks.
    pub fn answer(&mut self, p: &ProblemRef<'_>, m: WarmStartMut<'_>) -> Result<WarmSource, Refusal> {
        let h = p.header;
        if h.run != self.run {
            // A new run: the last plan is another run's.
            (self.run, self.last.seq) = (h.run, None);
        }
        self.candidates(h.seq, h.mpc_step, p.theta)?;
        // The other sources give one candidate, which `selected` returns.
        let candidates = &self.candidates[..self.count];
        let best =
            if self.flags & warm_flags::RACE != 0 { selected_for_race(candidates) } else { selected(candidates) };
        let finite = |c: &Candidate| c.w.iter().chain(&c.lambda).chain(&c.nu).all(|x| x.is_finite());
        if !finite(&self.candidates[best]) {
            // A network's prediction overflowed (parameters far outside its training
            // range; every candidate, when none was finite): the solver would refuse it
            // and wait out its deadline, so the cold start goes at once instead.
            let c = &mut self.candidates[best];
            self.nlp.cold_start(&mut c.w);
            c.lambda.fill(0.0);
            c.nu.fill(0.0);
            c.source = WarmSource::Cold;
            if !finite(c) {
                return Err(Refusal::NotFinite);
            }
        }
        let c = &self.candidates[best];
        (m.header.run, m.header.seq, m.header.problem_sent_ns) = (h.run, h.seq, h.sent_ns);
        m.theta.copy_from_slice(p.theta);
        write_name(&mut m.header.predictor, &self.name);
        m.w.copy_from_slice(&c.w);
        m.lambda.copy_from_slice(&c.lambda);
        m.nu.copy_from_slice(&c.nu);
        m.header.source = c.source as u32;
        m.header.flags = self.flags;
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
    use toast_shared::msg::Owned;
    use toast_shared::{ProblemHeader, WarmStartHeader};

    fn problem(dims: &Dims, seq: u64, step: u32) -> Owned<ProblemHeader> {
        let theta = Rover::default().sample_theta(&mut Sampler::for_sample(4, seq));
        let mut p: Owned<ProblemHeader> = Owned::default();
        let v = p.view_mut(dims);
        (v.header.seq, v.header.mpc_step) = (seq, step);
        v.theta.copy_from_slice(&theta[..dims.n_theta]);
        p
    }

    fn trajectory(dims: &Dims, seq: u64, status: i32, fill: f64) -> Owned<TrajectoryHeader> {
        let mut t: Owned<TrajectoryHeader> = Owned::default();
        let v = t.view_mut(dims);
        (v.header.seq, v.header.status) = (seq, status);
        v.header.warm = toast_shared::WarmUsed::Predictor as u32;
        v.w.fill(fill);
        t
    }

    fn answer<P: Ocp + Clone>(
        s: &mut WarmStarter<P>,
        p: &Owned<ProblemHeader>,
        m: &mut Owned<WarmStartHeader>,
    ) -> Result<WarmSource, Refusal> {
        let d = *s.dims();
        let pv = p.view(&d)?;
        s.answer(&pv, m.view_mut(&d))
    }

    fn observe<P: Ocp>(s: &mut WarmStarter<P>, t: &Owned<TrajectoryHeader>) {
        s.observe(&t.header, &t.numbers);
    }

    fn w_of(m: &Owned<WarmStartHeader>, d: &Dims) -> Vec<f64> {
        m.numbers[d.n_theta..d.n_theta + d.n_w].to_vec()
    }

    fn settings() -> ProblemSettings {
        ProblemSettings::parse(&["r_dist=0.075"]).unwrap()
    }

    #[test]
    fn shift_starts_from_the_last_converged_plan_of_the_cycle_before() {
        let mut s = WarmStarter::new(Rover::default(), &settings(), Source::Shift, "shift").unwrap();
        let d = *s.dims();
        assert!(s.wants_trajectories());
        let mut m = Owned::default();
        // First cycle of a scenario: the cold start.
        assert_eq!(answer(&mut s, &problem(&d, 1, 0), &mut m).unwrap(), WarmSource::Cold);
        assert_eq!(toast_shared::read_name(&m.header.predictor), "shift");
        // A converged plan of cycle 1 is shifted into cycle 2.
        observe(&mut s, &trajectory(&d, 1, 0, 0.5));
        assert_eq!(answer(&mut s, &problem(&d, 2, 1), &mut m).unwrap(), WarmSource::Shift);
        assert_eq!(w_of(&m, &d)[0], 0.5);
        // A failed solve of cycle 2 is not shifted into cycle 3, nor is a plan two cycles old.
        observe(&mut s, &trajectory(&d, 2, -1, 9.0));
        assert_eq!(answer(&mut s, &problem(&d, 3, 2), &mut m).unwrap(), WarmSource::Cold);
        // A garbage trajectory is ignored.
        let mut bad = trajectory(&d, 3, 0, 1.0);
        bad.header.n_w = 7;
        observe(&mut s, &bad);
        assert_eq!(answer(&mut s, &problem(&d, 4, 3), &mut m).unwrap(), WarmSource::Cold);
        // A new scenario starts cold even after a converged plan.
        observe(&mut s, &trajectory(&d, 4, 1, 2.0));
        assert_eq!(answer(&mut s, &problem(&d, 5, 0), &mut m).unwrap(), WarmSource::Cold);
    }

    fn shipped(problem: Rover) -> Box<Predictor<Rover>> {
        let stem = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse");
        Box::new(Predictor::load(&stem, problem).unwrap())
    }

    #[test]
    fn select_sends_the_candidate_of_least_merit_and_keeps_a_good_shift() {
        let source = Source::Select(shipped(Rover::default()));
        let mut s = WarmStarter::new(Rover::default(), &settings(), source, "sel").unwrap();
        let d = *s.dims();
        assert!(s.wants_trajectories());
        let mut m = Owned::default();
        // No plan yet: the network alone.
        let p1 = problem(&d, 1, 0);
        assert_eq!(answer(&mut s, &p1, &mut m).unwrap(), WarmSource::Network);
        assert_eq!(s.candidates(1, 0, &p1.numbers).unwrap().len(), 1);
        // The cycle before "converged" (here: to the network's prediction): the next
        // cycle has three candidates.
        let mut t = trajectory(&d, 1, 0, 0.0);
        t.view_mut(&d).w.copy_from_slice(&w_of(&m, &d));
        observe(&mut s, &t);
        let p2 = problem(&d, 2, 1);
        let cands = s.candidates(2, 1, &p2.numbers).unwrap().to_vec();
        let sources: Vec<WarmSource> = cands.iter().map(|c| c.source).collect();
        assert_eq!(sources, [WarmSource::Shift, WarmSource::ShiftRollout, WarmSource::Network]);
        // The plan of least primal part, unless the network's merit is below a fifth of its merit.
        let plan = if cands[1].merit.primal < cands[0].merit.primal { &cands[1] } else { &cands[0] };
        let net = &cands[2];
        let sent = answer(&mut s, &p2, &mut m).unwrap();
        let chosen = cands.iter().find(|c| c.source == sent).unwrap();
        let expected = if net.merit.value() < NETWORK_MERIT_SHARE * plan.merit.value() { net } else { plan };
        assert_eq!(chosen.source, expected.source);
        assert_eq!(w_of(&m, &d), chosen.w);
        // The rollout meets the new initial state, which the plain shift does not.
        let rollout = &cands[1];
        assert_eq!(&rollout.w[..6], &p2.numbers[..6]);
        assert!(cands.iter().all(|c| c.merit.value().is_finite()));
    }

    #[test]
    fn the_lander_is_also_offered_its_last_plan_re_timed() {
        let stem = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/pdg-transformer-lagrangian-mse");
        let model = Box::new(Predictor::load(&stem, Pdg::default()).unwrap());
        let mut s = WarmStarter::new(Pdg::default(), &ProblemSettings::new(), Source::Select(model), "sel").unwrap();
        let d = *s.dims();
        let mut m = Owned::default();
        let lander = |seq: u64, step: u32| {
            let mut p = problem(&d, seq, step);
            p.numbers = Pdg::default().sample_theta(&mut Sampler::for_sample(4, seq));
            p
        };
        let p1 = lander(1, 0);
        answer(&mut s, &p1, &mut m).unwrap();
        let first = w_of(&m, &d);
        let mut t = trajectory(&d, 1, 0, 0.0);
        t.view_mut(&d).w.copy_from_slice(&first);
        observe(&mut s, &t);
        let p2 = lander(2, 1);
        let cands = s.candidates(2, 1, &p2.numbers).unwrap().to_vec();
        let sources: Vec<WarmSource> = cands.iter().map(|c| c.source).collect();
        assert_eq!(sources, [WarmSource::Shift, WarmSource::ShiftRollout, WarmSource::Stretch, WarmSource::Network]);
        let l = s.nlp.layout();
        // Re-timed: it starts where the plan stood a node later and lands where it landed.
        assert_eq!(cands[2].w[l.states(0)], first[l.states(1)]);
        assert_eq!(cands[2].w[l.states(l.nodes - 1)], first[l.states(l.nodes - 1)]);
        assert!(cands.iter().all(|c| c.merit.value().is_finite()));
        let sent = answer(&mut s, &p2, &mut m).unwrap();
        assert_eq!(sent, cands[selected(&cands)].source);
    }

    #[test]
    fn a_race_is_sent_the_best_candidate_but_the_shift() {
        let c = |source: WarmSource, primal: f64, dual: f64| Candidate {
            source,
            w: vec![],
            lambda: vec![],
            nu: vec![],
            merit: Merit { primal, dual, complementarity: 0.0, dual_corrected: dual },
        };
        // The shift is the best plan, the rollout the next: a race gets the rollout.
        let cs = [
            c(WarmSource::Shift, 1e-9, 1e-3),
            c(WarmSource::ShiftRollout, 1e-6, 1e-3),
            c(WarmSource::Network, 1.0, 1.0),
        ];
        assert_eq!((selected(&cs), selected_for_race(&cs)), (0, 1));
        // A network clearly better than the plans left is raced.
        let cs = [
            c(WarmSource::Shift, 1e-9, 1e-9),
            c(WarmSource::ShiftRollout, 1e-2, 1e-2),
            c(WarmSource::Network, 1e-4, 1e-4),
        ];
        assert_eq!((selected(&cs), selected_for_race(&cs)), (0, 2));
        // A scenario's first cycle: the network alone.
        assert_eq!(selected_for_race(&[c(WarmSource::Network, 1.0, 1.0)]), 0);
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
        let mut s = WarmStarter::new(Rover::default(), &settings(), Source::Cold, "cold").unwrap();
        let d = *s.dims();
        assert!(!s.wants_trajectories());
        let p = problem(&d, 1, 3);
        let mut m = Owned::default();
        assert_eq!(answer(&mut s, &p, &mut m).unwrap(), WarmSource::Cold);
        let mut cold = vec![0.0; d.n_w];
        Rover::default().cold_start(&p.numbers, &mut cold);
        assert_eq!(w_of(&m, &d), cold);
        assert_eq!((m.header.seq, &m.numbers[..d.n_theta]), (1, &p.numbers[..]));
        let mut bad = problem(&d, 2, 0);
        bad.numbers[0] = f64::NAN;
        assert!(answer(&mut s, &bad, &mut m).is_err());
    }
}
