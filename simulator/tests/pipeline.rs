//! The three real processes over iceoryx2: a clean run, and faults (a killed predictor,
//! a killed solver) that the loop must survive with every cycle accounted for.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use toast_simulator::record::{CycleRecord, read_records};

/// The binaries of the other crates, built next to this test by `cargo test --workspace`.
fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe.parent().and_then(Path::parent).expect("target/<profile>");
    let path = dir.join(name);
    assert!(path.exists(), "{} is not built: run `cargo test --workspace`", path.display());
    path
}

/// A child process killed when dropped (a failing test leaves nothing running).
struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Proc {
    /// Starts `cmd` with its stderr in `log`.
    fn start(cmd: &mut Command, log: &Path) -> Self {
        let log = std::fs::File::create(log).expect("log file");
        Proc(cmd.stdout(Stdio::null()).stderr(log).spawn().expect("spawn"))
    }

    /// Waits for `file`, failing with the process's log if it exits first.
    fn wait_ready(&mut self, file: &Path, log: &Path) {
        let start = Instant::now();
        while !file.exists() {
            if let Ok(Some(status)) = self.0.try_wait() {
                let log = std::fs::read_to_string(log).unwrap_or_default();
                panic!("process exited ({status}) before {}: {log}", file.display());
            }
            assert!(start.elapsed() < Duration::from_secs(60), "timed out waiting for {}", file.display());
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGTERM and wait: the graceful stop the scripts use.
    fn terminate(mut self) -> std::process::ExitStatus {
        let _ = Command::new("kill").args(["-TERM", &self.0.id().to_string()]).status();
        let status = self.0.wait().expect("wait");
        std::mem::forget(self);
        status
    }
}

fn wait_for(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < limit, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The records so far (a line being written may be cut: then those before it).
fn records(dir: &Path) -> Vec<CycleRecord> {
    let path = dir.join("records.jsonl");
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let complete = text.rfind('\n').map_or("", |end| &text[..=end]);
    let tmp = dir.join("records.snapshot");
    std::fs::write(&tmp, complete).unwrap();
    read_records(&tmp).expect("records parse")
}

struct Pipeline {
    dir: tempfile::TempDir,
    prefix: String,
}

impl Pipeline {
    fn new(name: &str) -> Self {
        Self { dir: tempfile::tempdir().unwrap(), prefix: format!("toast-test-{name}-{}", std::process::id()) }
    }

    fn path(&self, f: &str) -> PathBuf {
        self.dir.path().join(f)
    }

    /// The log of the process that signals readiness in `ready`.
    fn log_of(&self, ready: &str) -> PathBuf {
        self.path(&format!("{ready}.log"))
    }

    /// `binary serve --prefix P --ready-file READY ARGS`, its stderr in the log of
    /// `ready`, once it is ready.
    fn serve(&self, binary: &str, ready: &str, args: &[&str]) -> Proc {
        let log = self.log_of(ready);
        let mut p = Proc::start(
            Command::new(bin(binary))
                .args(["serve", "--prefix", &self.prefix, "--ready-file", self.path(ready).to_str().unwrap()])
                .args(args),
            &log,
        );
        p.wait_ready(&self.path(ready), &log);
        p
    }

    fn solver(&self, ready: &str, deadline_ms: u32) -> Proc {
        self.serve("toast-solver", ready, &["--problem", "rover", "--warm-deadline-ms", &deadline_ms.to_string()])
    }

    fn predictor(&self, baseline: &str, ready: &str) -> Proc {
        self.serve("toast-predictor", ready, &["--baseline", baseline, "--problem", "rover"])
    }

    /// Runs `toast-simulator run` on this pipeline's prefix and directory with `args`
    /// to its end, its log in `simulator.log`; asserts that it succeeded.
    fn run_simulator(&self, args: &[&str]) {
        let log = self.path("simulator.log");
        let status = Command::new(env!("CARGO_BIN_EXE_toast-simulator"))
            .args(["run", "--prefix", &self.prefix, "--out", self.dir.path().to_str().unwrap()])
            .args(args)
            .stderr(std::fs::File::create(&log).unwrap())
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success(), "{}", std::fs::read_to_string(&log).unwrap_or_default());
    }

    fn simulator(&self, cycles: u32, solver_deadline_ms: u32) -> Proc {
        let log = self.path("simulator.log");
        Proc::start(
            Command::new(env!("CARGO_BIN_EXE_toast-simulator")).args([
                "run",
                "--problem",
                "rover",
                "--prefix",
                &self.prefix,
                "--scenarios",
                "1",
                "--cycles",
                &cycles.to_string(),
                "--solver-deadline-ms",
                &solver_deadline_ms.to_string(),
                "--out",
                self.dir.path().to_str().unwrap(),
            ]),
            &log,
        )
    }
}

#[test]
fn every_cycle_gets_a_trajectory_from_the_predictors_warm_start() {
    let pl = Pipeline::new("clean");
    let trace = pl.path("solver-memory.tsv");
    let solver = pl.serve(
        "toast-solver",
        "solver.ready",
        &["--problem", "rover", "--warm-deadline-ms", "5000", "--memory-trace", trace.to_str().unwrap()],
    );
    let predictor = pl.predictor("cold", "predictor.ready");
    let mut sim = pl.simulator(20, 30_000);
    assert!(sim.0.wait().unwrap().success());
    let recs = records(pl.dir.path());
    assert_eq!(recs.len(), 20);
    // The memory trace: a header, the start, then a line per cycle over which the
    // solver's memory changed (the first solve's, at least), each change adding up.
    let lines: Vec<Vec<String>> =
        std::fs::read_to_string(&trace).unwrap().lines().map(|l| l.split('\t').map(str::to_string).collect()).collect();
    assert_eq!(lines[0][..4], ["seconds", "seq", "rss_kB", "change_kB"]);
    assert!(lines.len() >= 3 && lines[1][1] == "-", "{lines:?}");
    let kb = |l: &Vec<String>| l[2].parse::<i64>().unwrap();
    for w in lines[1..].windows(2) {
        let seq: u64 = w[1][1].parse().unwrap();
        assert!((1..=20).contains(&seq) && w[1][5] == "Solve_Succeeded", "{w:?}");
        assert_eq!(kb(&w[1]) - kb(&w[0]), w[1][3].parse::<i64>().unwrap(), "{w:?}");
    }
    for r in &recs {
        assert!(r.answered && r.solved, "cycle {}: {r:?}", r.seq);
        assert_eq!((r.warm.as_str(), r.warm_source.as_str(), r.applied.as_str()), ("predictor", "cold", "solver"));
        assert!(r.cycle_us >= r.ipopt_us && r.ipopt_us > 0.0);
    }
    assert!(recs.windows(2).all(|w| w[1].seq == w[0].seq + 1 && w[1].step == w[0].step + 1));
    assert!(predictor.terminate().success() && solver.terminate().success());
    assert!(pl.path("simulator-summary.json").exists() && pl.path("simulator-cycle.hgrm").exists());
    // The instances the cycles posed: an instance list of the scenario, one per record,
    // each starting where the plant was (the last record's distance is after its step).
    let list = toast_planner::dataset::InstanceList::read(&pl.path("instances.jsonl")).unwrap();
    assert_eq!((list.len(), list.problem.as_str(), list.settings.get("r_dist")), (20, "rover", Some(0.075)));
    assert!(list.instances.iter().all(|i| i.group.as_deref() == Some("seed0-phase0-scenario0")));
    for (r, w) in recs.windows(2).zip(&list.instances[1..]) {
        let t = &w.instance.theta;
        let (dx, dy) = (t[6] - t[0], t[7] - t[1]);
        assert!((dx.hypot(dy) - r[0].distance.unwrap()).abs() < 1e-9, "cycle {}", r[1].seq);
        assert_eq!(r[1].goal_distance, r[0].distance);
    }
}

#[test]
fn a_killed_predictor_means_fallbacks_and_a_restarted_one_is_picked_up() {
    let pl = Pipeline::new("predictor");
    let solver = pl.solver("solver.ready", 200);
    let mut predictor = pl.predictor("shift", "p1.ready");
    let mut sim = pl.simulator(45, 30_000);
    wait_for("5 cycles", Duration::from_secs(120), || records(pl.dir.path()).len() >= 5);
    predictor.0.kill().unwrap(); // SIGKILL: no goodbye, stale ports left behind
    let killed_at = records(pl.dir.path()).len();
    wait_for("5 cycles without predictor", Duration::from_secs(120), || records(pl.dir.path()).len() >= killed_at + 5);
    let _restarted = pl.predictor("shift", "p2.ready");
    assert!(sim.0.wait().unwrap().success());
    let recs = records(pl.dir.path());
    assert_eq!(recs.len(), 45, "the scenario ran to its end");
    assert!(recs.iter().all(|r| r.answered && r.applied == "solver"), "the solver answered every cycle");
    let late: Vec<u64> = recs.iter().filter(|r| r.warm == "fallback-late").map(|r| r.seq).collect();
    assert!(late.len() >= 4, "cycles without a predictor fell back to the cold start: {late:?}");
    assert!(recs[..killed_at - 1].iter().all(|r| r.warm == "predictor"), "before the kill, warm starts were used");
    let tail = &recs[recs.len() - 5..];
    assert!(tail.iter().all(|r| r.warm == "predictor"), "the restarted predictor is used: {tail:?}");
    drop(solver);
}

#[test]
fn a_killed_solver_means_missed_cycles_a_safe_fallback_and_recovery() {
    let pl = Pipeline::new("solver");
    let mut solver = pl.solver("s1.ready", 2000);
    let _predictor = pl.predictor("shift", "predictor.ready");
    let mut sim = pl.simulator(30, 400);
    wait_for("5 cycles", Duration::from_secs(120), || records(pl.dir.path()).len() >= 5);
    solver.0.kill().unwrap();
    let killed_at = records(pl.dir.path()).len();
    wait_for("3 missed cycles", Duration::from_secs(60), || records(pl.dir.path()).len() >= killed_at + 3);
    let _restarted = pl.solver("s2.ready", 2000);
    assert!(sim.0.wait().unwrap().success());
    let recs = records(pl.dir.path());
    assert_eq!(recs.len(), 30);
    let missed: Vec<&CycleRecord> = recs.iter().filter(|r| !r.answered).collect();
    assert!(missed.len() >= 3, "cycles after the kill have no trajectory");
    assert!(missed.iter().all(|r| r.applied == "last-plan" || r.applied == "stop"), "{missed:?}");
    assert_eq!(missed[0].applied, "last-plan", "the rest of the last trajectory is followed first");
    assert!(recs[recs.len() - 3..].iter().all(|r| r.answered), "the restarted solver answers");
}

#[test]
fn garbage_warm_starts_are_refused_and_the_loop_goes_on() {
    use toast_shared::ipc::{Receiver, Sender, node};
    use toast_shared::{ProblemHeader, Services, WarmSource, WarmStartHeader};
    let pl = Pipeline::new("garbage");
    let solver = pl.solver("solver.ready", 2000);
    // A rogue predictor in this process: answers every problem, each time with another
    // kind of garbage (random bytes, NaN, wrong lengths, wrong theta echo).
    let services = Services::new(&pl.prefix).unwrap();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let rogue = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let node = node("rogue-predictor").unwrap();
            let problems =
                Receiver::<ProblemHeader>::open(&node, &services.problem, toast_shared::ipc::Wait::Block).unwrap();
            // The rover's warm start: theta, w, lambda, nu.
            let (n_theta, n_w, n_g) = (19, 486, 669);
            let out = Sender::<WarmStartHeader>::open(&node, &services.warm_start, n_theta + 2 * n_w + n_g).unwrap();
            let mut k = 0u64;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let Some(p) = problems.receive_within(Duration::from_millis(50)).unwrap() else { continue };
                k += 1;
                let (ph, theta) = (*p.user_header(), p.payload().to_vec());
                out.send(|m, numbers| {
                    let mut x = k.wrapping_mul(0x9e37_79b9_7f4a_7c15);
                    let mut next = || {
                        x ^= x << 13;
                        x ^= x >> 7;
                        x ^= x << 17;
                        x
                    };
                    for b in bytemuck::bytes_of_mut(m).iter_mut() {
                        *b = next() as u8;
                    }
                    for v in numbers.iter_mut() {
                        *v = f64::from_bits(next());
                    }
                    if k % 2 == 0 {
                        // Plausible header (this run's, this cycle's), poisoned body.
                        (m.run, m.seq, m.problem, m.source) = (ph.run, ph.seq, ph.problem, WarmSource::Shift as u32);
                        (m.n_theta, m.n_w, m.n_g) = (n_theta as u32, n_w as u32, n_g as u32);
                        numbers.fill(0.0);
                        numbers[..n_theta].copy_from_slice(&theta);
                        numbers[n_theta + n_w + (k as usize * 37) % n_g] = f64::NAN;
                    }
                })
                .unwrap();
            }
        })
    };
    let mut sim = pl.simulator(12, 30_000);
    assert!(sim.0.wait().unwrap().success());
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    rogue.join().unwrap();
    let recs = records(pl.dir.path());
    assert_eq!(recs.len(), 12);
    assert!(recs.iter().all(|r| r.answered && r.solved && r.warm.starts_with("fallback")), "{recs:?}");
    assert!(recs.iter().any(|r| r.warm == "fallback-invalid"), "poisoned warm starts are named as such");
    assert!(solver.terminate().success(), "the solver survived the garbage");
}

