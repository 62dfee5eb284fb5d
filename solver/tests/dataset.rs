//! Datasets as a user makes them: generated in worker processes, killed and resumed,
//! sharded and merged, damaged and repaired, and read back with the Rust loader.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use toast_planner::SolveStatus;
use toast_planner::dataset::{Dataset, Records};

const BIN: &str = env!("CARGO_BIN_EXE_toast-solver");

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("toast-solver runs")
}

fn generate(dir: &Path, problem: &str, samples: &str, seed: &str, extra: &[&str]) -> Output {
    let mut args = vec!["dataset", "--problem", problem, "--samples", samples, "--seed", seed, "--chunk-size", "4"];
    args.extend_from_slice(&["--out", dir.to_str().unwrap(), "--max-iter", "300"]);
    args.extend_from_slice(extra);
    run(&args)
}

fn ok(out: &Output) {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
}

/// Records equal but for the measured solve times.
fn assert_same_records(a: &Records, b: &Records) {
    assert_eq!(a.index, b.index);
    assert_eq!(a.theta, b.theta);
    assert_eq!(a.status, b.status);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.cost, b.cost);
    let same = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| p == q || (p.is_nan() && q.is_nan()));
    assert!(same(&a.w, &b.w) && same(&a.lambda, &b.lambda) && same(&a.nu, &b.nu));
}

#[test]
fn generate_check_and_read_back() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rover");
    ok(&generate(&dir, "rover", "10", "5", &["--jobs", "2"]));
    let d = Dataset::open(&dir).unwrap();
    assert_eq!(d.records.len(), 10);
    assert_eq!(d.missing_chunks, 0);
    assert_eq!(d.records.index, (0..10).collect::<Vec<u64>>());
    assert_eq!(d.meta.split.test_indices.len(), 2);
    let out = run(&["dataset", "info", dir.to_str().unwrap(), "--check", "--json"]);
    ok(&out);
    let info: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["records"], 10);
    assert_eq!(info["check"]["checked"], info["solved"]);
    assert_eq!(info["check"]["failed"].as_array().unwrap().len(), 0);
    assert_eq!(info["split"]["test_samples"], 2);
    // The same command again has nothing to do.
    let again = generate(&dir, "rover", "10", "5", &[]);
    ok(&again);
    assert!(String::from_utf8_lossy(&again.stderr).contains("complete"));
}

#[test]
fn unsolved_records_keep_nan() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("pdg");
    ok(&generate(&dir, "pdg", "8", "3", &[]));
    let d = Dataset::open(&dir).unwrap();
    let r = &d.records;
    let unsolved: Vec<usize> = (0..r.len()).filter(|&k| !SolveStatus::code_is_success(r.status[k])).collect();
    assert!(!unsolved.is_empty(), "expected some infeasible PDG draws");
    for k in unsolved {
        assert!(r.w_of(k).iter().chain(r.lambda_of(k)).chain(r.nu_of(k)).all(|x| x.is_nan()));
        assert!(r.theta_of(k).iter().all(|x| x.is_finite()));
    }
}

#[test]
fn killed_and_resumed_equals_uninterrupted() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    ok(&generate(&whole, "rover", "16", "9", &[]));

    let resumed = tmp.path().join("resumed");
    let mut child = Command::new(BIN)
        .args([
            "dataset",
            "--problem",
            "rover",
            "--samples",
            "16",
            "--seed",
            "9",
            "--chunk-size",
            "4",
            "--max-iter",
            "300",
        ])
        .arg("--out")
        .arg(&resumed)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it once the first chunk is on disk, with others in flight.
    let start = Instant::now();
    while !resumed.join("chunk-0of1-00000.safetensors").exists() && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = Dataset::open(&resumed).unwrap();
    assert!(partial.missing_chunks > 0, "the run finished before it was killed");
    ok(&generate(&resumed, "rover", "16", "9", &[]));
    assert_same_records(&Dataset::open(&whole).unwrap().records, &Dataset::open(&resumed).unwrap().records);
}

#[test]
fn shards_merge_into_the_whole_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |name: &str| tmp.path().join(name);
    ok(&generate(&p("whole"), "rover", "10", "4", &[]));
    ok(&generate(&p("s0"), "rover", "10", "4", &["--shard", "0/2"]));
    ok(&generate(&p("s1"), "rover", "10", "4", &["--shard", "1/2"]));
    let s = |x: &str| p(x).to_str().unwrap().to_string();
    ok(&run(&["dataset", "merge", "--out", &s("merged"), &s("s0"), &s("s1")]));
    let merged = Dataset::open(&p("merged")).unwrap();
    assert_eq!(merged.meta.shards, vec![0, 1]);
    assert_same_records(&Dataset::open(&p("whole")).unwrap().records, &merged.records);
    assert_eq!(merged.meta.split, Dataset::open(&p("whole")).unwrap().meta.split);

    // Refused: a shard twice, other settings, an existing output.
    let out = run(&["dataset", "merge", "--out", &s("twice"), &s("s0"), &s("s0")]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("shard 0/2 is in both"));
    ok(&generate(&p("other"), "rover", "10", "5", &["--shard", "1/2"]));
    let out = run(&["dataset", "merge", "--out", &s("mixed"), &s("s0"), &s("other")]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("seed: 4 here, 5 requested"));
    let out = run(&["dataset", "merge", "--out", &s("merged"), &s("s0"), &s("s1")]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn other_settings_are_refused_and_corrupt_chunks_regenerated() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("d");
    ok(&generate(&dir, "rover", "8", "2", &[]));
    let before = Dataset::open(&dir).unwrap();

    let out = generate(&dir, "rover", "8", "3", &[]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("seed: 2 here, 3 requested"), "{err}");
    let out = generate(&dir, "rover", "8", "2", &["--tol", "1e-6"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("solver options"));

    let chunk = dir.join("chunk-0of1-00001.safetensors");
    std::fs::write(&chunk, b"not a safetensors file").unwrap();
    assert!(Dataset::open(&dir).is_err(), "the loader must not accept a damaged chunk");
    let out = generate(&dir, "rover", "8", "2", &[]);
    ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("corrupt chunk"));
    assert_same_records(&before.records, &Dataset::open(&dir).unwrap().records);
}

