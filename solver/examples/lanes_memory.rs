//! The resident memory of the solver process's two lanes: two solvers, each on a thread
//! of its own as `SolveServer` runs them, solving mixes of the serving's solves (warm
//! from the lane's last answer, mostly; now and then a cold solve, a solve stopped
//! after 3 iterations, a warm start far from its optimum; PDG draws are often
//! infeasible, whose solves end in IPOPT's restoration phase). Prints each solve after
//! which the process's VmRSS passed its highest value by more than 16 kB (which lane,
//! what solve), then the rise after the lanes' first `settle` solves each.
//!
//!     target/release/examples/lanes_memory [rover|pdg] [solves 1500] [settle 50] [seed 11]
//!
//! `MIMALLOC_PURGE_DELAY` (0: freed pages go back
//! to the kernel at once) shows what is live rather than kept: a leak grows under
//! either setting, a high-water mark only with freed pages kept.
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use toast_planner::{Ocp, Pdg, Rover, Sampler};
use toast_solver::{Solver, SolverOptions, WarmStart};

/// The serving solver's allocator (solver/src/main.rs), IPOPT's allocations included.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn rss_kb() -> u64 {
    toast_shared::process::resident_kb().unwrap_or(0)
}

/// splitmix64: which solve comes next.
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

struct Lane {
    index: usize,
    solves: usize,
    settle: usize,
    seed: u64,
    high: Arc<AtomicU64>,
}

fn lane<P: Ocp + Clone>(problem: P, l: Lane) -> Result<(u64, String), String> {
    let options = SolverOptions::default();
    let max_iter = options.max_iter;
    let mut solver = Solver::new(problem.clone(), options).map_err(|e| e.to_string())?;
    let theta = |k: usize| problem.sample_theta(&mut Sampler::for_sample(l.seed, (l.index * 1_000_000 + k) as u64));
    let mut rng = l.seed ^ (l.index as u64 + 1).wrapping_mul(0x1234_5678_9abc_def1);
    let mut last = solver.solve_cold(&theta(0)).map_err(|e| e.to_string())?.clone();
    let mut far = last.clone();
    let mut at_settle = 0;
    let mut kinds = [0usize; 4];
    for k in 1..l.solves {
        let t = theta(k);
        let pick = next(&mut rng) % 100;
        let (kind, s) = match pick {
            0..=2 => (0, solver.solve_cold(&t).cloned()),
            3..=5 => {
                solver.set_max_iter(3).map_err(|e| e.to_string())?;
                let s = solver.solve_warm(&t, WarmStart::from_solution(&last)).cloned();
                solver.set_max_iter(max_iter).map_err(|e| e.to_string())?;
                (1, s)
            }
            6..=8 => (2, solver.solve_warm(&t, WarmStart::from_solution(&far)).cloned()),
            _ => (3, solver.solve_warm(&t, WarmStart::from_solution(&last)).cloned()),
        };
        kinds[kind] += 1;
        let s = s.map_err(|e| e.to_string())?;
        if s.status.is_success() {
            if k % 97 == 0 {
                far = last.clone();
            }
            last = s.clone();
        }
        let now = rss_kb();
        let high = l.high.fetch_max(now, Ordering::AcqRel);
        if now > high + 16 {
            println!(
                "lane {} solve {k:5} ({}): {} after {} iterations ({} in restoration): VmRSS {high} -> {now} kB (+{})",
                l.index,
                ["cold", "warm stopped at 3 iterations", "warm from a far start", "warm from its last answer"][kind],
                s.status.name(),
                s.iterations,
                s.work.restoration_iterations,
                now - high
            );
        }
        if k == l.settle {
            at_settle = now;
        }
    }
    Ok((at_settle, format!("cold {}, stopped {}, far {}, warm {}", kinds[0], kinds[1], kinds[2], kinds[3])))
}

fn run<P: Ocp + Clone + Send + 'static>(problem: P, args: &[String]) -> Result<(), Box<dyn std::error::Error>> {
    let solves: usize = args.get(1).map_or(Ok(1500), |a| a.parse())?;
    let settle: usize = args.get(2).map_or(Ok(50), |a| a.parse())?;
    let seed: u64 = args.get(3).map_or(Ok(11), |a| a.parse())?;
    println!(
        "freed pages: {:?} (MIMALLOC_PURGE_DELAY {:?})",
        toast_shared::allocator::keep_freed_pages(),
        std::env::var("MIMALLOC_PURGE_DELAY").ok()
    );
    // As toast-solver does (solver/src/cli/mod.rs).
    println!("transparent huge pages off: {:?}", toast_shared::allocator::no_transparent_huge_pages());
    let high = Arc::new(AtomicU64::new(rss_kb()));
    let started = std::time::Instant::now();
    let lanes: Vec<_> = (0..2)
        .map(|index| {
            let (problem, high) = (problem.clone(), high.clone());
            std::thread::spawn(move || lane(problem, Lane { index, solves, settle, seed, high }))
        })
        .collect();
    let mut settled = 0;
    for (i, t) in lanes.into_iter().enumerate() {
        let (at, kinds) = t.join().map_err(|_| "a lane panicked")??;
        println!("lane {i}: {kinds}; VmRSS after its solve {settle}: {at} kB");
        settled = settled.max(at);
    }
    let end = rss_kb();
    println!(
        "{} solves a lane in {:.1} s; VmRSS after the lanes' solve {settle} {settled} kB, at the end {end} kB ({:+} kB), highest {} kB",
        solves,
        started.elapsed().as_secs_f64(),
        end as i64 - settled as i64,
        high.load(Ordering::Acquire)
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map_or("rover", String::as_str) {
        "rover" => run(Rover::default(), &args),
        "pdg" => run(Pdg::default(), &args),
        other => Err(format!("unknown problem {other}: rover or pdg").into()),
    }
}
