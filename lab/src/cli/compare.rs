//! `toast-lab compare`.

use super::{Failure, Outcome};
use crate::eval::paper;
use crate::eval::report::{EvalReport, arch_title, num};
use crate::figures;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::PathBuf;
use toast_planner::{PlanView, Problem, ProblemSettings, ProblemTask, Registry};

/// Compare evaluations of several models: one table per problem and architecture across
/// the losses, with the paper's published numbers (Tables 4-6 and its timing claims)
/// beside ours, and the figures across losses (cost difference against CV, solve-time
/// distributions, PDG trajectories).
///
/// Reads the eval.json that `toast-lab eval` wrote (give the files or their
/// directories). Writes OUT/compare.md and OUT/<problem>-<arch>-*.png; prints the
/// Markdown.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Evaluations: eval.json files or directories holding one.
    #[arg(required = true)]
    evals: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "results")]
    out: PathBuf,
}

/// Loss order of the paper's tables.
fn loss_rank(loss: &str) -> usize {
    ["mse", "primal-mse", "lagrangian", "lagrangian-grad", "lagrangian-mse"]
        .iter()
        .position(|l| *l == loss)
        .unwrap_or(9)
}

fn paper_cell(ours: String, theirs: Option<f64>) -> String {
    match theirs {
        // The paper's figure as it printed it (34.94, 0.00079, 1.998e11).
        Some(t) if t.abs() < 1e4 => format!("{ours} / {t}"),
        Some(t) => format!("{ours} / {t:.3e}"),
        None => format!("{ours} / -"),
    }
}

/// The Markdown of one group of evaluations (same problem and architecture).
fn group_table(problem: &str, arch: &str, reports: &[&EvalReport]) -> String {
    let mut s = String::new();
    let first = reports[0];
    let _ = writeln!(
        s,
        "## {problem}, {} ({} test samples, {} training samples, {} core(s))\n",
        arch_title(arch),
        first.test_samples,
        first.training_samples,
        first.cores
    );
    let _ = writeln!(
        s,
        "| loss | CV (%) ours / paper | AD ours / paper | MSE state ours / paper | MSE control ours / paper | \
         dual sign (%) | warm success (%) | iterations cold -> warm | time ms cold -> warm | mean time reduction (%) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for r in reports {
        let p = &r.prediction;
        let row = paper::row_of(problem, arch, &r.loss);
        let solve = r.solve.as_ref().map_or_else(
            || "| - | - | - | - |".to_string(),
            |v| {
                format!(
                    "| {:.1} | {:.1} -> {:.1} | {:.1} -> {:.1} | {:.1} |",
                    v.warm.success_percent,
                    v.cold.iterations.mean,
                    v.warm.iterations.mean,
                    v.cold.time_ms.mean,
                    v.warm.time_ms.mean,
                    v.time_reduction_percent
                )
            },
        );
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {:.2} {solve}",
            r.loss,
            paper_cell(format!("{:.2}", p.cv_percent), row.map(|x| x.cv_percent)),
            paper_cell(format!("{} +- {}", num(p.ad_mean), num(p.ad_std)), row.map(|x| x.ad_mean)),
            paper_cell(num(p.mse_state), row.map(|x| x.mse_state)),
            paper_cell(num(p.mse_control), row.map(|x| x.mse_control)),
            p.dual_sign_percent,
        );
    }
    if let Some(claim) = paper::timing_claim(problem, arch) {
        let best = reports
            .iter()
            .filter_map(|r| r.solve.as_ref().map(|v| (v.time_reduction_percent, r.loss.as_str())))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        let ours = best.map_or("not solved (run eval --solve)".into(), |(x, l)| format!("{x:.1}% ({l})"));
        let _ = writeln!(s, "\nPaper: {claim}. Ours, best mean time reduction: {ours}.");
    }
    s.push('\n');
    s
}

/// The layout of a problem and the plane of each example, asked of the problem.
struct Views<'a>(&'a [crate::eval::report::Example]);

impl ProblemTask for Views<'_> {
    type Output = (toast_planner::Layout, Vec<PlanView>);

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Self::Output {
        (problem.layout(), self.0.iter().filter_map(|x| problem.plan_view(&x.theta)).collect())
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    let mut reports = Vec::new();
    for path in &args.evals {
        let file = if path.is_dir() { path.join("eval.json") } else { path.clone() };
        reports.push(EvalReport::read(&file).map_err(Failure::input)?);
    }
    let mut groups: BTreeMap<(String, String), Vec<&EvalReport>> = BTreeMap::new();
    for r in &reports {
        groups.entry((r.problem.clone(), r.arch.clone())).or_default().push(r);
    }
    std::fs::create_dir_all(&args.out).map_err(|e| Failure::output(format!("{}: {e}", args.out.display())))?;
    let mut md = String::from(
        "# TOAST evaluations against the paper\n\nOurs / paper per cell (paper: Tables 4-6 of \
         shared/paper/toast-paper.tex). MSE is in min-max units of the test optima; the paper does not say \
         which units it used, so compare its MSE by order only. Times are IPOPT wall times on this machine.\n\n",
    );
    for ((problem, arch), group) in &mut groups {
        group.sort_by_key(|r| loss_rank(&r.loss));
        md.push_str(&group_table(problem, arch, group));
        let file = |what: &str| args.out.join(format!("{problem}-{arch}-{what}.png"));
        let title = format!("{problem}, {}", arch_title(arch));
        let points: Vec<_> = group
            .iter()
            .map(|r| (r.loss.clone(), r.samples.iter().map(|s| (s.cv_percent, s.cost_diff)).collect()))
            .collect();
        figures::cost_vs_violation(&points, &title, &file("cost-vs-cv")).map_err(Failure::internal)?;
        if let Some(with_solve) = group.iter().find(|r| r.solve.is_some()) {
            let mut series = vec![(
                "cold start".to_string(),
                with_solve.samples.iter().filter_map(|s| Some(s.cold.as_ref()?.time_ms)).collect(),
            )];
            for r in group.iter().filter(|r| r.solve.is_some()) {
                series
                    .push((r.loss.clone(), r.samples.iter().filter_map(|s| Some(s.warm.as_ref()?.time_ms)).collect()));
            }
            figures::solve_time_distributions(&series, &title, &file("solve-times")).map_err(Failure::internal)?;
        }
        // The problem at its default settings draws the plane (the paper's problems'
        // evaluations record none other); a problem this binary does not serve is left out.
        let series: Vec<_> = group.iter().map(|r| (r.loss.clone(), r.examples.clone())).collect();
        if let Some((_, first)) = series.iter().find(|s| !s.1.is_empty())
            && let Ok((layout, views)) = R::run(problem, &ProblemSettings::new(), Views(first))
            && !views.is_empty()
            && views.len() == first.len()
        {
            let drawn: Vec<_> = series.into_iter().filter(|s| s.1.len() >= views.len()).collect();
            figures::trajectories(&drawn, &views, &layout, &title, &file("trajectories")).map_err(Failure::internal)?;
        }
    }
    std::fs::write(args.out.join("compare.md"), &md)
        .map_err(|e| Failure::output(format!("{}: {e}", args.out.display())))?;
    toast_shared::out!("{md}")?;
    eprintln!("compare: wrote {}", args.out.display());
    Ok(())
}
