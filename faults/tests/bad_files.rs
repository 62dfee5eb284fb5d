//! Property tests: every reader of a file the binaries read, given random bytes and bad
//! versions of a good file (`toast_faults::mutate`: cuts, flips, random values in random
//! fields), returns an error or a value and never panics. A panic fails the property.
//!
//! Cases per property: `PROPTEST_CASES`, default 1,000 (10,000 bad files over the ten
//! properties), of a fixed seed unless `PROPTEST_RNG_SEED` says otherwise; failures are
//! kept in `tests/regressions/bad_files.txt` and replayed first (`common`). The cases
//! found so far are also plain tests at the end. The good files are made here: instance
//! files and a small dataset by the `toast-solver` binary that `cargo test` builds beside
//! this test, a shipped model and evaluation, a latency summary, a record line.

mod common;
mod workspace;

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use toast_faults::mutate::{self, Rng};
use workspace::{bin, root};

/// The good files, made once for every property.
struct Good {
    _dir: tempfile::TempDir,
    instance: PathBuf,
    solution: PathBuf,
    list: String,
    dataset: PathBuf,
    chunk: PathBuf,
    record: String,
    summary: PathBuf,
    model: PathBuf,
    eval: PathBuf,
}

fn good() -> &'static Good {
    static GOOD: OnceLock<Good> = OnceLock::new();
    GOOD.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let solver = bin("toast-solver");
        let run = |args: &[&str]| {
            let out = std::process::Command::new(&solver).args(args).output().unwrap();
            assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        };
        let inst = d.join("inst");
        run(&["sample", "--problem", "rover", "--count", "1", "--seed", "0", "--out", inst.to_str().unwrap()]);
        let instance = inst.join("rover-s0-00000.json");
        let solution = d.join("solution.json");
        run(&["solve", "--instance", instance.to_str().unwrap(), "--out", solution.to_str().unwrap()]);
        let dataset = d.join("dataset");
        run(&[
            "dataset",
            "--problem",
            "rover",
            "--samples",
            "2",
            "--chunk-size",
            "2",
            "--jobs",
            "1",
            "--out",
            dataset.to_str().unwrap(),
        ]);
        let chunk = std::fs::read_dir(&dataset)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|p| p.extension().is_some_and(|x| x == "safetensors"))
            .expect("a chunk");
        let text = std::fs::read_to_string(&instance).unwrap();
        let mut line: serde_json::Value = serde_json::from_str(&text).unwrap();
        line["group"] = "seed0-phase0-scenario0".into();
        line["step"] = 3.into();
        let list = format!("{line}\n{line}\n");
        let record = serde_json::json!({
            "phase": 0, "scenario": 0, "step": 1, "seq": 2, "answered": true, "status": 0, "solved": true,
            "iterations": 7, "ipopt_us": 1500.0, "warm": "predictor", "warm_source": "shift", "predictor": "shift",
            "predictor_compute_us": 9.0, "applied": "solver", "cost": 12.5, "cycle_us": 2000.0,
            "solver_to_simulator_us": 60.0, "distance": 4.5, "goal_distance": 4.7, "reached": false,
            "budget_ms": 95.0, "timed_out": false, "late": 0, "event": null, "clamped": 0
        })
        .to_string();
        let mut stages = toast_shared::latency::Stages::new("solver", &["ipopt solve", "cycle"]);
        for ns in [1000, 2000, 3000] {
            stages.record("ipopt solve", ns);
        }
        let run_dir = d.join("run");
        std::fs::create_dir_all(&run_dir).unwrap();
        stages.finish_quietly(&run_dir).unwrap();
        let summary = run_dir.join("solver-summary.json");
        assert!(summary.exists());
        let good = Good {
            instance,
            solution,
            list,
            dataset,
            chunk,
            record,
            summary,
            model: root().join("models/rover-ff-lagrangian-mse"),
            eval: root().join("models/rover-ff-lagrangian-mse.eval/eval.json"),
            _dir: dir,
        };
        good.check();
        good
    })
}

