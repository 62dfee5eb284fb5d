//! `toast-lab sensitivity`.

use super::{Failure, Outcome};
use crate::eval::sensitivity;
use crate::figures;
use std::fmt::Write;
use std::path::PathBuf;

/// The loss-sensitivity study of the paper (Fig. 3): a rover instance with N = 4 nodes
/// and two obstacles is solved by IPOPT; its optimum, multipliers clipped to [-1, 1], is
/// perturbed in the states x, the controls u, the multipliers lambda, or all of them, at
/// log-spaced scales from 1e-6 to 1e-2, and each loss of SPEC section 6 is divided by the
/// scale (by the summed norms of the differences for "all").
///
/// Writes OUT/sensitivity.json, OUT/sensitivity.png and OUT/sensitivity.md (the values at
/// three scales); prints the Markdown.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Seed of the instance and of the perturbation directions.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Perturbation scales, 2 to 10,000 (the paper: 100); each costs a few loss
    /// evaluations per curve, and the figure shows no more.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(2..=10_000))]
    scales: u64,
}

/// Runs the command.
pub fn run(args: Args) -> Outcome {
    // Within 2..=10,000 (the parser's range): fits any usize.
    let scales = usize::try_from(args.scales).map_err(|_| Failure::input("--scales is too large"))?;
    let study = sensitivity::run(args.seed, scales).map_err(Failure::internal)?;
    std::fs::create_dir_all(&args.out).map_err(|e| Failure::output(format!("{}: {e}", args.out.display())))?;
    toast_planner::files::write_json(&args.out.join("sensitivity.json"), &study).map_err(Failure::output)?;
    let panels: Vec<_> = sensitivity::GROUPS
        .iter()
        .map(|g| {
            let lines =
                study.curves.iter().filter(|c| c.group == *g).map(|c| (c.loss.clone(), c.points.clone())).collect();
            (g.to_string(), lines)
        })
        .collect();
    let title = format!("Loss sensitivity at an N = 4 rover optimum ({} IPOPT iterations)", study.iterations);
    figures::sensitivity(&panels, &title, &args.out.join("sensitivity.png")).map_err(Failure::internal)?;
    let mut md = String::from(
        "# Loss sensitivity (paper Fig. 3): loss / scale\n\n| perturbed | loss | 1e-6 | 1e-4 | 1e-2 |\n|---|---|---|---|---|\n",
    );
    for c in &study.curves {
        let at = |target: f64| {
            c.points
                .iter()
                .min_by(|a, b| (a.0.log10() - target).abs().total_cmp(&(b.0.log10() - target).abs()))
                .map_or(f64::NAN, |p| p.1)
        };
        let _ = writeln!(md, "| {} | {} | {:.3e} | {:.3e} | {:.3e} |", c.group, c.loss, at(-6.0), at(-4.0), at(-2.0));
    }
    std::fs::write(args.out.join("sensitivity.md"), &md)
        .map_err(|e| Failure::output(format!("{}: {e}", args.out.display())))?;
    toast_shared::out!("{md}")?;
    Ok(())
}
