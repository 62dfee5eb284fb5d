//! The car's exact derivatives against finite differences (docs/your-problem.md).

#[test]
fn derivatives_match_finite_differences() {
    toast_planner::check::derivatives(car::Car { radius: 0.5 }).unwrap();
}