/// A PDG start that cannot converge (instance 3 of seed 0 is infeasible: IPOPT needs
/// about 100 iterations, 40 ms on a fast machine, to say so) under a 10 ms solve budget:
/// every cycle is answered, by a trajectory marked out of time that the plant does not
/// follow, and the solver takes the next problem at once, not later.
#[test]
fn no_solve_outlives_its_budget_on_an_infeasible_start() {
    let p = Pipeline::new("budget");
    let solver_args = ["--problem", "pdg", "--max-solve-ms", "10", "--warm-deadline-ms", "20"];
    let solver = p.serve("toast-solver", "solver.ready", &solver_args);
    let predictor = p.serve("toast-predictor", "predictor.ready", &["--baseline", "cold", "--problem", "pdg"]);
    p.run_simulator(&[
        "--problem",
        "pdg",
        "--seed",
        "0",
        "--scenarios",
        "4",
        "--cycles",
        "4",
        "--solver-deadline-ms",
        "3000",
    ]);
    drop(predictor);
    drop(solver);
    let recs = records(p.dir.path());
    let infeasible: Vec<&CycleRecord> = recs.iter().filter(|r| r.scenario == 3).collect();
    assert_eq!(infeasible.len(), 4, "{recs:?}");
    for r in &infeasible {
        assert!(r.answered && r.timed_out && !r.solved, "{r:?}");
        assert_eq!(r.status, -5, "Maximum_WallTime_Exceeded: {r:?}");
        assert_eq!(r.budget_ms, 10.0);
        assert_ne!(r.applied, "solver", "an out-of-time iterate is no plan: {r:?}");
        // IPOPT checks its clock once per iteration (well under a millisecond here); the
        // bound is loose for a loaded machine, and far below the 3.8 s of the unbudgeted solve.
        assert!(r.ipopt_us < 200_000.0, "IPOPT ran {} us on a 10 ms budget", r.ipopt_us);
        assert!(r.cycle_us < 400_000.0, "cycle took {} us", r.cycle_us);
    }
    // Every cycle, feasible start or not, is answered within the budget's reach: the
    // solver takes each problem as it comes (whether a feasible start converges within
    // 10 ms depends on the machine's load; the unit tests of SolveServer check that a
    // budget does not stay with the solver).
    for r in &recs {
        assert!(r.answered && r.budget_ms == 10.0 && r.cycle_us < 400_000.0, "{r:?}");
    }
    let summary = std::fs::read_to_string(p.path("simulator-summary.json")).unwrap();
    assert!(summary.contains("\"solver deadline (ms)\": \"3000\""), "{summary}");
    let report = Command::new(env!("CARGO_BIN_EXE_toast-simulator"))
        .args(["report", "--dir", p.dir.path().to_str().unwrap(), "--problem", "pdg"])
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&report.stdout);
    assert!(table.contains(" out ") && table.contains("out: the solve ran out of its time budget"), "{table}");
}

