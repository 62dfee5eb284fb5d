//! Steady MPC cycles in one process, without the pipeline: the plant (the problem's own
//! step, no noise, no events) follows each cycle's plan; each cycle is solved from the
//! last one's shifted primal-dual solution under several warm-start variants, the plan
//! followed always that of the first variant. Prints the iterations per cycle and
//! variant: what a steady cycle costs and which settings change it.
//!
//! cargo run --release -p toast-lab --example steady_cycles -- PROBLEM SEED CYCLES
//! (rendezvous, rover or pdg; defaults rendezvous 7 40). `EXTRA=name=value,...` adds a
//! variant per IPOPT option; `BLOCKS=1` prints each cycle's shifted start (its cost,
//! KKT errors and largest stationarity entries); `PRINT_CYCLE=K` prints IPOPT's log of
//! cycle K from the shift with its last interval coasting. Outputs of 2026-12-24:
//! docs/results/closed-loop/steady-cycles/ (docs/closed-loop.md).

use toast_planner::problems::{Rendezvous, RendezvousParams};
use toast_planner::{Nlp, Ocp, Pdg, Rover, Sampler};
use toast_solver::{Solution, Solver, SolverOptions, WarmStart};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let problem = args.get(1).map_or("rendezvous", String::as_str);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(7);
    let cycles: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(40);
    let done = match problem {
        "rendezvous" => study(Rendezvous::new(RendezvousParams::default()), seed, cycles),
        "rover" => study(Rover::default(), seed, cycles),
        "pdg" => study(Pdg::default(), seed, cycles),
        other => Err(format!("unknown problem {other} (rendezvous, rover or pdg)")),
    };
    if let Err(e) = done {
        eprintln!("steady_cycles: {e}");
        std::process::exit(1);
    }
}

/// The warm-start variants: a name, the solver options, how the shifted point is edited.
fn variants() -> Vec<(String, SolverOptions, Edit)> {
    let base = SolverOptions::default();
    let with = |f: &dyn Fn(&mut SolverOptions)| {
        let mut o = base.clone();
        f(&mut o);
        o
    };
    let mut v: Vec<(String, SolverOptions, Edit)> = vec![("shift (default)".into(), base.clone(), Edit::None)];
    v.push(("shift, last control zero".into(), base.clone(), Edit::ZeroLast));
    v.push(("shift, safe last".into(), base.clone(), Edit::SafeLast));
    v.push(("stretch".into(), base.clone(), Edit::Stretch));
    v.push(("shift0, mumps".into(), with(&|o| o.linear_solver = "mumps".into()), Edit::ZeroLast));
    for (name, value) in std::env::var("EXTRA").unwrap_or_default().split(',').filter_map(|kv| kv.split_once('=')) {
        let (name, value) = (name.to_string(), value.to_string());
        let mut o = base.clone();
        o.extra.push((name.clone(), value.clone()));
        v.push((format!("shift0, {name} {value}"), o, Edit::ZeroLast));
    }
    for mu in [1e-9, 1e-8, 1e-4, 1e-3, 1e-2] {
        v.push((format!("shift, mu_init {mu:e}"), with(&|o| o.warm.mu_init = mu), Edit::None));
    }
    v.push((
        "shift, push 1e-5".into(),
        with(&|o| {
            o.warm.bound_push = 1e-5;
            o.warm.bound_frac = 1e-5;
            o.warm.slack_bound_push = 1e-5;
            o.warm.slack_bound_frac = 1e-5;
            o.warm.mult_bound_push = 1e-5;
        }),
        Edit::None,
    ));
    v.push((
        "shift, mu adaptive".into(),
        with(&|o| o.extra.push(("mu_strategy".into(), "adaptive".into()))),
        Edit::None,
    ));
    v.push(("shift, tol 1e-6".into(), with(&|o| o.tol = 1e-6), Edit::None));
    v
}

#[derive(Clone, Copy)]
enum Edit {
    None,
    ZeroLast,
    SafeLast,
    Stretch,
}

