//! The histograms a process writes at exit.

use toast_shared::latency::{Stages, Summary, slug};

#[test]
fn stages_are_written_as_percentile_distributions_and_a_summary() {
    let dir = std::env::temp_dir().join(format!("toast-latency-test-{}", std::process::id()));
    let mut s = Stages::new("solver", &["simulator->solver transport", "ipopt solve"]);
    for us in 1..=1000u64 {
        s.record("simulator->solver transport", us * 1000);
    }
    s.record("ipopt solve", 5_000_000);
    s.record("not a stage", 1); // ignored
    s.write(&dir).unwrap();
    assert_eq!(slug("simulator->solver transport"), "simulator-to-solver-transport");
    let hgrm = std::fs::read_to_string(dir.join("solver-simulator-to-solver-transport.hgrm")).unwrap();
    assert!(hgrm.starts_with("       Value     Percentile TotalCount 1/(1-Percentile)"), "{hgrm}");
    assert!(hgrm.contains("Total count    =         1000]"), "{hgrm}");
    let summary: Summary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("solver-summary.json")).unwrap()).unwrap();
    let t = &summary.stages[0];
    assert_eq!((t.count, summary.stages[1].count), (1000, 1));
    assert!((t.p50_us - 500.0).abs() < 1.0 && (t.p99_us - 990.0).abs() < 1.5 && (t.max_us - 1000.0).abs() < 1.0);
    assert!(s.table().contains("ipopt solve"));
    std::fs::remove_dir_all(&dir).unwrap();
}
