//! The resident memory of one solver over many solves of varied hardness, as a serving
//! lane meets them: for each draw of a seed, a cold solve, a warm solve of the next
//! draw from this one's answer (a start far from its optimum: the restoration phase now
//! and then), and a warm solve stopped after a few iterations (a budget running out).
//! Prints every solve after which the process's VmRSS rose by more than 16 kB, with
//! what that solve was, and the total rise after the first `settle` solves. Memory, not
//! time: the machine's load does not change it.
//!
//!     target/release/examples/memory_loop [draws 600] [settle 60] [seed 11] [purge]
//!
//! Like `toast-solver`, it makes mimalloc keep the pages it frees
//! (`toast_shared::allocator`); `purge` leaves mimalloc's default (freed pages returned
//! to the kernel after 10 ms), the resident memory then climbing in steps.
use toast_planner::{Ocp, Rover, Sampler};
use toast_solver::{Solver, SolverOptions, WarmStart};

/// The serving solver's allocator (solver/src/main.rs), IPOPT's allocations included.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn rss_kb() -> u64 {
    toast_shared::process::resident_kb().unwrap_or(0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let draws: usize = args.next().map_or(Ok(600), |a| a.parse())?;
    let settle: usize = args.next().map_or(Ok(60), |a| a.parse())?;
    let seed: u64 = args.next().map_or(Ok(11), |a| a.parse())?;
    if args.next().as_deref() != Some("purge") {
        println!("freed pages: {:?}", toast_shared::allocator::keep_freed_pages());
        println!("transparent huge pages off: {:?}", toast_shared::allocator::no_transparent_huge_pages());
    }
    let problem = Rover::default();
    let thetas: Vec<Vec<f64>> =
        (0..=draws).map(|i| problem.sample_theta(&mut Sampler::for_sample(seed, i as u64))).collect();
    let options = SolverOptions::default();
    let max_iter = options.max_iter;
    let mut solver = Solver::new(problem, options)?;
    let mut last = rss_kb();
    let mut at_settle = None;
    let mut solves = 0usize;
    let mut kkt = toast_kkt::stats::Counters::now();
    let mut report = |what: &str, i: usize, s: &toast_solver::Solution, solves: usize| {
        let now = rss_kb();
        let counted = toast_kkt::stats::Counters::now();
        let d = counted.since(&kkt);
        let new_structures = d.analyses.saturating_sub(d.analysis_hits);
        kkt = counted;
        if now > last + 16 {
            println!(
                "solve {solves:5} ({what} of draw {i}): {} after {} iterations, {new_structures} structures analyzed: VmRSS {last} -> {now} kB (+{})",
                s.status.name(),
                s.iterations,
                now - last
            );
        }
        last = now;
    };
    for i in 0..draws {
        let cold = solver.solve_cold(&thetas[i])?.clone();
        solves += 1;
        report("cold", i, &cold, solves);
        let far = solver.solve_warm(&thetas[i + 1], WarmStart::from_solution(&cold))?.clone();
        solves += 1;
        report("warm from the previous draw", i + 1, &far, solves);
        solver.set_max_iter(3)?;
        let cut = solver.solve_warm(&thetas[i + 1], WarmStart::from_solution(&cold))?.clone();
        solver.set_max_iter(max_iter)?;
        solves += 1;
        report("warm stopped at 3 iterations", i + 1, &cut, solves);
        if i + 1 == settle {
            at_settle = Some(rss_kb());
        }
    }
    let end = rss_kb();
    match at_settle {
        Some(s) => println!(
            "{solves} solves; VmRSS after {settle} draws {s} kB, at the end {end} kB ({:+} kB)",
            end as i64 - s as i64
        ),
        None => println!("{solves} solves; VmRSS at the end {end} kB"),
    }
    Ok(())
}