impl Good {
    /// The good files read as good: what the properties damage is accepted undamaged.
    fn check(&self) {
        toast_planner::files::read_instance(&self.instance).unwrap();
        toast_planner::files::read_solution(&self.solution).unwrap();
        let t = tempfile::tempdir().unwrap();
        std::fs::write(t.path().join("l.jsonl"), &self.list).unwrap();
        toast_planner::dataset::InstanceList::read(&t.path().join("l.jsonl")).unwrap();
        toast_planner::dataset::Dataset::open(&self.dataset).unwrap();
        std::fs::write(t.path().join("records.jsonl"), format!("{}\n", self.record)).unwrap();
        assert_eq!(toast_simulator::record::read_records(&t.path().join("records.jsonl")).unwrap().len(), 1);
        assert_eq!(toast_simulator::record::read_summaries(self.summary.parent().unwrap()).unwrap().len(), 1);
        toast_predictor::model_file::ModelFile::read(&self.model.with_extension("json")).unwrap();
        toast_predictor::infer::Predictor::load(&self.model, toast_planner::Rover::default()).unwrap();
        toast_lab::eval::report::EvalReport::read(&self.eval).unwrap();
        let starts = t.path().join("starts");
        std::fs::create_dir_all(&starts).unwrap();
        std::fs::copy(&self.instance, starts.join("rover-s0-00000.json")).unwrap();
        toast_simulator::starts::read_starts(&starts, "rover", 1).unwrap();
    }
}

fn config() -> ProptestConfig {
    common::config(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/regressions/bad_files.txt"), 1000)
}

/// A bad input: random bytes, or (seed) a damaged version of the good file.
#[derive(Debug, Clone)]
enum Bad {
    Bytes(Vec<u8>),
    Mutated(u64),
}

fn bad() -> impl Strategy<Value = Bad> {
    prop_oneof![
        1 => proptest::collection::vec(any::<u8>(), 0..1024).prop_map(Bad::Bytes),
        4 => any::<u64>().prop_map(Bad::Mutated),
    ]
}

/// `bad` applied to `good` (text), as a JSON file or JSON lines.
fn json_bytes(bad: &Bad, good: &str, lines: bool) -> Vec<u8> {
    match bad {
        Bad::Bytes(b) => b.clone(),
        Bad::Mutated(seed) if lines => mutate::mutate_jsonl_file(&mut Rng::new(*seed, 0), good),
        Bad::Mutated(seed) => mutate::mutate_json_file(&mut Rng::new(*seed, 0), good),
    }
}

fn tensor_bytes(bad: &Bad, good: &[u8]) -> Vec<u8> {
    match bad {
        Bad::Bytes(b) => b.clone(),
        Bad::Mutated(seed) => mutate::mutate_safetensors(&mut Rng::new(*seed, 0), good),
    }
}

/// An error, when there is one, is a message of one line or more words: never empty.
fn said<T, E: std::fmt::Display>(r: Result<T, E>) -> Result<(), TestCaseError> {
    if let Err(e) = r {
        prop_assert!(!e.to_string().trim().is_empty(), "an empty error message");
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn instance_files(b in bad()) {
        instance_files_case(&b)?;
    }

    #[test]
    fn solution_files(b in bad()) {
        solution_files_case(&b)?;
    }

    #[test]
    fn instance_lists(b in bad()) {
        instance_lists_case(&b)?;
    }

    #[test]
    fn dataset_descriptions(b in bad()) {
        dataset_descriptions_case(&b)?;
    }

    #[test]
    fn dataset_chunks(b in bad()) {
        dataset_chunks_case(&b)?;
    }

    #[test]
    fn model_descriptions(b in bad()) {
        model_descriptions_case(&b)?;
    }

    #[test]
    fn model_weights(b in bad()) {
        model_weights_case(&b)?;
    }

    #[test]
    fn cycle_records(b in bad()) {
        cycle_records_case(&b)?;
    }

    #[test]
    fn latency_summaries(b in bad()) {
        latency_summaries_case(&b)?;
    }

    #[test]
    fn evaluations(b in bad()) {
        evaluations_case(&b)?;
    }
}

fn instance_files_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("i.json");
    std::fs::write(&f, json_bytes(b, &std::fs::read_to_string(&g.instance).unwrap(), false)).unwrap();
    said(toast_planner::files::read_instance(&f))?;
    // The same file as a scenario start.
    std::fs::rename(&f, t.path().join("rover-s0-00000.json")).unwrap();
    said(toast_simulator::starts::read_starts(t.path(), "rover", 1))?;
    Ok(())
}

fn solution_files_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("s.json");
    std::fs::write(&f, json_bytes(b, &std::fs::read_to_string(&g.solution).unwrap(), false)).unwrap();
    said(toast_planner::files::read_solution(&f))?;
    Ok(())
}

