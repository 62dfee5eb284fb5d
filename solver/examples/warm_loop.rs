//! Repeated warm solves of one rover instance from its own optimum, by a solver that has
//! solved before (as a serving one has): a driver for instruction counts of what a solve
//! costs besides its iterations, which do not depend on the machine's load:
//!
//!     valgrind --tool=callgrind --toggle-collect='*solve_warm*' \
//!         target/release/examples/warm_loop 300 0 [fresh]
//!
//! Arguments: solves (200), max_iter (0), `fresh` to set IPOPT up for every solve.
use toast_planner::{Ocp, Rover, Sampler};
use toast_solver::{Solver, SolverOptions, WarmStart};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let solves: usize = args.next().map_or(Ok(200), |a| a.parse())?;
    let max_iter: u32 = args.next().map_or(Ok(0), |a| a.parse())?;
    let keep_structure = args.next().as_deref() != Some("fresh");
    let problem = Rover::default();
    let theta = problem.sample_theta(&mut Sampler::for_sample(7, 1));
    let mut solver = Solver::new(problem, SolverOptions { keep_structure, ..SolverOptions::default() })?;
    let optimum = solver.solve_cold(&theta)?.clone();
    solver.set_max_iter(max_iter)?;
    let started = std::time::Instant::now();
    let mut iterations = 0;
    for _ in 0..solves {
        iterations += solver.solve_warm(&theta, WarmStart::from_solution(&optimum))?.iterations;
    }
    let each = started.elapsed().as_secs_f64() * 1e6 / solves as f64;
    eprintln!(
        "{solves} warm solves, {iterations} iterations, {each:.1} us each, kept structure: {}",
        solver.kept_structure()
    );
    Ok(())
}