/// A lander that starts without the fuel the minimum thrust burns over the horizon: the
/// solver answers each of its cycles at once as `Screened_Infeasible` (no IPOPT time, no
/// plan the plant follows) and says why in its log; with `--no-screen` IPOPT runs on it
/// and fails after spending time.
#[test]
fn a_lander_short_of_fuel_is_answered_at_once_without_ipopt() {
    for screen in [true, false] {
        let p = Pipeline::new(if screen { "screen" } else { "no-screen" });
        let starts = p.path("starts");
        std::fs::create_dir(&starts).unwrap();
        // 200 kg of propellant above the 2200 kg dry mass; the minimum thrust burns 244.7.
        let start = r#"{"problem": "pdg", "theta": [400.0, -300.0, 1500.0, 10.0, -5.0, -40.0, 2400.0]}"#;
        std::fs::write(starts.join("pdg-00000.json"), start).unwrap();
        let mut args = vec!["--problem", "pdg", "--max-solve-ms", "2000"];
        if !screen {
            args.push("--no-screen");
        }
        let solver = p.serve("toast-solver", "solver.ready", &args);
        let predictor = p.serve("toast-predictor", "predictor.ready", &["--baseline", "cold", "--problem", "pdg"]);
        let starts = starts.to_str().unwrap();
        p.run_simulator(&[
            "--problem",
            "pdg",
            "--scenarios",
            "1",
            "--cycles",
            "2",
            "--starts",
            starts,
            "--solver-deadline-ms",
            "5000",
        ]);
        assert!(predictor.terminate().success() && solver.terminate().success());
        let recs = records(p.dir.path());
        assert_eq!(recs.len(), 2, "{recs:?}");
        let said = std::fs::read_to_string(p.log_of("solver.ready")).unwrap();
        for r in &recs {
            assert!(r.answered && !r.solved && r.applied != "solver", "{r:?}");
            if screen {
                assert_eq!((r.status, r.iterations, r.ipopt_us), (100, 0, 0.0), "Screened_Infeasible: {r:?}");
            } else {
                assert!(r.status != 100 && r.iterations > 0 && r.ipopt_us > 0.0, "{r:?}");
            }
        }
        assert_eq!(said.contains("cannot be feasible") && said.contains("propellant"), screen, "{said}");
        assert_eq!(said.contains("2 screened infeasible"), screen, "{said}");
    }
}

