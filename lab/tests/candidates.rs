//! The merit study's closed loop: whose solution it follows, and what each cycle records.

use toast_lab::candidates::{Follow, StudyOptions, study};
use toast_planner::{EventSchedule, Rover};
use toast_predictor::infer::Predictor;
use toast_solver::SolverOptions;

fn run(follow: Follow) -> Vec<toast_lab::candidates::Cycle> {
    let stem = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/rover-ff-lagrangian-mse-dagger2");
    let model = Predictor::load(&stem, Rover::default()).unwrap();
    let opts = StudyOptions {
        scenarios: 1,
        cycles: 4,
        seed: 1,
        events: EventSchedule::none(),
        noise: 0.0,
        starts: Vec::new(),
        follow,
    };
    let (cycles, report) = study(
        Rover::default(),
        &toast_planner::ProblemSettings::parse(&["r_dist=0.075"]).unwrap(),
        model,
        SolverOptions::default(),
        &opts,
        |_| {},
    )
    .unwrap();
    assert_eq!(report.all.cycles, cycles.len());
    cycles
}

#[test]
fn the_loop_follows_the_selected_candidate_or_the_network_and_records_both_cold_starts() {
    for follow in [Follow::Selected, Follow::Network] {
        let cycles = run(follow);
        assert_eq!(cycles.len(), 4, "{follow:?}");
        for c in &cycles {
            match follow {
                Follow::Selected => assert_eq!(c.followed, c.selected),
                Follow::Network => assert_eq!(c.tried[c.followed].source, "network"),
            }
            // The SPEC cold start, solved with the cold and with the warm settings.
            assert!(c.cold_iterations > 0 && c.cold_phase_iterations > 0, "{c:?}");
        }
        // After the start the last plan's re-uses are offered too.
        assert!(cycles[1..].iter().all(|c| c.tried.len() == 3), "{follow:?}");
    }
}
