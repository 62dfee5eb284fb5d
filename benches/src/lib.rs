//! # toast-benches: benchmarks of toast-rt
//!
//! * `benches/derivatives.rs` (criterion): one evaluation of the objective gradient,
//!   the constraint Jacobian and the Lagrangian Hessian for each problem, together and
//!   apart.
//! * `benches/solve.rs` (criterion): a full IPOPT solve, cold and warm-started from the
//!   optimum, through the reusable [`toast_solver::Solver`].
//! * `casadi/`: an independent CasADi implementation of the SPEC and the script that
//!   compares statuses, costs and IPOPT times with `toast-solver` in one run.
//!
//! Every benchmark runs on one thread and prints the number of cores the process may
//! use, so that results from different machines can be told apart.
#![forbid(unsafe_code)]

use toast_planner::{Nlp, Ocp, Sampler};

/// Prints the cores this process may run on (its CPU affinity), once per benchmark binary.
pub fn print_cores(benchmark: &str) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    eprintln!("{benchmark}: single-threaded, on a machine where this process may use {cores} core(s)");
}

/// A point of `nlp` near the cold start of sample `index`: every variable moved by a few
/// percent of its range, so that no derivative is evaluated at a special point.
pub fn typical_point<P: Ocp>(nlp: &mut Nlp<P>, index: u64) -> Vec<f64> {
    let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(1, index));
    nlp.set_theta(&theta).expect("a sampled theta is valid");
    let mut w = vec![0.0; nlp.n_w()];
    nlp.cold_start(&mut w);
    let mut rng = Sampler::for_sample(2, index);
    let (lo, hi) = nlp.w_bounds();
    for j in 0..w.len() {
        let scale =
            if lo[j].is_finite() && hi[j].is_finite() { 0.1 * (hi[j] - lo[j]) } else { 0.02 * w[j].abs().max(1.0) };
        w[j] = (w[j] + rng.uniform(-scale, scale)).clamp(lo[j], hi[j]);
    }
    w
}
