//! One evaluation of gradient + Jacobian + Hessian (what IPOPT asks per iteration), per
//! problem, and each part alone; and the merit of one candidate warm start (what the
//! selecting predictor computes per candidate, its multiplier correction included).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use toast_benches::{print_cores, typical_point};
use toast_planner::{Nlp, Ocp, Pdg, Rover, Sampler};

fn bench_problem<P: Ocp>(c: &mut Criterion, problem: P) {
    let name = problem.name();
    let mut nlp = Nlp::new(problem).expect("the SPEC problems transcribe");
    let w = typical_point(&mut nlp, 0);
    let mut rng = Sampler::for_sample(3, 0);
    let lambda: Vec<f64> = (0..nlp.n_g()).map(|_| rng.uniform(-1.0, 1.0)).collect();
    let mut grad = vec![0.0; nlp.n_w()];
    let mut g = vec![0.0; nlp.n_g()];
    let mut jac = vec![0.0; nlp.jacobian_nnz()];
    let mut hess = vec![0.0; nlp.hessian_nnz()];
    let mut group = c.benchmark_group(name);
    group.bench_function("gradient+jacobian+hessian", |b| {
        b.iter(|| {
            nlp.objective_gradient(black_box(&w), &mut grad);
            nlp.jacobian_values(black_box(&w), &mut jac);
            nlp.hessian_values(black_box(&w), 1.0, black_box(&lambda), &mut hess);
        })
    });
    group.bench_function("objective+constraints", |b| {
        b.iter(|| {
            black_box(nlp.objective(black_box(&w)));
            nlp.constraints(black_box(&w), &mut g);
        })
    });
    group.bench_function("gradient", |b| b.iter(|| nlp.objective_gradient(black_box(&w), &mut grad)));
    group.bench_function("jacobian", |b| b.iter(|| nlp.jacobian_values(black_box(&w), &mut jac)));
    group.bench_function("hessian", |b| {
        b.iter(|| nlp.hessian_values(black_box(&w), 1.0, black_box(&lambda), &mut hess))
    });
    let (mut scratch, mut work, nu) = (nlp.scratch(), nlp.merit_work(), vec![0.0; nlp.n_w()]);
    group.bench_function("merit", |b| {
        b.iter(|| black_box(nlp.merit(black_box(&w), black_box(&lambda), &nu, &mut scratch, &mut work)))
    });
    group.finish();
}

fn derivatives(c: &mut Criterion) {
    print_cores("derivatives");
    bench_problem(c, Rover::default());
    bench_problem(c, Pdg::default());
}

criterion_group!(benches, derivatives);
criterion_main!(benches);
