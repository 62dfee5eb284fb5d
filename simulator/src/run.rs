//! The receding-horizon loop.
//!
//! Each cycle: write the current state into `theta`, publish a `ProblemMsg`, wait for
//! the `TrajectoryMsg` of that sequence number until the solver deadline, apply its
//! first control (or, without one, the next control of the last good plan, else the
//! safe command), step the dynamics, record the cycle. The simulator never waits longer
//! than the deadline: a dead solver costs missed cycles, logged, and the loop picks the
//! solver up again when it returns.

use crate::plant::Plant;
use crate::record::CycleRecord;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use toast_planner::{Nlp, Ocp, Sampler};
use toast_shared::clock::{now_ns, since};
use toast_shared::ipc::{self, Receiver, Sender};
use toast_shared::latency::Stages;
use toast_shared::msg::Dims;
use toast_shared::{ProblemMsg, Services, TrajectoryMsg, WarmSource, WarmUsed, read_name};

/// Settings of a run.
#[derive(Debug, Clone)]
pub struct Config {
    /// Service prefix.
    pub prefix: String,
    /// Scenarios per phase.
    pub scenarios: u32,
    /// Seed: scenario `i` starts from the problem's sample `i` of this seed.
    pub seed: u64,
    /// MPC cycles per scenario at most.
    pub cycles: u32,
    /// Cycles per second (None: as fast as the loop goes).
    pub rate: Option<f64>,
    /// How long to wait for a trajectory.
    pub solver_deadline: Duration,
    /// Poll instead of blocking.
    pub spin: bool,
    /// Where records, histograms and phase markers go.
    pub out: PathBuf,
    /// Phases (A/B runs): the scenario set is run this many times; between phases the
    /// simulator waits for `phase-<k>.go` in `out`.
    pub phases: u32,
    /// The plant.
    pub plant: Plant,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] toast_shared::ipc::IpcError),
    /// Files.
    #[error("{0}")]
    Io(String),
    /// Problem setup.
    #[error("{0}")]
    Problem(String),
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |e| RunError::Io(format!("{}: {e}", path.display()))
}

/// IPOPT's `Solve_Succeeded` and `Solved_To_Acceptable_Level` codes: what the solver
/// counts as converged (`toast_solver::SolveStatus::is_success`).
const SOLVED: [i32; 2] = [0, 1];
/// The status of a cycle without a trajectory.
pub const NO_STATUS: i32 = i32::MIN;

const STAGES: [&str; 2] = ["solver->simulator transport", "cycle"];

/// The plan being followed: the last good trajectory (its buffer allocated once) and how
/// many of its controls were applied (`None`: no plan yet in this scenario).
struct Plan {
    w: Vec<f64>,
    used: Option<usize>,
}

