//! Canonical frames are exact symmetries: cost, Lagrangian, its gradient's norm,
//! constraint violations and rollouts are the same in the world and in the frame.

use toast_planner::frame::PointMut;
use toast_planner::{Nlp, Ocp, Pdg, Rover, Sampler};

/// `free_controls`: zero the bound multipliers of the controls (PDG: its thrust
/// component bounds are implied by the norm bound and inactive at any optimum, but not
/// rotation invariant).
fn check<P: Ocp + Clone>(problem: P, seed: u64, scale: f64, free_controls: bool) {
    let mut world = Nlp::new(problem.clone()).unwrap();
    let mut canon = Nlp::new(problem).unwrap();
    let mut rng = Sampler::for_sample(seed, 7);
    for sample in 0..5 {
        let theta = world.problem().sample_theta(&mut rng);
        world.set_theta(&theta).unwrap();
        // The canonical frame, and the same with the other reflection: both symmetries.
        let canonical = world.problem().frame(&theta);
        for frame in [canonical, canonical.mirrored()] {
            assert!(!frame.is_identity());
            let mut theta_c = theta.clone();
            world.problem().move_theta(&frame, &mut theta_c, true);
            canon.set_theta(&theta_c).unwrap();

            // A point off the optimum: the rollout of a perturbed cold start, random duals.
            let mut w = vec![0.0; world.n_w()];
            world.cold_start(&mut w);
            let (lo, hi) = world.w_bounds();
            for (j, x) in w.iter_mut().enumerate() {
                let span = if (hi[j] - lo[j]).is_finite() { hi[j] - lo[j] } else { scale };
                *x = (*x + 0.05 * span * rng.uniform(-1.0, 1.0)).clamp(lo[j] + 1e-3 * span, hi[j] - 1e-3 * span);
            }
            world.rollout_in_place(&mut w);
            let lambda: Vec<f64> = (0..world.n_g()).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let mut nu: Vec<f64> = (0..world.n_w()).map(|_| rng.uniform(-1.0, 1.0)).collect();
            if free_controls {
                let layout = world.layout();
                for t in 0..layout.intervals() {
                    nu[layout.controls(t)].fill(0.0);
                }
            }
            let (mut wc, mut lc, mut nc) = (w.clone(), lambda.clone(), nu.clone());
            world.problem().move_point(&frame, PointMut { w: &mut wc, lambda: &mut lc, nu: &mut nc }, true);

            let close = |a: f64, b: f64, what: &str| {
                assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "sample {sample} {what}: world {a} frame {b}");
            };
            close(world.objective(&w), canon.objective(&wc), "cost");
            let (mut s1, mut s2) = (world.scratch(), canon.scratch());
            close(world.lagrangian(&w, &lambda, &nu, &mut s1), canon.lagrangian(&wc, &lc, &nc, &mut s2), "Lagrangian");
            let (mut g1, mut g2) = (vec![0.0; world.n_w()], vec![0.0; world.n_w()]);
            world.lagrangian_gradient(&w, &lambda, &nu, &mut s1, &mut g1);
            canon.lagrangian_gradient(&wc, &lc, &nc, &mut s2, &mut g2);
            let norm = |g: &[f64]| g.iter().map(|x| x * x).sum::<f64>().sqrt();
            close(norm(&g1), norm(&g2), "|grad L|");
            // Violations by row (the AD) are not rotation invariant; their 2-norm is.
            let violation = |nlp: &Nlp<P>, w: &[f64]| {
                let mut g = vec![0.0; nlp.n_g()];
                nlp.constraints(w, &mut g);
                let (lo, hi) = nlp.g_bounds();
                g.iter().zip(lo.iter().zip(hi)).map(|(&x, (&l, &h))| (x - x.clamp(l, h)).powi(2)).sum::<f64>().sqrt()
            };
            close(violation(&world, &w), violation(&canon, &wc), "violation");
            assert_eq!(world.violations(&w, &mut s1).checked, canon.violations(&wc, &mut s2).checked);

            // The frame's rollout of the same controls is the moved world rollout.
            let mut rolled = wc.clone();
            canon.rollout_in_place(&mut rolled);
            for (a, b) in rolled.iter().zip(&wc) {
                assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()), "rollout differs: {a} vs {b}");
            }

            // And back.
            world.problem().move_point(&frame, PointMut { w: &mut wc, lambda: &mut lc, nu: &mut nc }, false);
            world.problem().move_theta(&frame, &mut theta_c, false);
            for (a, b) in wc
                .iter()
                .zip(&w)
                .chain(lc.iter().zip(&lambda))
                .chain(nc.iter().zip(&nu))
                .chain(theta_c.iter().zip(&theta))
            {
                assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "round trip: {a} vs {b}");
            }
        }
    }
}

#[test]
fn rover_frame_is_a_symmetry() {
    check(Rover::default(), 1, 1.0, false);
}

#[test]
fn pdg_frame_is_a_symmetry() {
    check(Pdg::default(), 2, 100.0, true);
}

#[test]
fn rover_frame_starts_at_the_origin_with_obstacles_in_order() {
    let rover = Rover::default();
    let mut theta = rover.sample_theta(&mut Sampler::for_sample(5, 0));
    let f = rover.frame(&theta);
    rover.move_theta(&f, &mut theta, true);
    assert!(theta[0].abs() < 1e-12 && theta[1].abs() < 1e-12 && theta[2].abs() < 1e-12);
    let along: Vec<f64> = (0..5).map(|i| theta[9 + 2 * i]).collect();
    assert!(along.windows(2).all(|p| p[0] <= p[1]), "{along:?}");
}
