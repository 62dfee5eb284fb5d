//! The two problems against `SPEC.md`: row order, signs, bounds, sampling, cold starts,
//! rollout, Lagrangian and metrics.

use toast_planner::{BlockKind, Nlp, Ocp, Pdg, Rover, Sampler};

fn offsets<P: Ocp>(nlp: &Nlp<P>) -> Vec<(&'static str, usize, usize)> {
    nlp.blocks().iter().map(|b| (b.name, b.row_range().start, b.row_range().end)).collect()
}

#[test]
fn rover_rows_follow_spec_section_4() {
    let nlp = Nlp::new(Rover::default()).unwrap();
    assert_eq!(nlp.n_w(), 486);
    assert_eq!(nlp.n_g(), 669);
    assert_eq!(nlp.n_theta(), 19);
    assert_eq!(
        offsets(&nlp),
        vec![("initial", 0, 6), ("dynamics", 6, 366), ("obstacles", 366, 666), ("goal", 666, 669)]
    );
}

#[test]
fn pdg_rows_follow_spec_section_4() {
    let nlp = Nlp::new(Pdg::default()).unwrap();
    assert_eq!(nlp.n_w(), 207);
    assert_eq!(nlp.n_g(), 194);
    assert_eq!(nlp.n_theta(), 7);
    assert_eq!(
        offsets(&nlp),
        vec![("initial", 0, 7), ("dynamics", 7, 147), ("speed", 147, 168), ("thrust", 168, 188), ("landing", 188, 194)]
    );
}

#[test]
fn rover_rows_have_the_spec_signs() {
    let mut nlp = Nlp::new(Rover::default()).unwrap();
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(3, 0));
    nlp.set_theta(&theta).unwrap();
    let layout = nlp.layout();
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    let mut g = vec![0.0; nlp.n_g()];
    nlp.constraints(&w, &mut g);
    // The cold start begins at z_init and ends at the goal pose.
    assert!(g[..6].iter().all(|&x| x == 0.0));
    assert!(g[666..].iter().all(|&x| x.abs() < 1e-12));
    // "variable minus target": moving x_60 past x_g makes the row positive.
    w[layout.state(60)] += 1.0;
    w[layout.state(0) + 4] += 0.5; // v_0 above its initial value
    nlp.constraints(&w, &mut g);
    assert!((g[666] - 1.0).abs() < 1e-12);
    assert!((g[4] - 0.5).abs() < 1e-12);
    // Obstacle row: r^2 - distance^2, positive inside the obstacle.
    let t = 10;
    let (ox, oy) = (theta[9 + 2 * 2], theta[10 + 2 * 2]);
    w[layout.state(t)] = ox;
    w[layout.state(t) + 1] = oy + 0.05;
    nlp.constraints(&w, &mut g);
    let row = 366 + (t - 1) * 5 + 2;
    assert!((g[row] - (0.075_f64.powi(2) - 0.05_f64.powi(2))).abs() < 1e-12);
    let (lo, hi) = nlp.g_bounds();
    assert_eq!((lo[row], hi[row]), (f64::NEG_INFINITY, 0.0));
    // Dynamics row of stage t: z_{t+1} - z_t - dt F.
    let row = 6 + 6 * t + 4; // v
    let a = w[layout.state(t) + 5];
    let expected = w[layout.state(t + 1) + 4] - w[layout.state(t) + 4] - 0.5 * a;
    assert!((g[row] - expected).abs() < 1e-12);
}

#[test]
fn rover_bounds_and_cold_start() {
    let mut nlp = Nlp::new(Rover::default()).unwrap();
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(5, 9));
    nlp.set_theta(&theta).unwrap();
    let layout = nlp.layout();
    let (lo, hi) = nlp.w_bounds();
    let half_pi = std::f64::consts::FRAC_PI_2;
    for t in 0..61 {
        let z = layout.state(t);
        assert_eq!((lo[z + 3], hi[z + 3]), (-half_pi, half_pi));
        assert_eq!((lo[z + 4], hi[z + 4]), (0.0, 0.2778));
        assert_eq!((lo[z + 5], hi[z + 5]), (-0.3, 0.3));
        assert!(lo[z].is_infinite() && hi[z + 2].is_infinite());
    }
    let u = layout.control(7);
    assert_eq!((lo[u], hi[u], lo[u + 1], hi[u + 1]), (-half_pi, half_pi, -0.3, 0.3));

    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    assert_eq!(&w[..6], &theta[..6]);
    let d = (theta[6] - theta[0]).hypot(theta[7] - theta[1]);
    let z30 = &w[layout.states(30)];
    assert!((z30[0] - (theta[0] + theta[6]) / 2.0).abs() < 1e-12);
    assert!((z30[2] - (theta[2] + theta[8]) / 2.0).abs() < 1e-12);
    assert_eq!((z30[3], z30[5]), (0.0, 0.0));
    assert!((z30[4] - d / 30.0).abs() < 1e-15);
    assert!((0..60).all(|t| w[layout.controls(t)] == [0.0, 0.0]));
}