fn study<P: Ocp + Clone>(problem: P, seed: u64, cycles: usize) -> Result<(), String> {
    let mut nlp = Nlp::new(problem.clone()).map_err(|e| e.to_string())?;
    let l = nlp.layout();
    let mut theta = problem.sample_theta(&mut Sampler::for_sample(seed, 0));
    let vs = variants();
    let mut solvers: Vec<Solver<P>> = vs
        .iter()
        .map(|(_, o, _)| Solver::new(problem.clone(), o.clone()))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let mut last: Solution = solvers[0].solve_cold(&theta).map_err(|e| e.to_string())?.clone();
    if !last.status.is_success() {
        return Err(format!("the cold solve of seed {seed} ended {:?}: take another seed", last.status));
    }
    println!("cold: {} iterations, {:?}, cost {:.6}", last.iterations, last.status, last.cost);
    print!("{:>5}", "cycle");
    for (name, _, _) in &vs {
        print!(" | {name:>12.12}");
    }
    println!();
    let mut sums = vec![0usize; vs.len()];
    let mut all: Vec<Vec<usize>> = vec![Vec::new(); vs.len()];
    let (mut w, mut lam, mut nu) = (vec![0.0; nlp.n_w()], vec![0.0; nlp.n_g()], vec![0.0; nlp.n_w()]);
    let mut next = vec![0.0; l.nx];
    for k in 1..=cycles {
        // The plant: the plan's first control from the current state.
        nlp.set_theta(&theta).map_err(|e| e.to_string())?;
        let z0 = theta[..l.nx].to_vec();
        nlp.step(&z0, &last.w[l.controls(0)], &mut next);
        theta[..l.nx].copy_from_slice(&next);
        print!("{k:>5}");
        let mut first: Option<Solution> = None;
        if std::env::var_os("BLOCKS").is_some() {
            nlp.set_theta(&theta).map_err(|e| e.to_string())?;
            nlp.shift(&last.w, &last.lambda, &last.nu, &mut w, &mut lam, &mut nu);
            w[l.controls(l.intervals() - 1)].fill(0.0);
            let mut g = vec![0.0; nlp.n_g()];
            nlp.constraints(&w, &mut g);
            let (lo, hi) = nlp.g_bounds();
            let mut line = String::new();
            for b in nlp.blocks() {
                let worst = b
                    .row_range()
                    .map(|i| (lo[i] - g[i]).max(g[i] - hi[i]).max(0.0))
                    .enumerate()
                    .fold((0, 0.0), |a, (i, v)| if v > a.1 { (i, v) } else { a });
                if worst.1 > 1e-9 {
                    line += &format!(" {}[node {}]={:.2e}", b.name, b.nodes.start + worst.0 / b.rows, worst.1);
                }
            }
            let mut scratch = nlp.scratch();
            let mut r = vec![0.0; nlp.n_w()];
            nlp.lagrangian_gradient(&w, &lam, &nu, &mut scratch, &mut r);
            let mut top: Vec<(usize, f64)> = r.iter().map(|v| v.abs()).enumerate().collect();
            top.sort_by(|a, b| b.1.total_cmp(&a.1));
            let per = l.nx + l.nu;
            let at = |i: usize| {
                let (t, j) = (i / per, i % per);
                if j < l.nx { format!("z{j}@{t}") } else { format!("u{}@{t}", j - l.nx) }
            };
            let tops: Vec<String> = top.iter().take(6).map(|&(i, v)| format!("{}={v:.2e}", at(i))).collect();
            println!("      largest |grad L|: {}", tops.join(" "));
            let k = nlp.kkt(&w, &lam, &nu, &mut scratch);
            println!(
                "      shifted start: cost {:.4}, stationarity {:.2e}, primal {:.2e}, gap {:.2e}; violates:{line}",
                nlp.objective(&w),
                k.stationarity,
                k.primal,
                k.lagrangian_gap
            );
        }
        for (i, (_, _, edit)) in vs.iter().enumerate() {
            match edit {
                Edit::Stretch => nlp.stretch(&last.w, &last.lambda, &last.nu, &mut w, &mut lam, &mut nu),
                _ => nlp.shift(&last.w, &last.lambda, &last.nu, &mut w, &mut lam, &mut nu),
            }
            if let Edit::ZeroLast = edit {
                w[l.controls(l.intervals() - 1)].fill(0.0);
            }
            if let (Edit::SafeLast, Some(m)) = (edit, problem.mission()) {
                let (t, last) = (l.intervals() - 1, l.nodes - 1);
                let z = w[l.states(t)].to_vec();
                let mut u = vec![0.0; l.nu];
                m.safe_control(&theta, &z, &mut u);
                nlp.set_theta(&theta).map_err(|e| e.to_string())?;
                let mut end = vec![0.0; l.nx];
                nlp.step(&z, &u, &mut end);
                w[l.controls(t)].copy_from_slice(&u);
                w[l.states(last)].copy_from_slice(&end);
            }
            let s = solvers[i].solve_warm(&theta, WarmStart { w: &w, lambda: &lam, nu: &nu });
            match s {
                Ok(s) => {
                    sums[i] += s.iterations;
                    all[i].push(s.iterations);
                    print!(" | {:>4} {:>7.4}", s.iterations, s.cost);
                    if i == 0 {
                        first = Some(s.clone());
                    }
                }
                Err(e) => print!(" | err {e}"),
            }
        }
        println!();
        if std::env::var("PRINT_CYCLE").ok().and_then(|c| c.parse::<usize>().ok()) == Some(k) {
            let o = SolverOptions { print_level: 5, ..SolverOptions::default() };
            let mut loud = Solver::new(problem.clone(), o).map_err(|e| e.to_string())?;
            nlp.set_theta(&theta).map_err(|e| e.to_string())?;
            nlp.shift(&last.w, &last.lambda, &last.nu, &mut w, &mut lam, &mut nu);
            w[l.controls(l.intervals() - 1)].fill(0.0);
            if let Ok(s) = loud.solve_warm(&theta, WarmStart { w: &w, lambda: &lam, nu: &nu }) {
                let us: Vec<String> = (0..l.intervals())
                    .map(|t| s.w[l.controls(t)].iter().map(|u| format!("{u:.1}")).collect::<Vec<_>>().join("/"))
                    .collect();
                println!("optimum's controls: {}", us.join(" "));
            }
        }
        match first {
            Some(s) if s.status.is_success() => last = s,
            _ => {
                println!("first variant failed; stop");
                break;
            }
        }
    }
    println!("\nmean and median iterations per cycle:");
    for (((name, _, _), s), a) in vs.iter().zip(&sums).zip(&mut all) {
        a.sort();
        let median = a.get(a.len() / 2).copied().unwrap_or(0);
        println!("  {name:<28} {:.1} {median}", *s as f64 / a.len().max(1) as f64);
    }
    Ok(())
}