/// The selecting predictor over the shipped rover model with a new goal every 4 cycles:
/// the records name the events, every cycle is solved from a candidate the predictor
/// chose (the network where there is no plan to shift), and the choice is one of the
/// three candidates.
#[test]
fn the_selecting_predictor_answers_events_and_steady_cycles_with_its_candidates() {
    let p = Pipeline::new("select");
    let solver = p.solver("solver.ready", 5000);
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse");
    let predictor = p.serve("toast-predictor", "predictor.ready", &["--model", model.to_str().unwrap(), "--select"]);
    p.run_simulator(&[
        "--problem",
        "rover",
        "--scenarios",
        "1",
        "--cycles",
        "10",
        "--events",
        "goal=4",
        "--solver-deadline-ms",
        "30000",
    ]);
    assert!(predictor.terminate().success() && solver.terminate().success());
    let recs = records(p.dir.path());
    assert_eq!(recs.len(), 10);
    let events: Vec<u32> = recs.iter().filter(|r| r.event.as_deref() == Some("goal")).map(|r| r.step).collect();
    assert_eq!(events, [4, 8]);
    assert_eq!(recs[0].warm_source, "network", "no plan to shift at the start: {:?}", recs[0]);
    for r in &recs {
        assert!(r.answered && r.solved, "{r:?}");
        assert_eq!((r.warm.as_str(), r.predictor.as_str()), ("predictor", "select:rover-ff-lagrangian-mse"));
        assert!(["network", "shift", "shift-rollout"].contains(&r.warm_source.as_str()), "{r:?}");
    }
    // Steady cycles after a converged plan keep a shift candidate: it wins some of them.
    assert!(recs.iter().any(|r| r.warm_source.starts_with("shift")), "{recs:?}");
}

