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
