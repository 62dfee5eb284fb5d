//! `toast-lab relabel` as a user runs it: better optima replace worse labels, and
//! nothing else of the dataset changes.

mod common;

use common::{ok, predictor, run, solver, synthetic_dataset_with_costs};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use toast_planner::dataset::{Dataset, Records};
use toast_planner::{Nlp, Rover};

/// Cost claimed by the labels that a real optimum must replace.
const POOR: f64 = 1e3;

#[test]
fn relabel_replaces_exactly_the_worse_labels_and_keeps_the_dataset_layout() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    // Every third label claims a cost far above any rover optimum; the others claim 0,
    // below any: only the first kind may be replaced.
    synthetic_dataset_with_costs(Rover::default(), &data, 12, |i| if i % 3 == 0 { POOR } else { 0.0 });
    let model = tmp.path().join("model");
    let d = data.to_str().unwrap();
    let common = ["--arch", "ff", "--loss", "mse", "--epochs", "1", "--batch", "4", "--hidden", "8", "--layers", "1"];
    ok(&predictor(&[&["train", "--data", d, "--out", model.to_str().unwrap()], &common[..]].concat()));
    let out = tmp.path().join("relabeled");
    let args = ["relabel", "--model", model.to_str().unwrap(), "--data", d, "--out", out.to_str().unwrap()];
    let printed = run(&args);
    ok(&printed);
    assert!(String::from_utf8_lossy(&printed.stdout).contains("of 12 solved records"));

    let (before, after) = (Dataset::open(&data).unwrap(), Dataset::open(&out).unwrap());
    assert_eq!(after.missing_chunks, 0);
    assert_eq!(after.meta.split, before.meta.split);
    assert_eq!((&after.meta.settings, &after.meta.layout), (&before.meta.settings, &before.meta.layout));
    let (a, b) = (&after.records, &before.records);
    assert_eq!((&a.index, &a.theta), (&b.index, &b.theta));
    let mut nlp = Nlp::new(Rover::default()).unwrap();
    let mut scratch = nlp.scratch();
    let mut replaced = 0;
    for k in 0..a.len() {
        assert!(a.cost[k] <= b.cost[k], "sample {}: cost {} -> {}", a.index[k], b.cost[k], a.cost[k]);
        if a.w_of(k) == b.w_of(k) {
            assert_eq!((a.cost[k], a.lambda_of(k), a.nu_of(k)), (b.cost[k], b.lambda_of(k), b.nu_of(k)));
            continue;
        }
        // A replaced label is a solved optimum of its own theta, its cost its objective.
        replaced += 1;
        assert_eq!(b.cost[k], POOR, "only the poor labels are replaced");
        assert_eq!(a.status[k], 0);
        assert!(a.iterations[k] >= 1);
        nlp.set_theta(a.theta_of(k)).unwrap();
        assert!((nlp.objective(a.w_of(k)) - a.cost[k]).abs() < 1e-9 * (1.0 + a.cost[k]));
        assert!(nlp.violations(a.w_of(k), &mut scratch).total < 1e-6);
        assert_ne!(a.lambda_of(k), b.lambda_of(k));
    }
    assert!(replaced >= 3, "the rover's warm solves succeed: {replaced} of 4 poor labels replaced");
    let pass = &after.meta.relabeled;
    assert_eq!(pass.len(), 1);
    assert_eq!((pass[0].tried, pass[0].improved), (12, replaced));

    // The relabeled dataset trains, and a second pass onto it is refused: nothing is lost.
    let again = tmp.path().join("again");
    ok(&predictor(
        &[&["train", "--data", out.to_str().unwrap(), "--out", again.to_str().unwrap()], &common[..]].concat(),
    ));
    let refused = run(&args);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("already holds a dataset"));
    assert_eq!(Dataset::open(&out).unwrap().records, after.records);
}

