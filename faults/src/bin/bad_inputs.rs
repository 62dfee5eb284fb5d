//! `toast-bad-inputs`: bad files and flag values through the real binaries.
//!
//! Files: for each file the binaries read (an instance, a warm-start solution, a batch
//! list, a model's `.json` and `.safetensors`, a dataset's `dataset.json` and chunks, an
//! instance list, a scenario start, a run's `records.jsonl` and `*-summary.json`, a
//! model's evaluation), bad
//! versions made from a good one (`toast_faults::mutate`: random bytes, cuts, flips,
//! random values in random fields), each given to the commands that read it. Flags: every
//! flag with a value of every subcommand (read from its `--help`) with generated values,
//! one at a time, on a valid command. Each input runs in a folder of its own, with a time
//! limit (then SIGTERM, and SIGKILL if that is not enough).
//!
//! Counts every outcome: accepted (exit 0), refused in one line with exit 2 (what a bad
//! input must give), and the defects: a panic (exit 101 or a panic message), a signal,
//! exit 1, exit 2 with more than one line, a process that SIGTERM does not stop. Exits 1
//! if any defect was seen, printing the first few of each kind with their inputs kept.

use clap::Parser;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use toast_faults::mutate::{self, Rng};

/// Run bad files and flag values through the toast-rt binaries and count the outcomes.
#[derive(Parser, Debug)]
#[command(
    name = "toast-bad-inputs",
    max_term_width = 100,
    after_help = "Example (as the fault suite runs it):\n  scripts/faults.sh --only inputs"
)]
struct Args {
    /// Folder of the binaries (toast-solver, toast-predictor, toast-simulator, toast-lab).
    #[arg(long, default_value = "target/release")]
    bin: PathBuf,
    /// A finished pipeline run's output folder (records.jsonl, *-summary.json,
    /// instances.jsonl), the good versions of those files.
    #[arg(long)]
    run_dir: PathBuf,
    /// A model stem (STEM.json + STEM.safetensors, its evaluation in STEM.eval) of the rover.
    #[arg(long, default_value = "models/rover-ff-lagrangian-mse")]
    model: PathBuf,
    /// Working folder (emptied first); defects' inputs are kept in it.
    #[arg(long)]
    work: PathBuf,
    /// Bad files to try.
    #[arg(long, default_value_t = 5000)]
    files: usize,
    /// Bad flag values to try.
    #[arg(long, default_value_t = 5000)]
    flags: usize,
    /// Seed of the inputs.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Inputs run at once.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Time limit of one input, seconds.
    #[arg(long, default_value_t = 4.0)]
    timeout: f64,
    /// Inputs of each defect kind printed.
    #[arg(long, default_value_t = 5)]
    examples: usize,
    /// Address space of each input's process, GB (`prlimit --as`): an input that would
    /// allocate without bound fails its allocation (a defect: killed by a signal)
    /// instead of taking the machine's memory from everything else on it.
    #[arg(long, default_value_t = 6)]
    memory_gb: u64,
}

/// The good files bad ones are made from.
struct Templates {
    instance: PathBuf,
    solution: PathBuf,
    batch: PathBuf,
    dataset: PathBuf,
    instances: PathBuf,
    run: PathBuf,
    model: PathBuf,
    eval: PathBuf,
}