/// Runs the configured phases; returns the records (also written to `records.jsonl`).
pub fn run<P: Ocp + Clone>(problem: P, cfg: &Config) -> Result<Vec<CycleRecord>, RunError> {
    let services = Services::new(&cfg.prefix).map_err(RunError::Problem)?;
    let mut nlp = Nlp::new(problem).map_err(|e| RunError::Problem(e.to_string()))?;
    let layout = nlp.layout();
    let (nx, nu) = (layout.nx, layout.nu);
    let dims = Dims::new(nlp.problem().name(), nlp.n_theta(), nlp.n_w(), nlp.n_g())
        .ok_or_else(|| RunError::Problem("no wire code".into()))?;
    std::fs::create_dir_all(&cfg.out).map_err(io(&cfg.out))?;
    let records_path = cfg.out.join("records.jsonl");
    let mut records_file = std::io::BufWriter::new(std::fs::File::create(&records_path).map_err(io(&records_path))?);
    let node = ipc::node("toast-simulator")?;
    let problems = Sender::<ProblemMsg>::open(&node, &services.problem)?;
    let trajectories = Receiver::<TrajectoryMsg>::open(&node, &services.trajectory, cfg.spin)?;
    let mut stages = Stages::new("simulator", &STAGES);
    let (lower, upper) = nlp.w_bounds();
    let (u_lo, u_hi) = (lower[layout.controls(0)].to_vec(), upper[layout.controls(0)].to_vec());
    let dt = nlp.dt();
    let mut records = Vec::new();
    let mut seq = 0u64;
    let mut next = vec![0.0; nx];
    let mut u = vec![0.0; nu];
    let mut plan = Plan { w: vec![0.0; dims.n_w], used: None };
    'phases: for phase in 0..cfg.phases {
        if phase > 0 {
            let done = cfg.out.join(format!("phase-{}.done", phase - 1));
            std::fs::write(&done, "done\n").map_err(io(&done))?;
            let go = cfg.out.join(format!("phase-{phase}.go"));
            eprintln!("toast-simulator: phase {} done; waiting for {}", phase - 1, go.display());
            while !go.exists() {
                if ipc::stop_requested(&node) {
                    break 'phases;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            trajectories.drain()?;
        }
        for scenario in 0..cfg.scenarios {
            let mut theta = nlp.problem().sample_theta(&mut Sampler::for_sample(cfg.seed, scenario as u64));
            let mut noise = Sampler::for_sample(cfg.seed ^ 0x05ee_d0f1_015e, scenario as u64);
            let mut z = theta[..nx].to_vec();
            plan.used = None;
            let mut reached = false;
            let mut step = 0u32;
            while step < cfg.cycles && !reached {
                if ipc::stop_requested(&node) {
                    break 'phases;
                }
                let started = Instant::now();
                theta[..nx].copy_from_slice(&z);
                seq += 1;
                let sent = problems.send(|m| {
                    m.seq = seq;
                    m.problem = dims.problem;
                    m.n_theta = dims.n_theta as u32;
                    m.mpc_step = step;
                    m.scenario = scenario;
                    m.theta[..dims.n_theta].copy_from_slice(&theta);
                    m.sent_ns = now_ns();
                    m.sent_ns
                })?;
                // This cycle's trajectory, until the deadline; older ones are dropped.
                let mut rec = CycleRecord {
                    phase,
                    scenario,
                    step,
                    seq,
                    answered: false,
                    status: NO_STATUS,
                    solved: false,
                    iterations: 0,
                    ipopt_us: 0.0,
                    warm: "none".into(),
                    warm_source: "none".into(),
                    predictor: String::new(),
                    predictor_compute_us: 0.0,
                    applied: "stop".into(),
                    cost: None,
                    cycle_us: 0.0,
                    solver_to_simulator_us: 0.0,
                    distance: 0.0,
                    reached: false,
                };
                let deadline = Instant::now() + cfg.solver_deadline;
                while let Some(t) = trajectories.receive_within(deadline.saturating_duration_since(Instant::now()))? {
                    if t.seq != seq {
                        continue;
                    }
                    let got = now_ns();
                    if let Err(e) = t.check(&dims) {
                        eprintln!("toast-simulator: cycle {seq}: refused trajectory: {e}");
                        break;
                    }
                    stages.record(STAGES[0], since(t.sent_ns, got));
                    stages.record(STAGES[1], since(sent, got));
                    rec.answered = true;
                    rec.status = t.status;
                    rec.solved = SOLVED.contains(&t.status);
                    rec.iterations = t.iterations;
                    rec.ipopt_us = t.ipopt_ns as f64 / 1e3;
                    rec.warm = WarmUsed::from_code(t.warm).map_or("?", |w| w.name()).into();
                    rec.warm_source = WarmSource::from_code(t.warm_source).map_or("none", |w| w.name()).into();
                    rec.predictor = read_name(&t.predictor).into();
                    rec.predictor_compute_us = t.predictor_compute_ns as f64 / 1e3;
                    rec.cost = Some(t.cost);
                    rec.cycle_us = since(sent, got) as f64 / 1e3;
                    rec.solver_to_simulator_us = since(t.sent_ns, got) as f64 / 1e3;
                    if rec.solved {
                        plan.w.copy_from_slice(&t.w[..dims.n_w]);
                        plan.used = Some(0);
                    }
                    break;
                }
                if !rec.answered {
                    eprintln!("toast-simulator: cycle {seq}: no trajectory within {:?}", cfg.solver_deadline);
                }
                // The control to apply: the next one of the current plan (a fresh plan's
                // first), else the safe command.
                match plan.used {
                    Some(k) if k < layout.intervals() => {
                        u.copy_from_slice(&plan.w[layout.controls(k)]);
                        rec.applied = if rec.solved { "solver" } else { "last-plan" }.into();
                        plan.used = Some(k + 1);
                    }
                    _ => {
                        cfg.plant.safe_control(&z, dt, &u_lo, &u_hi, &mut u);
                        rec.applied = "stop".into();
                    }
                }
                nlp.set_theta(&theta).map_err(|e| RunError::Problem(e.to_string()))?;
                nlp.step(&z, &u, &mut next);
                z.copy_from_slice(&next);
                cfg.plant.disturb(&mut noise, &mut z);
                rec.distance = cfg.plant.distance(&theta, &z);
                reached = cfg.plant.reached(&theta, &z);
                rec.reached = reached;
                serde_json::to_writer(&mut records_file, &rec).map_err(|e| RunError::Io(e.to_string()))?;
                records_file.write_all(b"\n").map_err(io(&records_path))?;
                // Each cycle reaches the file at once: a watcher (or a crash) sees it.
                records_file.flush().map_err(io(&records_path))?;
                records.push(rec);
                step += 1;
                if let Some(rate) = cfg.rate {
                    let period = Duration::from_secs_f64(1.0 / rate);
                    if let Some(rest) = period.checked_sub(started.elapsed()) {
                        std::thread::sleep(rest);
                    }
                }
            }
        }
    }
    records_file.flush().map_err(io(&records_path))?;
    let last = cfg.out.join(format!("phase-{}.done", cfg.phases.saturating_sub(1)));
    std::fs::write(&last, "done\n").map_err(io(&last))?;
    stages.finish(Some(&cfg.out)).map_err(RunError::Io)?;
    Ok(records)
}