/// `--interleave`: two phases over two scenarios run scenario by scenario, each round
/// behind its own marker, and every (phase, scenario) pair is run once, in that order.
#[test]
fn interleaved_phases_run_scenario_by_scenario_behind_round_markers() {
    let p = Pipeline::new("interleave");
    let _solver = p.solver("solver.ready", 5000);
    let _predictor = p.predictor("shift", "predictor.ready");
    let log = p.path("simulator.log");
    let mut sim = Proc::start(
        Command::new(env!("CARGO_BIN_EXE_toast-simulator"))
            .args(["run", "--problem", "rover", "--prefix", &p.prefix, "--scenarios", "2", "--cycles", "2"])
            .args(["--phases", "2", "--interleave", "--out", p.dir.path().to_str().unwrap()]),
        &log,
    );
    // Driven as scripts/ab.sh drives it: by the order and markers `rounds` prints.
    let plan = Command::new(env!("CARGO_BIN_EXE_toast-simulator"))
        .args(["rounds", "--phases", "2", "--scenarios", "2", "--interleave"])
        .output()
        .unwrap();
    assert!(plan.status.success());
    let plan: Vec<(u32, u32, String)> = String::from_utf8(plan.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(' ').collect();
            (f[1].parse().unwrap(), f[2].parse().unwrap(), f[4].to_string())
        })
        .collect();
    assert_eq!(plan.len(), 4, "{plan:?}");
    for (r, (_, _, stem)) in plan.iter().enumerate() {
        if r > 0 {
            std::fs::write(p.path(&format!("{stem}.go")), "").unwrap();
        }
        wait_for(&format!("{stem}.done"), Duration::from_secs(60), || p.path(&format!("{stem}.done")).exists());
        assert!(!p.path(&format!("phase-{r}.done")).exists(), "interleaved rounds use round markers");
    }
    let mut status = None;
    wait_for("the simulator to finish", Duration::from_secs(60), || {
        status = sim.0.try_wait().unwrap();
        status.is_some()
    });
    assert!(status.is_some_and(|s| s.success()), "{}", std::fs::read_to_string(&log).unwrap());
    assert!(p.path("round-3.done").exists(), "the last round is marked done");
    let order: Vec<(u32, u32)> = records(p.dir.path()).iter().map(|r| (r.phase, r.scenario)).collect();
    assert_eq!(order, vec![(0, 0), (0, 0), (1, 0), (1, 0), (0, 1), (0, 1), (1, 1), (1, 1)], "{order:?}");
    let planned: Vec<(u32, u32)> = plan.iter().flat_map(|&(phase, s, _)| [(phase, s), (phase, s)]).collect();
    assert_eq!(order, planned, "the rounds ran in the printed order");
}

