//! `toast-solver problems`: what the registry of this binary holds.

use super::Outcome;
use toast_planner::Registry;
use toast_shared::outln;

/// List the problems this binary serves: their sizes (states, controls, nodes; theta,
/// w and g), their settings with defaults, whether they have the closed-loop part, and
/// their scenario events.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs the command.
pub fn run<R: Registry>(_: Args) -> Outcome {
    let infos = R::describe().map_err(super::Failure::internal)?;
    for p in infos {
        let l = p.layout;
        let sizes = format!("nx {}, nu {}, N {}; theta {}, w {}, g {}", l.nx, l.nu, l.nodes, p.n_theta, p.n_w, p.n_g);
        if p.about.is_empty() {
            outln!("{}: {sizes}", p.name)?;
        } else {
            outln!("{}: {}\n  {sizes}", p.name, p.about)?;
        }
        for s in p.settings {
            outln!("  --set {}={} (default): {}", s.name, s.default, s.about)?;
        }
        match (p.mission, p.events.is_empty()) {
            (false, _) => outln!("  closed loop: no mission part (no goal distance, arrival, noise scale or events)")?,
            (true, true) => outln!("  closed loop: mission part, no scenario events")?,
            (true, false) => outln!("  closed loop: mission part; events {}", p.events.join(", "))?,
        }
    }
    Ok(())
}
