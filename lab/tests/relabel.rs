//! `toast-lab relabel` as a user runs it: better optima replace worse labels, and
//! nothing else of the dataset changes.

mod common;

use common::{ok, predictor, run, synthetic_dataset_with_costs};
use toast_planner::dataset::Dataset;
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
