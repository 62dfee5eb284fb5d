//! Full IPOPT solves through the reusable solver: cold from the SPEC's cold start, and
//! warm from the cold optimum (the floor of what any warm start can reach).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use toast_benches::print_cores;
use toast_planner::{Ocp, Pdg, Rover, Sampler};
use toast_solver::{Solver, SolverOptions, WarmStart};

fn bench_problem<P: Ocp + Clone>(c: &mut Criterion, problem: P, index: u64) {
    let name = problem.name();
    let theta = problem.sample_theta(&mut Sampler::for_sample(7, index));
    let mut solver = Solver::new(problem, SolverOptions::default()).expect("solver builds");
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
}

fn solve(c: &mut Criterion) {
    print_cores("solve");
    bench_problem(c, Rover::default(), 1);
    // Sample 0 of seed 7 is one of the feasible landings.
    bench_problem(c, Pdg::default(), 0);
}

criterion_group!(benches, solve);
criterion_main!(benches);
