//! `toast-lab heldout` as a user runs it: fresh seeds drawn and recorded, or given; the
//! summary recomputable from the solves it records.

mod common;

use common::{ok, run};
use serde_json::Value;
use std::path::Path;

fn shipped(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models").join(name).to_str().unwrap().into()
}

#[test]
fn heldout_solves_fresh_seeds_cold_and_warm_and_records_them() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("given");
    let model = shipped("rover-ff-lagrangian-mse");
    let printed = run(&["heldout", "--model", &model, "--seed", "987654", "--seed", "123", "--count", "4", "--out"]
        .into_iter()
        .chain([out.to_str().unwrap()])
        .collect::<Vec<_>>());
    ok(&printed);
    let md = String::from_utf8_lossy(&printed.stdout);
    assert!(md.contains("| 987654 | 4 |") && md.contains("| 123 | 4 |"), "{md}");
    let report: Value = serde_json::from_str(&std::fs::read_to_string(out.join("heldout.json")).unwrap()).unwrap();
    let instances = report["instances"].as_array().unwrap();
    assert_eq!(instances.len(), 8);
    for seed in report["seeds"].as_array().unwrap() {
        let of: Vec<&Value> = instances.iter().filter(|i| i["seed"] == seed["seed"]).collect();
        assert_eq!(of.len(), 4);
        let mean = |side: &str| of.iter().map(|i| i[side]["time_ms"].as_f64().unwrap()).sum::<f64>() / 4.0;
        let reported = seed["time_reduction_percent"].as_f64().unwrap();
        assert!((reported - 100.0 * (1.0 - mean("warm") / mean("cold"))).abs() < 1e-9, "{reported}");
        assert!(of.iter().all(|i| i["cold"]["iterations"].as_u64().unwrap() >= 1));
    }

    // No seed given: fresh ones, distinct, printed and recorded.
    let drawn = tmp.path().join("drawn");
    let printed =
        run(&["heldout", "--model", &model, "--seeds", "3", "--count", "1", "--out", drawn.to_str().unwrap()]);
    ok(&printed);
    let report: Value = serde_json::from_str(&std::fs::read_to_string(drawn.join("heldout.json")).unwrap()).unwrap();
    let seeds: Vec<u64> = report["seeds"].as_array().unwrap().iter().map(|s| s["seed"].as_u64().unwrap()).collect();
    assert_eq!(seeds.len(), 3);
    assert!(seeds[0] != seeds[1] && seeds[1] != seeds[2] && seeds[0] != seeds[2], "{seeds:?}");
    assert!(seeds.iter().all(|&s| s > 1_000_000), "far from the small seeds datasets use: {seeds:?}");
    let stderr = String::from_utf8_lossy(&printed.stderr);
    assert!(stderr.contains(&seeds[0].to_string()), "{stderr}");

    // A model that is not there: one line, exit 2.
    let missing = run(&["heldout", "--model", tmp.path().join("none").to_str().unwrap()]);
    assert_eq!(missing.status.code(), Some(2));
}

#[test]
fn heldout_side_by_side_shares_the_cold_solves_and_refuses_another_problem() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("both");
    let (a, b) = (shipped("rover-ff-lagrangian-mse"), shipped("rover-ff-lagrangian-mse-dagger2"));
    let printed = run(&[
        "heldout",
        "--model",
        &a,
        "--against",
        &a,
        "--against",
        &b,
        "--seed",
        "4242",
        "--count",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&printed);
    let read = |p: &Path| -> Value { serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap() };
    let (first, same, other) = (
        read(&out.join("heldout.json")),
        read(&out.join("against-1/heldout.json")),
        read(&out.join("against-2/heldout.json")),
    );
    assert_eq!(other["model"], "rover-ff-lagrangian-mse-dagger2");
    let instances = |r: &Value| r["instances"].as_array().unwrap().clone();
    let (f, s, o) = (instances(&first), instances(&same), instances(&other));
    assert_eq!((f.len(), s.len(), o.len()), (3, 3, 3));
    for k in 0..3 {
        // One cold solve per instance, shared by every report, times included.
        assert_eq!(f[k]["cold"], s[k]["cold"]);
        assert_eq!(f[k]["cold"], o[k]["cold"]);
        // The same model twice: the same warm start, so the same iterations and optimum.
        assert_eq!(f[k]["warm"]["iterations"], s[k]["warm"]["iterations"]);
        assert_eq!(f[k]["warm"]["cost"], s[k]["warm"]["cost"]);
    }
    let md = std::fs::read_to_string(out.join("side-by-side.md")).unwrap();
    assert!(md.contains("| 4242 |") && md.contains("| mean |") && md.contains("minus rover-ff-lagrangian-mse"), "{md}");

    // Another problem's model: one line, exit 2.
    let refused = run(&[
        "heldout",
        "--model",
        &a,
        "--against",
        &shipped("rendezvous-ff-lagrangian-mse"),
        "--seed",
        "1",
        "--count",
        "1",
        "--out",
        tmp.path().join("refused").to_str().unwrap(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    let last = stderr.trim().lines().last().unwrap_or_default();
    assert!(last.starts_with("toast-lab: error:") && last.contains("rendezvous model"), "{stderr}");
    assert_eq!(stderr.lines().filter(|l| l.contains("error")).count(), 1, "{stderr}");
}
