//! The rendezvous problem against SPEC section 9: sizes and row order, its constants,
//! sampling (ART's passively safe orbits, outside the keep-out ellipsoid), the coasting
//! cold start, the hold point, events, and its settings through the registry.

use toast_planner::problems::{Rendezvous, RendezvousParams};
use toast_planner::{Builtin, Nlp, Ocp, Problem, ProblemSettings, ProblemTask, Registry, Sampler};

fn outside_keep_out(z: &[f64]) -> f64 {
    let [a, b, c] = RendezvousParams::default().keep_out;
    (z[0] / a).powi(2) + (z[1] / b).powi(2) + (z[2] / c).powi(2)
}

#[test]
fn rows_sizes_and_constants_follow_spec_section_9() {
    let nlp = Nlp::new(Rendezvous::default()).unwrap();
    assert_eq!((nlp.n_w(), nlp.n_g(), nlp.n_theta()), (906, 720, 8));
    let rows: Vec<(&str, usize, usize)> =
        nlp.blocks().iter().map(|b| (b.name, b.row_range().start, b.row_range().end)).collect();
    assert_eq!(
        rows,
        [("initial", 0, 6), ("dynamics", 6, 606), ("keep-out", 606, 696), ("cone", 696, 714), ("hold", 714, 720)]
    );
    let n = Rendezvous::mean_motion();
    assert!((n - 1.1274e-3).abs() < 1e-7 && (std::f64::consts::TAU / n - 5573.3).abs() < 0.1, "{n}");
    assert!((Rendezvous::default().u_max() - 78.68).abs() < 0.01);
    let (lo, hi) = nlp.w_bounds();
    assert_eq!((lo[6], hi[8]), (-Rendezvous::default().u_max(), Rendezvous::default().u_max()));
}

#[test]
fn sampled_starts_are_art_orbits_outside_the_keep_out_zone() {
    let p = Rendezvous::default();
    for i in 0..500 {
        let theta = p.sample_theta(&mut Sampler::for_sample(7, i));
        assert_eq!(theta.len(), 8);
        assert!(outside_keep_out(&theta) > 1.0, "sample {i} starts inside: {theta:?}");
        assert!((20.0..=40.0).contains(&theta[6]) && (0.5..=1.0).contains(&theta[7]));
        // Within ART's ranges: |x| <= da + de, |z| <= di.
        assert!(theta[0].abs() <= 95.0 && theta[2].abs() <= 153.0);
    }
    // Instance i of seed s is a pure function of (s, i).
    assert_eq!(p.sample_theta(&mut Sampler::for_sample(3, 9)), p.sample_theta(&mut Sampler::for_sample(3, 9)));
}

#[test]
fn the_cold_start_coasts_on_the_dynamics_and_misses_only_the_hold_point() {
    let mut nlp = Nlp::new(Rendezvous::default()).unwrap();
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(1, 4));
    nlp.set_theta(&theta).unwrap();
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    let mut g = vec![0.0; nlp.n_g()];
    nlp.constraints(&w, &mut g);
    assert!(g[..606].iter().all(|r| r.abs() < 1e-9), "initial state and dynamics hold");
    assert!(g[606..696].iter().all(|&r| r < 0.0), "outside the ellipsoid while coasting");
    assert!(g[714..720].iter().any(|r| r.abs() > 1.0), "not yet at the hold point");
    let l = nlp.layout();
    assert!((0..l.intervals()).all(|t| w[l.controls(t)].iter().all(|&u| u == 0.0)));
}

#[test]
fn events_move_the_hold_point_the_thrusters_and_the_estimate() {
    let p = Rendezvous::default();
    let m = p.mission().unwrap();
    assert_eq!(m.events().iter().map(|e| e.name).collect::<Vec<_>>(), ["hold", "thruster", "nav"]);
    let theta0 = p.sample_theta(&mut Sampler::for_sample(2, 0));
    let mut rng = Sampler::for_sample(5, 0);
    let (mut theta, mut z) = (theta0.clone(), theta0[..6].to_vec());
    assert!(m.apply_event("hold", &mut rng, &[], &mut theta, &mut z));
    assert!(theta[6] != theta0[6] && (20.0..=40.0).contains(&theta[6]) && z == theta0[..6]);
    assert!(m.apply_event("thruster", &mut rng, &[], &mut theta, &mut z));
    assert!(theta[7] < theta0[7] && theta[7] >= 0.5);
    assert!(m.apply_event("nav", &mut rng, &[], &mut theta, &mut z));
    let moved = (0..3).map(|i| (z[i] - theta0[i]).powi(2)).sum::<f64>().sqrt();
    assert!((1.0..=5.0 + 1e-9).contains(&moved), "{moved}");
    assert!(!m.apply_event("teleport", &mut rng, &[], &mut theta, &mut z));
    // At the hold point, at rest: arrived.
    let mut at = vec![0.0; 6];
    at[1] = 74.0 + theta[6];
    assert!(m.goal_distance(&theta, &at) < 1e-12 && m.arrived(&theta, &at));
}

struct Bound;
impl ProblemTask for Bound {
    type Output = f64;
    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> f64 {
        let mut lo = vec![0.0; problem.layout().nu];
        let mut hi = lo.clone();
        problem.control_bounds(&mut lo, &mut hi);
        hi[0]
    }
}

#[test]
fn its_thrust_bound_is_a_setting_checked_by_the_problem() {
    let set = |s: &str| ProblemSettings::parse(&[s]).unwrap();
    let default = Builtin::run("rendezvous", &ProblemSettings::new(), Bound).unwrap();
    let half = Builtin::run("rendezvous", &set("u_max=5e-5"), Bound).unwrap();
    assert!((default / half - 2.0).abs() < 1e-12);
    for bad in ["u_max=0", "u_max=-1e-4"] {
        assert!(Builtin::run("rendezvous", &set(bad), Bound).is_err(), "{bad}");
    }
    assert!(Builtin::run("rendezvous", &set("r_dist=1"), Bound).is_err());
}