/// The synthetic dataset of [`synthetic_dataset_with_costs`] rewritten in chunks of
/// `chunk` records (so that a run can be stopped between chunks).
fn rechunked(dir: &Path, samples: u64, chunk: u64) {
    let tmp = dir.with_extension("one-chunk");
    synthetic_dataset_with_costs(Rover::default(), &tmp, samples, |i| if i % 3 == 0 { POOR } else { 0.0 });
    let mut d = Dataset::open(&tmp).unwrap();
    d.meta.settings.chunk_size = chunk;
    d.save(dir).unwrap();
}

fn train_model(data: &Path, model: &Path) {
    let common = ["--arch", "ff", "--loss", "mse", "--epochs", "1", "--batch", "4", "--hidden", "8", "--layers", "1"];
    ok(&predictor(
        &[&["train", "--data", data.to_str().unwrap(), "--out", model.to_str().unwrap()], &common[..]].concat(),
    ));
}

fn relabel(model: &Path, data: &Path, out: &Path, shard: Option<&str>) -> Output {
    let mut args = vec!["relabel", "--model", model.to_str().unwrap(), "--data", data.to_str().unwrap()];
    args.extend(["--out", out.to_str().unwrap()]);
    if let Some(s) = shard {
        args.extend(["--shard", s]);
    }
    run(&args)
}

/// Every tensor but the solve times equal.
fn same_labels(a: &Records, b: &Records) {
    assert_eq!((&a.index, &a.theta, &a.status, &a.iterations), (&b.index, &b.theta, &b.status, &b.iterations));
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for (x, y) in [(&a.w, &b.w), (&a.lambda, &b.lambda), (&a.nu, &b.nu), (&a.cost, &b.cost)] {
        assert_eq!(bits(x), bits(y));
    }
}

fn one_line_exit_2(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "{err:?} lacks {needle:?}");
}

#[test]
fn a_pass_shard_by_shard_merges_into_the_dataset_of_one_pass() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    rechunked(&data, 12, 2);
    let model = tmp.path().join("model");
    train_model(&data, &model);
    let whole = tmp.path().join("whole");
    ok(&relabel(&model, &data, &whole, None));
    let shards: Vec<PathBuf> = (0..3).map(|i| tmp.path().join(format!("shard-{i}"))).collect();
    for (i, dir) in shards.iter().enumerate() {
        let out = relabel(&model, &data, dir, Some(&format!("{i}/3")));
        ok(&out);
        assert!(String::from_utf8_lossy(&out.stdout).contains(&format!("of 4 solved records of shard {i}/3")));
        let d = Dataset::open(dir).unwrap();
        assert_eq!((d.meta.shard_count, &d.meta.shards, d.records.len()), (3, &vec![i as u64], 4));
        assert_eq!(d.meta.relabeled[0].shards, vec![i as u64]);
    }
    let merged = tmp.path().join("merged");
    let mut args = vec!["dataset", "merge", "--out", merged.to_str().unwrap()];
    args.extend(shards.iter().map(|p| p.to_str().unwrap()));
    ok(&solver(&args));
    let (one, joined) = (Dataset::open(&whole).unwrap(), Dataset::open(&merged).unwrap());
    same_labels(&one.records, &joined.records);
    assert_eq!(joined.meta.relabeled, one.meta.relabeled, "one pass, its counts summed over the shards");
    let pass = &joined.meta.relabeled[0];
    assert!(pass.tried == 12 && pass.improved >= 3 && pass.shards.is_empty(), "{pass:?}");
    assert_eq!((&joined.meta.settings, &joined.meta.split), (&one.meta.settings, &one.meta.split));

    // Two shards merged first, then with the third: the same.
    let two = tmp.path().join("two");
    ok(&solver(&[
        "dataset",
        "merge",
        "--out",
        two.to_str().unwrap(),
        shards[0].to_str().unwrap(),
        shards[2].to_str().unwrap(),
    ]));
    assert_eq!(Dataset::open(&two).unwrap().meta.relabeled[0].shards, vec![0, 2]);
    let three = tmp.path().join("three");
    ok(&solver(&[
        "dataset",
        "merge",
        "--out",
        three.to_str().unwrap(),
        two.to_str().unwrap(),
        shards[1].to_str().unwrap(),
    ]));
    assert_eq!(Dataset::open(&three).unwrap().meta.relabeled, one.meta.relabeled);

    // A shard relabeled by another model is not of the same pass; an unrelabeled one neither.
    let other_model = tmp.path().join("other-model");
    train_model(&data, &other_model);
    let other = tmp.path().join("other");
    ok(&relabel(&other_model, &data, &other, Some("1/3")));
    let refused = tmp.path().join("refused");
    let r = refused.to_str().unwrap();
    one_line_exit_2(
        &solver(&["dataset", "merge", "--out", r, shards[0].to_str().unwrap(), other.to_str().unwrap()]),
        "cannot be merged (relabel pass 1 used model",
    );
    let plain = tmp.path().join("plain");
    let mut d = Dataset::open(&data).unwrap();
    (d.meta.shard_count, d.meta.shards) = (3, vec![1]);
    d.save(&plain).unwrap();
    one_line_exit_2(
        &solver(&["dataset", "merge", "--out", r, shards[0].to_str().unwrap(), plain.to_str().unwrap()]),
        "1 `toast-lab relabel` passes in one input, 0 in another",
    );
    assert!(!refused.join("dataset.json").exists());

    // A shard the data does not hold whole is refused, and so is one of a pass not merged whole.
    one_line_exit_2(
        &relabel(&model, &plain, &tmp.path().join("x"), Some("0/3")),
        "holds 0 of the 4 samples of shard 0/3",
    );
    one_line_exit_2(
        &relabel(&model, &shards[0], &tmp.path().join("x"), Some("1/3")),
        "its labels come from a relabel pass over shards [0] of 3 only",
    );
    // A second pass over a relabeled shard, on its own, is one.
    let second = tmp.path().join("second");
    ok(&relabel(&other_model, &shards[0], &second, Some("0/3")));
    assert_eq!(Dataset::open(&second).unwrap().meta.relabeled.len(), 2);
}