#[test]
fn rover_sampling_follows_spec() {
    let rover = Rover::default();
    for i in 0..2000 {
        let th = rover.sample_theta(&mut Sampler::for_sample(11, i));
        assert_eq!(th.len(), 19);
        let (x0, y0, xi0, delta0, v0, a0) = (th[0], th[1], th[2], th[3], th[4], th[5]);
        assert!(x0.abs() <= 1.0 && y0.abs() <= 1.0 && xi0.abs() <= std::f64::consts::PI);
        assert!(delta0.abs() <= 0.2 && (0.0..=0.2778).contains(&v0) && a0.abs() <= 0.1);
        let v1 = v0 + 0.5 * a0;
        assert!((-1e-12..=0.2778 + 1e-12).contains(&v1), "v1 = {v1}");
        let d = (th[6] - x0).hypot(th[7] - y0);
        assert!((3.0..=6.0).contains(&d));
        let beta = (th[7] - y0).atan2(th[6] - x0);
        let off =
            (beta - xi0 + 3.0 * std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        assert!(off.abs() <= std::f64::consts::FRAC_PI_4 + 1e-9);
        for k in 0..5 {
            let (ox, oy) = (th[9 + 2 * k] - x0, th[10 + 2 * k] - y0);
            let along = ox * beta.cos() + oy * beta.sin();
            let cross = -ox * beta.sin() + oy * beta.cos();
            assert!(along >= 0.15 * d - 1e-9 && along <= 0.85 * d + 1e-9 && cross.abs() <= 0.3 + 1e-9);
        }
    }
    // A pure function of (seed, index).
    assert_eq!(
        rover.sample_theta(&mut Sampler::for_sample(4, 17)),
        rover.sample_theta(&mut Sampler::for_sample(4, 17))
    );
}

#[test]
fn pdg_bounds_sampling_and_cold_start() {
    let mut nlp = Nlp::new(Pdg::default()).unwrap();
    let layout = nlp.layout();
    let (lo, hi) = nlp.w_bounds();
    for t in 0..21 {
        let z = layout.state(t);
        assert_eq!(lo[z + 6], 2200.0);
        assert_eq!(lo[z + 2], if t < 20 { 0.0 } else { f64::NEG_INFINITY });
        if t < 20 {
            let u = layout.control(t);
            assert!((u..u + 3).all(|j| lo[j] == -48e3 && hi[j] == 48e3));
        }
    }
    let (glo, ghi) = nlp.g_bounds();
    assert_eq!((glo[147], ghi[147]), (f64::NEG_INFINITY, 1.0));
    assert_eq!((glo[168], ghi[168]), ((18.0_f64 / 48.0).powi(2), 1.0));

    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(2, 0));
    let ranges = [
        (-2500.0, 2500.0),
        (-2500.0, 2500.0),
        (500.0, 2000.0),
        (-80.0, 80.0),
        (-80.0, 80.0),
        (-100.0, 0.0),
        (2200.0, 6600.0),
    ];
    assert!(theta.iter().zip(ranges).all(|(x, (a, b))| (a..b).contains(x)));
    nlp.set_theta(&theta).unwrap();
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    assert_eq!(&w[..7], &theta[..]);
    assert!(w[layout.states(20)][..6].iter().all(|&x| x == 0.0));
    assert!((w[layout.state(10)] - theta[0] / 2.0).abs() < 1e-9);
    assert!((0..20).all(|t| w[layout.controls(t)] == [0.0, 0.0, 33e3]));
    // The mass follows the cold thrust exactly: the mass dynamics rows are satisfied.
    let mut g = vec![0.0; nlp.n_g()];
    nlp.constraints(&w, &mut g);
    assert!((0..20).all(|t| g[7 + 7 * t + 6].abs() < 1e-9));
}

