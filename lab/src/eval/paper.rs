//! The paper's published numbers (`shared/paper/toast-paper.tex`, Tables 4-6 and the
//! timing claims of its text), printed beside ours by `toast-lab compare`.

/// One row block of the paper's tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRow {
    /// Problem.
    pub problem: &'static str,
    /// Architecture.
    pub arch: &'static str,
    /// Loss.
    pub loss: &'static str,
    /// CV, %.
    pub cv_percent: f64,
    /// AD mean.
    pub ad_mean: f64,
    /// AD standard deviation.
    pub ad_std: f64,
    /// State MSE.
    pub mse_state: f64,
    /// Control MSE.
    pub mse_control: f64,
}

#[allow(clippy::too_many_arguments)] // one table row, cell by cell
const fn row(
    problem: &'static str,
    arch: &'static str,
    loss: &'static str,
    cv_percent: f64,
    ad_mean: f64,
    ad_std: f64,
    mse_state: f64,
    mse_control: f64,
) -> PaperRow {
    PaperRow { problem, arch, loss, cv_percent, ad_mean, ad_std, mse_state, mse_control }
}

/// Table 4 (rover LSTM), Table 6 (rover feedforward), Table 5 (PDG transformer).
pub const TABLES: [PaperRow; 12] = [
    row("rover", "lstm", "mse", 16.54, 22.95, 2.12, 3.53, 0.032),
    row("rover", "lstm", "primal-mse", 13.85, 14.07, 5.98, 0.068, 0.033),
    row("rover", "lstm", "lagrangian", 15.89, 11.00, 5.95, 1.06, 0.033),
    row("rover", "lstm", "lagrangian-grad", 11.21, 8.59, 2.54, 0.809, 0.032),
    row("rover", "lstm", "lagrangian-mse", 13.90, 13.61, 5.95, 0.068, 0.032),
    row("rover", "ff", "mse", 9.42, 17.95, 5.47, 0.157, 0.00093),
    row("rover", "ff", "primal-mse", 12.56, 15.73, 5.04, 0.122, 0.005),
    row("rover", "ff", "lagrangian", 3.75, 11.79, 3.42, 0.981, 0.0035),
    row("rover", "ff", "lagrangian-grad", 2.21, 11.75, 3.48, 0.973, 0.0008),
    row("rover", "ff", "lagrangian-mse", 1.21, 11.66, 3.37, 1.01, 0.00079),
    row("pdg", "transformer", "primal-mse", 34.94, 1.998e11, 1.438e11, 0.1717, 0.5505),
    row("pdg", "transformer", "lagrangian-mse", 26.70, 6.020e10, 6.506e10, 0.1295, 0.2748),
];

/// The paper's row for a model, if it published one.
pub fn row_of(problem: &str, arch: &str, loss: &str) -> Option<&'static PaperRow> {
    TABLES.iter().find(|r| r.problem == problem && r.arch == arch && r.loss == loss)
}

/// The paper's timing claims, as text beside our measured reductions.
pub fn timing_claim(problem: &str, arch: &str) -> Option<&'static str> {
    match (problem, arch) {
        ("rover", "lstm") => Some("up to 63% less mean runtime than the cold start (SQP)"),
        ("rover", "ff") => Some("up to 54% less mean runtime; lagrangian-mse 4 s vs mse 6.22 s"),
        ("pdg", "transformer") => Some("straight line ~500 ms -> under 360 ms (lagrangian-mse, >30% less)"),
        _ => None,
    }
}

/// The reduction of mean runtime the paper reports for the best loss (%).
pub fn claimed_reduction(problem: &str, arch: &str) -> Option<f64> {
    match (problem, arch) {
        ("rover", "lstm") => Some(63.0),
        ("rover", "ff") => Some(54.0),
        ("pdg", "transformer") => Some(30.0),
        _ => None,
    }
}