#[test]
fn an_instance_list_is_solved_as_the_sampled_instances_are() {
    let tmp = tempfile::tempdir().unwrap();
    let sampled = tmp.path().join("sampled");
    ok(&generate(&sampled, "rover", "6", "5", &[]));
    let s = Dataset::open(&sampled).unwrap();
    // The list a closed loop writes: its extra fields (step, event) are ignored.
    let lines: Vec<String> = (0..6)
        .map(|k| {
            let theta = &s.records.theta[k * 19..(k + 1) * 19];
            let group = ["a", "b", "c"][k / 2];
            serde_json::json!({"problem": "rover", "theta": theta, "r_dist": 0.075, "group": group, "step": k, "event": null})
                .to_string()
        })
        .collect();
    let list = tmp.path().join("visited.jsonl");
    std::fs::write(&list, lines.join("\n") + "\n").unwrap();
    let dir = tmp.path().join("listed");
    let d = dir.to_str().unwrap();
    let args = ["dataset", "--instances", list.to_str().unwrap(), "--chunk-size", "4", "--out", d, "--max-iter", "300"];
    ok(&run(&args));
    let l = Dataset::open(&dir).unwrap();
    assert_eq!(l.records.theta, s.records.theta);
    assert_eq!(
        (&l.records.status, &l.records.iterations, &l.records.cost),
        (&s.records.status, &s.records.iterations, &s.records.cost)
    );
    let source = l.meta.settings.instances.as_ref().unwrap();
    assert_eq!((source.count, source.groups), (6, 3));
    // 20% of 3 groups is one whole group: two neighbouring instances.
    let test = &l.meta.split.test_indices;
    assert!(test.len() == 2 && test[0] % 2 == 0 && test[1] == test[0] + 1, "{test:?}");
    assert!(dir.join("instances.jsonl").exists(), "the dataset keeps its list");
    let again = run(&args);
    ok(&again);
    assert!(String::from_utf8_lossy(&again.stderr).contains("complete"));

    // Another list into the same directory, a list of the wrong problem, a bad line.
    std::fs::write(&list, lines[..5].join("\n") + "\n" + &lines[0]).unwrap();
    let out = run(&args);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("instances: list"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(&list, &lines[0]).unwrap();
    let other = tmp.path().join("other");
    let out =
        run(&["dataset", "--instances", list.to_str().unwrap(), "--problem", "pdg", "--out", other.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("lists rover instances"));
    std::fs::write(&list, format!("{}\n{{\"problem\": \"rover\", \"theta\": [1, 2], \"r_dist\": 0.075}}\n", lines[0]))
        .unwrap();
    let out = run(&["dataset", "--instances", list.to_str().unwrap(), "--out", other.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 2: 2 theta values"), "{err}");
    assert!(!other.join("dataset.json").exists());
}

/// A worker given a `dataset.json` whose layout is not its problem's (the records are
/// sized by the file, filled by the solver), or a shard past the file's count: it stops
/// with one line, not a panic.
#[test]
fn a_worker_refuses_a_layout_or_shard_its_dataset_does_not_have() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("pdg");
    ok(&generate(&dir, "pdg", "4", "0", &[]));
    let meta = std::fs::read_to_string(dir.join("dataset.json")).unwrap();
    let worker = |line: &str| {
        let mut child = Command::new(BIN)
            .args(["dataset-worker", "--dir", dir.to_str().unwrap()])
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        use std::io::Write;
        child.stdin.take().unwrap().write_all(line.as_bytes()).unwrap();
        child.wait_with_output().unwrap()
    };
    let refused = |out: Output, needle: &str| {
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.trim_end().lines().count() == 1 && err.contains(needle), "{err}");
    };
    refused(worker("3 0\n"), "shard 3 of 1");
    let mut v: Value = serde_json::from_str(&meta).unwrap();
    v["layout"]["n_w"] = (v["layout"]["n_w"].as_u64().unwrap() + 1).into();
    std::fs::write(dir.join("dataset.json"), v.to_string()).unwrap();
    refused(worker("0 0\n"), "its layout is not this build's pdg problem's");
}