/// The portfolio: the predictor asks for a race, the solver starts its own shift at once
/// and the network's prediction as it arrives, and answers with the first to converge;
/// the records say which lane won and what each did.
#[test]
fn a_race_answers_every_cycle_from_the_first_lane_to_converge() {
    let pl = Pipeline::new("race");
    let solver = pl.solver("solver.ready", 2000);
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse-dagger2");
    let predictor = pl.serve("toast-predictor", "predictor.ready", &["--model", model.to_str().unwrap(), "--race"]);
    pl.run_simulator(&["--problem", "rover", "--scenarios", "2", "--cycles", "12", "--events", "goal=5"]);
    let recs = records(pl.dir.path());
    assert_eq!(recs.len(), 24);
    assert!(recs.iter().all(|r| r.answered && r.solved && r.lane.is_some()), "{recs:?}");
    // Both lanes ran where the network's start came before the own lane converged: always
    // at a scenario's start, where the own lane solves from the cold start for tens of
    // milliseconds; in steady cycles a shift may converge before the prediction arrives
    // (how often depends on the machine's load, so it is not counted here). The own lane
    // starts from the cold start at a scenario's start and from the shift after, the
    // predictor's from the network.
    let both: Vec<_> = recs.iter().filter(|r| !r.lanes.is_empty()).collect();
    let starts: Vec<_> = recs.iter().filter(|r| r.step == 0).collect();
    assert!(starts.iter().all(|r| r.lanes.len() == 2), "a scenario's start did not race: {starts:?}");
    for r in both {
        assert_eq!(r.lanes.len(), 2, "cycle {}: {:?}", r.seq, r.lanes);
        let own = if r.step == 0 { "cold" } else { "shift" };
        assert_eq!((r.lanes[0].source.as_str(), r.lanes[1].source.as_str()), (own, "network"), "{r:?}");
        let winner = &r.lanes[r.lane.unwrap() as usize];
        assert_eq!(winner.state, "converged");
        assert_eq!(winner.iterations, r.iterations);
    }
    for r in &recs {
        assert_eq!(r.warm, if r.lane == Some(0) { "own" } else { "predictor" }, "{r:?}");
    }
    assert!(recs.iter().any(|r| r.lane == Some(0)), "the shift wins some steady cycles");
    assert!(predictor.terminate().success() && solver.terminate().success());
    let log = std::fs::read_to_string(pl.log_of("solver.ready")).unwrap();
    assert!(log.contains("24 raced"), "{log}");
}