#[test]
fn a_killed_relabel_continues_from_its_chunks() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("rover");
    rechunked(&data, 24, 2);
    let model = tmp.path().join("model");
    train_model(&data, &model);
    let straight = tmp.path().join("straight");
    ok(&relabel(&model, &data, &straight, Some("1/2")));

    let out = tmp.path().join("killed");
    let mut args = vec!["relabel", "--model", model.to_str().unwrap(), "--data", data.to_str().unwrap()];
    args.extend(["--out", out.to_str().unwrap(), "--shard", "1/2"]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_toast-lab"))
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let chunks = || {
        std::fs::read_dir(&out)
            .map(|d| d.flatten().filter(|e| e.file_name().to_string_lossy().ends_with(".safetensors")).count())
            .unwrap_or(0)
    };
    let t0 = Instant::now();
    while chunks() < 2 {
        assert!(child.try_wait().unwrap().is_none(), "the relabel ended before it was killed");
        assert!(t0.elapsed() < Duration::from_secs(600));
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    assert!(!child.wait().unwrap().success());
    let kept = chunks();
    assert!((2..6).contains(&kept), "{kept} of 6 chunks written when killed");
    assert!(!out.join("dataset.json").exists());

    // Another model into the unfinished folder is refused; the same command continues.
    let other_model = tmp.path().join("other-model");
    train_model(&data, &other_model);
    let other = run(&[
        "relabel",
        "--model",
        other_model.to_str().unwrap(),
        "--data",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--shard",
        "1/2",
    ]);
    one_line_exit_2(&other, "holds an unfinished relabel run of another model");
    let resumed = run(&args);
    ok(&resumed);
    assert!(
        String::from_utf8_lossy(&resumed.stdout).contains("chunks kept from the earlier run"),
        "{}",
        String::from_utf8_lossy(&resumed.stdout)
    );
    let (a, b) = (Dataset::open(&straight).unwrap(), Dataset::open(&out).unwrap());
    same_labels(&a.records, &b.records);
    assert_eq!(a.meta.relabeled, b.meta.relabeled);
    assert!(!out.join("relabel.json").exists());
}
