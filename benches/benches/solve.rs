//! Full IPOPT solves through the reusable solver: cold from the SPEC's cold start, and
//! warm from the cold optimum (the floor of what any warm start can reach); and what a
//! solve costs before its first iteration: the same warm solve stopped at iteration 0
//! (IPOPT's set-up per solve, the initial evaluations and one convergence test) and at
//! iteration 1 (set-up plus one iteration: what a converged MPC cycle costs at least),
//! by a solver that has solved before as a serving one has (so on the structure it
//! kept), and with `fresh-setup` by one that sets IPOPT up for every solve.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use toast_benches::print_cores;
use toast_planner::{Ocp, Pdg, Rover, Sampler};
use toast_solver::{Solver, SolverOptions, WarmStart};

fn bench_problem<P: Ocp + Clone>(c: &mut Criterion, problem: P, index: u64) {
    let name = problem.name();
    let theta = problem.sample_theta(&mut Sampler::for_sample(7, index));
    let mut solver = Solver::new(problem.clone(), SolverOptions::default()).expect("solver builds");
    let optimum = solver.solve_cold(&theta).expect("theta is valid").clone();
    assert!(optimum.status.is_success(), "{name}: sample {index} does not solve: {}", optimum.status);
    let mut group = c.benchmark_group(format!("{name}-solve"));
    group.sample_size(20);
    group.bench_function("cold", |b| b.iter(|| black_box(solver.solve_cold(black_box(&theta)).unwrap().iterations)));
    group.bench_function("warm-from-optimum", |b| {
        b.iter(|| {
            black_box(solver.solve_warm(black_box(&theta), WarmStart::from_solution(&optimum)).unwrap().iterations)
        })
    });
    group.finish();
    let mut group = c.benchmark_group(format!("{name}-per-solve"));
    group.sample_size(50);
    for (setup, keep_structure) in [("", true), ("-fresh-setup", false)] {
        for max_iter in [0, 1] {
            let options = SolverOptions { keep_structure, ..SolverOptions::default() };
            let mut stopped = Solver::new(problem.clone(), options).expect("solver builds");
            stopped.solve_cold(&theta).expect("theta is valid");
            stopped.set_max_iter(max_iter).expect("IPOPT takes max_iter");
            let it = stopped.solve_warm(&theta, WarmStart::from_solution(&optimum)).expect("theta is valid").iterations;
            eprintln!("{name}: a warm solve from the optimum under max_iter {max_iter}{setup} ran {it} iteration(s)");
            group.bench_function(format!("warm-from-optimum-max-iter-{max_iter}{setup}"), |b| {
                b.iter(|| {
                    black_box(
                        stopped.solve_warm(black_box(&theta), WarmStart::from_solution(&optimum)).unwrap().iterations,
                    )
                })
            });
        }
    }
    group.finish();
}

fn solve(c: &mut Criterion) {
    print_cores("solve");
    bench_problem(c, Rover::default(), 1);
    // Sample 0 of seed 7 is one of the feasible landings.
    bench_problem(c, Pdg::default(), 0);
}

criterion_group!(benches, solve);
criterion_main!(benches);