fn run_ok(cmd: &mut Command, what: &str) -> Result<(), String> {
    let out = cmd.output().map_err(|e| format!("{what}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("{what}: {}: {}", out.status, String::from_utf8_lossy(&out.stderr)))
    }
}

fn copy_dir(from: &Path, to: &Path) -> Result<(), String> {
    std::fs::create_dir_all(to).map_err(|e| format!("{}: {e}", to.display()))?;
    for e in std::fs::read_dir(from).map_err(|e| format!("{}: {e}", from.display()))? {
        let e = e.map_err(|e| e.to_string())?;
        if e.file_type().map_err(|e| e.to_string())?.is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

impl Templates {
    fn make(a: &Args, dir: &Path) -> Result<Self, String> {
        let solver = a.bin.join("toast-solver");
        let inst = dir.join("inst");
        run_ok(
            Command::new(&solver)
                .args(["sample", "--problem", "rover", "--count", "2", "--seed", "0", "--out"])
                .arg(&inst),
            "sample",
        )?;
        let instance = inst.join("rover-s0-00000.json");
        let solution = dir.join("solution.json");
        run_ok(
            Command::new(&solver)
                .args(["solve", "--max-iter", "200", "--instance"])
                .arg(&instance)
                .arg("--out")
                .arg(&solution),
            "solve",
        )?;
        let batch = dir.join("batch.jsonl");
        let line = serde_json::json!({"instance": instance, "warm": solution}).to_string();
        let cold = serde_json::json!({"instance": inst.join("rover-s0-00001.json")}).to_string();
        std::fs::write(&batch, format!("{line}\n{cold}\n")).map_err(|e| e.to_string())?;
        let dataset = dir.join("dataset");
        run_ok(
            Command::new(&solver)
                .args([
                    "dataset",
                    "--problem",
                    "rover",
                    "--samples",
                    "4",
                    "--seed",
                    "0",
                    "--jobs",
                    "1",
                    "--chunk-size",
                    "2",
                ])
                .args(["--max-iter", "200", "--out"])
                .arg(&dataset),
            "dataset",
        )?;
        let run = dir.join("run");
        copy_dir(&a.run_dir, &run)?;
        let listed = std::fs::read_to_string(a.run_dir.join("instances.jsonl")).map_err(|e| e.to_string())?;
        let instances = dir.join("instances.jsonl");
        std::fs::write(&instances, listed.lines().take(3).map(|l| format!("{l}\n")).collect::<String>())
            .map_err(|e| e.to_string())?;
        let model = dir.join("model");
        for ext in ["json", "safetensors"] {
            std::fs::copy(a.model.with_extension(ext), model.with_extension(ext))
                .map_err(|e| format!("{}: {e}", a.model.with_extension(ext).display()))?;
        }
        let eval = dir.join("eval.json");
        let shipped = a.model.with_extension("eval").join("eval.json");
        std::fs::copy(&shipped, &eval).map_err(|e| format!("{}: {e}", shipped.display()))?;
        Ok(Self { instance, solution, batch, dataset, instances, run, model, eval })
    }
}

/// How one input ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Class {
    Accepted,
    Refused,
    StoppedAtLimit,
    Panic,
    Signal,
    Exit1,
    MultiLine,
    OtherExit,
    Unstoppable,
}

impl Class {
    fn defect(self) -> bool {
        self >= Class::Panic
    }

    fn name(self) -> &'static str {
        match self {
            Class::Accepted => "accepted (exit 0)",
            Class::Refused => "refused: one line, exit 2",
            Class::StoppedAtLimit => "still working at the time limit, stopped by SIGTERM (a valid long job)",
            Class::Panic => "DEFECT panic (exit 101)",
            Class::Signal => "DEFECT killed by a signal",
            Class::Exit1 => "DEFECT exit 1 (an internal error) on a bad input",
            Class::MultiLine => "DEFECT exit 2 with more than one line",
            Class::OtherExit => "DEFECT another exit status",
            Class::Unstoppable => "DEFECT did not stop on SIGTERM (SIGKILL needed)",
        }
    }
}

/// One input: a command, run in `dir`, and what it is.
struct Input {
    what: String,
    dir: PathBuf,
    cmd: Vec<String>,
    /// A file whose appearance means a serving process is ready: then it is stopped.
    ready: Option<PathBuf>,
}

fn sigterm(pid: u32) {
    let _ = Command::new("kill").args(["-TERM", &pid.to_string()]).stderr(Stdio::null()).status();
}

fn run_input(input: &Input, limit: Duration, memory_gb: u64) -> (Class, String) {
    let err_path = input.dir.join("stderr.txt");
    let Ok(err) = std::fs::File::create(&err_path) else { return (Class::OtherExit, "cannot create stderr".into()) };
    // prlimit execs the command: the child's pid is the command's.
    let child = Command::new("prlimit")
        .arg(format!("--as={}", memory_gb.saturating_mul(1 << 30)))
        .arg("--")
        .args(&input.cmd)
        .current_dir(&input.dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(err)
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => return (Class::OtherExit, format!("spawn: {e}")),
    };
    let start = Instant::now();
    let (mut termed, mut ready_stop) = (false, false);
    let status = loop {
        if let Ok(Some(s)) = child.try_wait() {
            break s;
        }
        if !termed && input.ready.as_ref().is_some_and(|r| r.exists()) {
            sigterm(child.id());
            (termed, ready_stop) = (true, true);
        }
        if !termed && start.elapsed() > limit {
            sigterm(child.id());
            termed = true;
        }
        if termed && start.elapsed() > limit + Duration::from_secs(5) {
            let _ = child.kill();
            let _ = child.wait();
            let text = std::fs::read_to_string(&err_path).unwrap_or_default();
            return (Class::Unstoppable, text);
        }
        std::thread::sleep(Duration::from_millis(3));
    };
    let text = std::fs::read_to_string(&err_path).unwrap_or_default();
    let lines = text.lines().filter(|l| !l.trim().is_empty()).count();
    use std::os::unix::process::ExitStatusExt;
    let class = if text.contains("panicked at") || status.code() == Some(101) {
        Class::Panic
    } else if let Some(sig) = status.signal() {
        if termed && sig == 15 { Class::StoppedAtLimit } else { Class::Signal }
    } else {
        match status.code() {
            Some(0) if ready_stop => Class::Accepted,
            Some(0) if termed => Class::StoppedAtLimit,
            Some(0) => Class::Accepted,
            // A stop by SIGTERM of a long job is not a failure.
            Some(130 | 143) if termed => Class::StoppedAtLimit,
            Some(2) if lines == 1 => Class::Refused,
            Some(2) => Class::MultiLine,
            Some(1) => Class::Exit1,
            _ => Class::OtherExit,
        }
    };
    (class, text)
}

/// The file kinds and the commands that read them.
const FILE_KINDS: [&str; 16] = [
    "instance (solve)",
    "instance (predict)",
    "warm-start solution (solve --warm)",
    "batch list (solve --batch)",
    "model .json (predict)",
    "model .safetensors (predict)",
    "model .json (serve)",
    "dataset.json (dataset info --check)",
    "dataset chunk (dataset info --check)",
    "dataset.json or chunk (dataset resume)",
    "instance list (dataset --instances)",
    "scenario start (run --starts)",
    "records.jsonl (report)",
    "summary .json (report)",
    "eval.json (toast-lab compare)",
    "model .json (toast-lab heldout)",
];

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn file_input(a: &Args, t: &Templates, i: usize, dir: &Path) -> Result<Input, String> {
    let mut rng = Rng::new(a.seed, i as u64);
    let kind = i % FILE_KINDS.len();
    let read = |p: &Path| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()));
    let text = |p: &Path| std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()));
    let write = |p: &Path, b: &[u8]| std::fs::write(p, b).map_err(|e| format!("{}: {e}", p.display()));
    let solver = s(&a.bin.join("toast-solver"));
    let predictor = s(&a.bin.join("toast-predictor"));
    let simulator = s(&a.bin.join("toast-simulator"));
    let lab = s(&a.bin.join("toast-lab"));
    let mut ready = None;
    let cmd: Vec<String> = match kind {
        0 | 1 => {
            let f = dir.join("instance.json");
            write(&f, &mutate::mutate_json_file(&mut rng, &text(&t.instance)?))?;
            if kind == 0 {
                vec![solver, "solve".into(), "--max-iter".into(), "30".into(), "--instance".into(), s(&f)]
            } else {
                vec![predictor, "predict".into(), "--model".into(), s(&t.model), "--instance".into(), s(&f)]
            }
        }
        2 => {
            let f = dir.join("warm.json");
            write(&f, &mutate::mutate_json_file(&mut rng, &text(&t.solution)?))?;
            vec![solver, "solve".into(), "--max-iter".into(), "30".into(), "--instance".into(), s(&t.instance)]
                .into_iter()
                .chain(["--warm".into(), s(&f)])
                .collect()
        }
        3 => {
            let f = dir.join("list.jsonl");
            write(&f, &mutate::mutate_jsonl_file(&mut rng, &text(&t.batch)?))?;
            vec![solver, "solve".into(), "--max-iter".into(), "30".into(), "--batch".into(), s(&f)]
        }
        4..=6 => {
            let m = dir.join("m");
            let (json, st) = (t.model.with_extension("json"), t.model.with_extension("safetensors"));
            if kind == 5 {
                std::fs::copy(&json, m.with_extension("json")).map_err(|e| e.to_string())?;
                write(&m.with_extension("safetensors"), &mutate::mutate_safetensors(&mut rng, &read(&st)?))?;
            } else {
                write(&m.with_extension("json"), &mutate::mutate_json_file(&mut rng, &text(&json)?))?;
                std::fs::copy(&st, m.with_extension("safetensors")).map_err(|e| e.to_string())?;
            }
            if kind == 6 {
                let r = dir.join("ready");
                ready = Some(r.clone());
                vec![
                    predictor,
                    "serve".into(),
                    "--model".into(),
                    s(&m),
                    "--prefix".into(),
                    format!("bad-{}-{i}", a.seed),
                ]
                .into_iter()
                .chain(["--ready-file".into(), s(&r)])
                .collect()
            } else {
                vec![predictor, "predict".into(), "--model".into(), s(&m), "--instance".into(), s(&t.instance)]
            }
        }
        7..=9 => {
            let d = dir.join("dataset");
            copy_dir(&t.dataset, &d)?;
            let chunk = kind == 8 || (kind == 9 && rng.chance(0.5));
            if chunk {
                let mut chunks: Vec<PathBuf> = std::fs::read_dir(&d)
                    .map_err(|e| e.to_string())?
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
                    .collect();
                chunks.sort();
                let c = rng.pick(&chunks).clone();
                write(&c, &mutate::mutate_safetensors(&mut rng, &read(&c)?))?;
            } else {
                let f = d.join("dataset.json");
                write(&f, &mutate::mutate_json_file(&mut rng, &text(&f)?))?;
            }
            if kind == 9 {
                vec![solver, "dataset".into(), "--problem".into(), "rover".into(), "--samples".into(), "4".into()]
                    .into_iter()
                    .chain(
                        ["--seed", "0", "--jobs", "1", "--chunk-size", "2", "--max-iter", "200", "--out"]
                            .map(String::from),
                    )
                    .chain([s(&d)])
                    .collect()
            } else {
                vec![solver, "dataset".into(), "info".into(), s(&d), "--check".into()]
            }
        }
        10 => {
            let f = dir.join("instances.jsonl");
            write(&f, &mutate::mutate_jsonl_file(&mut rng, &text(&t.instances)?))?;
            vec![solver, "dataset".into(), "--instances".into(), s(&f), "--jobs".into(), "1".into()]
                .into_iter()
                .chain(["--max-iter".into(), "30".into(), "--out".into(), s(&dir.join("out"))])
                .collect()
        }
        11 => {
            let d = dir.join("starts");
            std::fs::create_dir_all(&d).map_err(|e| e.to_string())?;
            write(&d.join("rover-s0-00000.json"), &mutate::mutate_json_file(&mut rng, &text(&t.instance)?))?;
            vec![simulator, "run".into(), "--problem".into(), "rover".into(), "--scenarios".into(), "1".into()]
                .into_iter()
                .chain(["--cycles", "1", "--solver-deadline-ms", "1"].map(String::from))
                .chain(["--prefix".into(), format!("bad-{}-{i}", a.seed), "--starts".into(), s(&d)])
                .chain(["--out".into(), s(&dir.join("out"))])
                .collect()
        }
        14 => {
            let f = dir.join("eval.json");
            write(&f, &mutate::mutate_json_file(&mut rng, &text(&t.eval)?))?;
            vec![lab, "compare".into(), s(&f), "--out".into(), s(&dir.join("out"))]
        }
        15 => {
            let m = dir.join("m");
            let (json, st) = (t.model.with_extension("json"), t.model.with_extension("safetensors"));
            write(&m.with_extension("json"), &mutate::mutate_json_file(&mut rng, &text(&json)?))?;
            std::fs::copy(&st, m.with_extension("safetensors")).map_err(|e| e.to_string())?;
            vec![lab, "heldout".into(), "--model".into(), s(&m), "--seed".into(), "0".into(), "--count".into()]
                .into_iter()
                .chain(["1".into(), "--out".into(), s(&dir.join("out"))])
                .collect()
        }
        _ => {
            let d = dir.join("run");
            copy_dir(&t.run, &d)?;
            if kind == 12 {
                let f = d.join("records.jsonl");
                write(&f, &mutate::mutate_jsonl_file(&mut rng, &text(&f)?))?;
            } else {
                let f = d.join(*rng.pick(&["simulator-summary.json", "solver-summary.json", "predictor-summary.json"]));
                write(&f, &mutate::mutate_json_file(&mut rng, &text(&f).unwrap_or_default()))?;
            }
            vec![simulator, "report".into(), "--dir".into(), s(&d), "--problem".into(), "rover".into()]
        }
    };
    Ok(Input { what: FILE_KINDS[kind].to_string(), dir: dir.to_path_buf(), cmd, ready })
}