fn rollout_satisfies_dynamics<P: Ocp>(problem: P) {
    let mut nlp = Nlp::new(problem).unwrap();
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(8, 1));
    nlp.set_theta(&theta).unwrap();
    let layout = nlp.layout();
    let (lo, hi) = nlp.w_bounds();
    let mut rng = Sampler::for_sample(8, 2);
    // Controls up to twice their bounds: the rollout must clip them.
    let controls: Vec<f64> =
        (0..layout.intervals()).flat_map(|t| layout.controls(t)).map(|j| 2.0 * rng.uniform(lo[j], hi[j])).collect();
    let mut w = vec![0.0; nlp.n_w()];
    nlp.rollout(&controls, &mut w);
    let mut g = vec![0.0; nlp.n_g()];
    nlp.constraints(&w, &mut g);
    let dynamics = nlp.blocks().iter().filter(|b| matches!(b.kind, BlockKind::InitialState | BlockKind::Dynamics));
    for b in dynamics {
        for i in b.row_range() {
            assert!(g[i].abs() <= 1e-9 * (1.0 + w.iter().fold(0.0_f64, |m, x| m.max(x.abs()))), "row {i}: {}", g[i]);
        }
    }
    for t in 0..layout.intervals() {
        for j in layout.controls(t) {
            assert!(w[j] >= lo[j] && w[j] <= hi[j]);
        }
    }
}

#[test]
fn rollout_clips_controls_and_meets_the_dynamics() {
    rollout_satisfies_dynamics(Rover::default());
    rollout_satisfies_dynamics(Pdg::default());
}

#[test]
fn lagrangian_and_metrics_at_a_simple_point() {
    let mut nlp = Nlp::new(Rover::default()).unwrap();
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(1, 1));
    nlp.set_theta(&theta).unwrap();
    let mut scratch = nlp.scratch();
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    let zeros_g = vec![0.0; nlp.n_g()];
    let zeros_w = vec![0.0; nlp.n_w()];
    // Zero multipliers: L = f.
    assert_eq!(nlp.lagrangian(&w, &zeros_g, &zeros_w, &mut scratch), nlp.objective(&w));
    // A multiplier on an inactive upper-bounded row adds lambda (g - g_U).
    let mut lambda = zeros_g.clone();
    lambda[400] = 2.0;
    let mut g = vec![0.0; nlp.n_g()];
    nlp.constraints(&w, &mut g);
    let l = nlp.lagrangian(&w, &lambda, &zeros_w, &mut scratch);
    assert!((l - (nlp.objective(&w) + 2.0 * g[400])).abs() < 1e-12);
    // Wrong-signed obstacle multiplier: one of 300 one-sided inequalities.
    lambda[400] = -1.0;
    let signs = nlp.dual_signs(&lambda, &zeros_w);
    assert_eq!((signs.checked, signs.wrong), (300, 1));
    // The cold start violates the speed bound nowhere but may cross obstacles.
    let v = nlp.violations(&w, &mut scratch);
    assert_eq!(v.checked, 303 + 3 * 61 + 2 * 60);
    let crossing = (366..666).filter(|&i| g[i] > 1e-6).count();
    assert_eq!(v.violated, crossing);
}

#[test]
fn infeasibility_is_found_where_a_necessary_condition_fails_and_only_there() {
    let pdg = Pdg::default();
    let nlp = Nlp::new(pdg.clone()).unwrap();
    let p = &pdg.params;
    let burn = p.final_time * p.thrust_min / (p.isp * p.g0);
    assert!((burn - 244.7).abs() < 0.1, "{burn}");
    let theta = |fuel: f64| vec![300.0, -200.0, 1500.0, 10.0, -5.0, -40.0, p.dry_mass + fuel];
    // Short of the minimum burn by more than the margin: infeasible, and said why.
    let why = nlp.infeasibility(&theta(burn - 5.0)).expect("short of fuel");
    assert!(why.contains("propellant"), "{why}");
    // Within the margin, or with enough fuel: no verdict.
    assert_eq!(nlp.infeasibility(&theta(burn - 0.5 * toast_planner::FUEL_MARGIN_KG)), None);
    assert_eq!(nlp.infeasibility(&theta(burn + 100.0)), None);
    // An initial state outside the bounds of node 0 (below the ground).
    let mut under = theta(burn + 100.0);
    under[2] = -50.0;
    assert!(nlp.infeasibility(&under).unwrap().contains("r_z"), "{:?}", nlp.infeasibility(&under));
    // Sampled rover instances start inside their bounds, and the rover knows no other condition.
    let rover = Nlp::new(Rover::default()).unwrap();
    for i in 0..50 {
        let theta = Rover::default().sample_theta(&mut Sampler::for_sample(3, i));
        assert_eq!(rover.infeasibility(&theta), None, "draw {i}");
    }
}