fn instance_lists_case(b: &Bad) -> Result<(), TestCaseError> {
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("l.jsonl");
    std::fs::write(&f, json_bytes(b, &good().list, true)).unwrap();
    said(toast_planner::dataset::InstanceList::read(&f))?;
    Ok(())
}

fn dataset_descriptions_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d");
    copy_dir(&g.dataset, &d);
    let text = std::fs::read_to_string(d.join("dataset.json")).unwrap();
    std::fs::write(d.join("dataset.json"), json_bytes(b, &text, false)).unwrap();
    said(toast_planner::dataset::DatasetMeta::read(&d))?;
    said(toast_planner::dataset::Dataset::open(&d))?;
    Ok(())
}

fn dataset_chunks_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d");
    copy_dir(&g.dataset, &d);
    let c = d.join(g.chunk.file_name().unwrap());
    std::fs::write(&c, tensor_bytes(b, &std::fs::read(&g.chunk).unwrap())).unwrap();
    said(toast_planner::dataset::Records::read(&c, 19, 486, 669))?;
    said(toast_planner::dataset::Dataset::open(&d))?;
    Ok(())
}

fn model_descriptions_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let m = t.path().join("m");
    let text = std::fs::read_to_string(g.model.with_extension("json")).unwrap();
    std::fs::write(m.with_extension("json"), json_bytes(b, &text, false)).unwrap();
    std::fs::copy(g.model.with_extension("safetensors"), m.with_extension("safetensors")).unwrap();
    said(toast_predictor::model_file::ModelFile::read(&m.with_extension("json")))?;
    said(toast_predictor::infer::Predictor::load(&m, toast_planner::Rover::default()))?;
    Ok(())
}

fn model_weights_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let m = t.path().join("m");
    std::fs::copy(g.model.with_extension("json"), m.with_extension("json")).unwrap();
    let w = std::fs::read(g.model.with_extension("safetensors")).unwrap();
    std::fs::write(m.with_extension("safetensors"), tensor_bytes(b, &w)).unwrap();
    said(toast_predictor::infer::Predictor::load(&m, toast_planner::Rover::default()))?;
    Ok(())
}

fn cycle_records_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("records.jsonl");
    std::fs::write(&f, json_bytes(b, &format!("{}\n{}\n", g.record, g.record), true)).unwrap();
    said(toast_simulator::record::read_records(&f))?;
    Ok(())
}

fn latency_summaries_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(&g.summary).unwrap();
    std::fs::write(t.path().join("solver-summary.json"), json_bytes(b, &text, false)).unwrap();
    said(toast_simulator::record::read_summaries(t.path()))?;
    Ok(())
}

fn evaluations_case(b: &Bad) -> Result<(), TestCaseError> {
    let g = good();
    let t = tempfile::tempdir().unwrap();
    let f = t.path().join("eval.json");
    std::fs::write(&f, json_bytes(b, &std::fs::read_to_string(&g.eval).unwrap(), false)).unwrap();
    said(toast_lab::eval::report::EvalReport::read(&f))?;
    Ok(())
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// The cases the properties found, replayed as they were drawn (the regression file
/// replays them too, by proptest's seed; these stay whatever the strategies become).
mod found {
    use super::*;

    /// Issue 40: `output_map.n_g` set to 18446744073709551615 (the mutation of this seed)
    /// overflowed `ModelFile::check`'s sum of the sizes (a panic in a debug build).
    #[test]
    fn model_description_with_a_size_of_u64_max() {
        model_descriptions_case(&Bad::Mutated(6204429630278914501)).unwrap();
    }

    /// Found by a fresh seed before the fix (the `cc b6d2...` line of the regression
    /// file): `output_map.nu` of 18446744073709551615, whose product `steps x nu`
    /// overflowed in `OutputMap::n_controls`.
    #[test]
    fn model_description_with_steps_x_nu_past_u64() {
        model_descriptions_case(&Bad::Mutated(17095512709961204100)).unwrap();
    }

    /// Found by the release run of 12,000 cases of seed 88803034113765681 (killed by the
    /// kernel at 24 GB): the mutator grew an array by 5000 copies of a 200,000-long one
    /// before the reader saw the file. The growth is bounded now (`toast_faults::mutate`).
    #[test]
    fn instance_file_whose_damage_grew_without_bound() {
        instance_files_case(&Bad::Mutated(8806761434348767531)).unwrap();
    }
}