/// A subcommand whose flags are swept: its binary, words, a valid and cheap command line
/// (`PREFIX`, `DIR` and `READY` are filled in per input), and whether it serves.
struct Target {
    bin: &'static str,
    words: &'static [&'static str],
    base: Vec<String>,
    serves: bool,
    flags: Vec<String>,
}

fn targets(a: &Args, t: &Templates) -> Result<Vec<Target>, String> {
    let inst = s(&t.instance);
    let model = s(&t.model);
    let ds = s(&t.dataset);
    let run = s(&t.run);
    let list: Vec<(&'static str, &'static [&'static str], Vec<String>, bool)> = vec![
        (
            "toast-solver",
            &["sample"],
            vec!["--problem", "rover", "--count", "1", "--out", "DIR/s"].into_iter().map(String::from).collect(),
            false,
        ),
        ("toast-solver", &["solve"], vec!["--max-iter".into(), "30".into(), "--instance".into(), inst.clone()], false),
        (
            "toast-solver",
            &["bench"],
            ["--problem", "rover", "--count", "1", "--max-iter", "30"].map(String::from).to_vec(),
            false,
        ),
        (
            "toast-solver",
            &["dataset"],
            ["--problem", "rover", "--samples", "2", "--jobs", "1", "--max-iter", "30", "--out", "DIR/d"]
                .map(String::from)
                .to_vec(),
            false,
        ),
        ("toast-solver", &["dataset", "merge"], vec!["--out".into(), "DIR/m".into(), ds.clone()], false),
        (
            "toast-solver",
            &["serve"],
            ["--problem", "rover", "--prefix", "PREFIX", "--ready-file", "READY", "--out", "DIR"]
                .map(String::from)
                .to_vec(),
            true,
        ),
        (
            "toast-predictor",
            &["predict"],
            vec!["--model".into(), model.clone(), "--instance".into(), inst.clone()],
            false,
        ),
        (
            "toast-predictor",
            &["serve"],
            vec![
                "--model".into(),
                model.clone(),
                "--prefix".into(),
                "PREFIX".into(),
                "--ready-file".into(),
                "READY".into(),
            ],
            true,
        ),
        (
            "toast-simulator",
            &["run"],
            [
                "--problem",
                "rover",
                "--scenarios",
                "1",
                "--cycles",
                "1",
                "--solver-deadline-ms",
                "1",
                "--prefix",
                "PREFIX",
                "--out",
                "DIR/o",
            ]
            .map(String::from)
            .to_vec(),
            false,
        ),
        (
            "toast-simulator",
            &["report"],
            vec!["--dir".into(), run, "--problem".into(), "rover".into(), "--json".into(), "DIR/p.json".into()],
            false,
        ),
        ("toast-simulator", &["rounds"], ["--phases", "2", "--scenarios", "2"].map(String::from).to_vec(), false),
        (
            "toast-lab",
            &["eval"],
            vec!["--model".into(), model.clone(), "--data".into(), ds.clone(), "--max-samples".into(), "2".into()]
                .into_iter()
                .chain(["--examples", "1", "--out", "DIR/e"].map(String::from))
                .collect(),
            false,
        ),
        (
            "toast-lab",
            &["heldout"],
            vec!["--model".into(), model.clone()]
                .into_iter()
                .chain(["--seed", "0", "--count", "1", "--out", "DIR/h"].map(String::from))
                .collect(),
            false,
        ),
        (
            "toast-lab",
            &["candidates"],
            vec!["--model".into(), model.clone()]
                .into_iter()
                .chain(["--scenarios", "1", "--cycles", "1", "--max-iter", "30", "--out", "DIR/c"].map(String::from))
                .collect(),
            false,
        ),
        (
            "toast-lab",
            &["relabel"],
            vec!["--model".into(), model.clone(), "--data".into(), ds.clone(), "--out".into(), "DIR/r".into()],
            false,
        ),
        ("toast-lab", &["compare"], vec![s(&t.eval), "--out".into(), "DIR/m".into()], false),
        ("toast-lab", &["sensitivity"], ["--scales", "2", "--out", "DIR/s"].map(String::from).to_vec(), false),
    ];
    let mut out = Vec::new();
    for (bin, words, base, serves) in list {
        let help = Command::new(a.bin.join(bin)).args(words).arg("--help").output().map_err(|e| e.to_string())?;
        let help = String::from_utf8_lossy(&help.stdout).into_owned();
        // Every option that takes a value: `  --name <VALUE>` or `  -x, --name <VALUE>`.
        let mut flags: Vec<String> = help
            .lines()
            .filter_map(|l| {
                let l = l.trim_start();
                let l = if l.len() > 4 && l.starts_with('-') && &l[2..4] == ", " { &l[4..] } else { l };
                let rest = l.strip_prefix("--")?;
                let (name, after) = rest.split_once(' ')?;
                after.starts_with('<').then(|| format!("--{name}"))
            })
            .collect();
        flags.dedup();
        if flags.is_empty() {
            return Err(format!("{bin} {}: no flag with a value found in its --help", words.join(" ")));
        }
        out.push(Target { bin, words, base, serves, flags });
    }
    Ok(out)
}

/// A generated value, kept inside the input's folder where it is a path.
fn value(rng: &mut Rng) -> String {
    let v = mutate::flag_value(rng);
    v.trim_start_matches('/').replace("..", "_")
}

fn flag_input(a: &Args, targets: &[Target], i: usize, dir: &Path) -> Input {
    let mut rng = Rng::new(a.seed ^ 0x5eed_f1a6, i as u64);
    // Every flag of every target in turn, then round again.
    let total: usize = targets.iter().map(|t| t.flags.len()).sum();
    let mut k = i % total;
    let t = targets
        .iter()
        .find(|t| {
            if k < t.flags.len() {
                true
            } else {
                k -= t.flags.len();
                false
            }
        })
        .unwrap_or(&targets[0]);
    let flag = &t.flags[k];
    let v = value(&mut rng);
    let prefix = format!("badflag-{}-{i}", a.seed);
    let ready = dir.join("ready");
    let fill = |w: &str| w.replace("PREFIX", &prefix).replace("READY", &s(&ready)).replace("DIR", &s(dir));
    let mut cmd = vec![s(&a.bin.join(t.bin))];
    cmd.extend(t.words.iter().map(|w| w.to_string()));
    // The base without the swept flag (a flag given twice is an error of its own).
    let mut base = t.base.iter();
    while let Some(w) = base.next() {
        if w == flag {
            base.next();
            continue;
        }
        cmd.push(fill(w));
    }
    cmd.push(flag.clone());
    cmd.push(v.clone());
    Input {
        what: format!("{} {} {flag}", t.bin, t.words.join(" ")),
        dir: dir.to_path_buf(),
        cmd,
        ready: t.serves.then_some(ready),
    }
}

#[derive(Default)]
struct Tally {
    by_kind: BTreeMap<String, BTreeMap<Class, usize>>,
    examples: BTreeMap<Class, Vec<String>>,
}

fn main() -> std::process::ExitCode {
    let a = Args::parse();
    match sweep(&a) {
        Ok(true) => std::process::ExitCode::SUCCESS,
        Ok(false) => std::process::ExitCode::from(1),
        Err(e) => {
            eprintln!("toast-bad-inputs: error: {e}");
            std::process::ExitCode::from(2)
        }
    }
}

fn sweep(a: &Args) -> Result<bool, String> {
    let _ = std::fs::remove_dir_all(&a.work);
    std::fs::create_dir_all(&a.work).map_err(|e| format!("{}: {e}", a.work.display()))?;
    let work = a.work.canonicalize().map_err(|e| e.to_string())?;
    let t = Templates::make(a, &work.join("templates"))?;
    let targets = targets(a, &t)?;
    let n_flags: usize = targets.iter().map(|t| t.flags.len()).sum();
    println!(
        "toast-bad-inputs: {} bad files over {} kinds, {} generated flag values over {n_flags} flags of {} subcommands (seed {}, {} at once, {} s limit each)",
        a.files,
        FILE_KINDS.len(),
        a.flags,
        targets.len(),
        a.seed,
        a.jobs,
        a.timeout
    );
    let next = AtomicUsize::new(0);
    let tally = Mutex::new(Tally::default());
    let limit = Duration::from_secs_f64(a.timeout);
    let started = Instant::now();
    let total = a.files + a.flags;
    std::thread::scope(|scope| {
        for _ in 0..a.jobs.max(1) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= total {
                        break;
                    }
                    let dir = work.join(format!("case-{i}"));
                    let _ = std::fs::create_dir_all(&dir);
                    let input = if i < a.files {
                        file_input(a, &t, i, &dir)
                    } else {
                        Ok(flag_input(a, &targets, i - a.files, &dir))
                    };
                    let (kind, class, detail) = match input {
                        Ok(input) => {
                            let (class, err) = run_input(&input, limit, a.memory_gb);
                            let first =
                                err.lines().filter(|l| !l.trim().is_empty()).take(3).collect::<Vec<_>>().join(" | ");
                            let cmd = input.cmd.iter().map(|w| format!("{w:?}")).collect::<Vec<_>>().join(" ");
                            (input.what, class, format!("{cmd}\n      stderr: {first}"))
                        }
                        Err(e) => ("(making the input)".to_string(), Class::OtherExit, e),
                    };
                    let mut tl = tally.lock().unwrap_or_else(|p| p.into_inner());
                    *tl.by_kind.entry(kind).or_default().entry(class).or_default() += 1;
                    let keep = class.defect() && tl.examples.get(&class).is_none_or(|v| v.len() < a.examples);
                    if keep {
                        tl.examples.entry(class).or_default().push(format!("case-{i}: {detail}"));
                    } else {
                        let _ = std::fs::remove_dir_all(&dir);
                    }
                    let done: usize = tl.by_kind.values().flat_map(|m| m.values()).sum();
                    if done % 1000 == 0 {
                        eprintln!(
                            "toast-bad-inputs: {done} of {total} inputs, {:.0} s",
                            started.elapsed().as_secs_f64()
                        );
                    }
                }
            });
        }
    });
    let tl = tally.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut totals: BTreeMap<Class, usize> = BTreeMap::new();
    println!("\n{:<64} {:>7} {:>7} {:>7} {:>7}", "input kind", "inputs", "exit 2", "exit 0", "defects");
    for (kind, m) in &tl.by_kind {
        let n: usize = m.values().sum();
        let defects: usize = m.iter().filter(|(c, _)| c.defect()).map(|(_, n)| n).sum();
        let get = |c| m.get(&c).copied().unwrap_or(0);
        println!("{kind:<64} {n:>7} {:>7} {:>7} {defects:>7}", get(Class::Refused), get(Class::Accepted));
        for (c, n) in m {
            *totals.entry(*c).or_default() += n;
        }
    }
    let n: usize = totals.values().sum();
    println!("\n{n} inputs in {:.0} s:", started.elapsed().as_secs_f64());
    for (c, k) in &totals {
        println!("  {k:>6}  {}", c.name());
    }
    let panics = totals.get(&Class::Panic).copied().unwrap_or(0);
    println!("panics (exit 101): {panics} of {n} inputs");
    for (c, ex) in &tl.examples {
        println!("\n{} (inputs kept in {}):", c.name(), work.display());
        for e in ex {
            println!("  {e}");
        }
    }
    Ok(!totals.keys().any(|c| c.defect()))
}
