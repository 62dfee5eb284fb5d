//! The problems this workspace ships, one file each, and the registry its binaries
//! serve. A user's problem lives in the user's crate instead (docs/your-problem.md).

mod pdg;
mod rendezvous;
mod rover;

pub use pdg::{FUEL_MARGIN_KG, Pdg, PdgParams};
pub use rendezvous::{Rendezvous, RendezvousParams};
pub use rover::{OBSTACLE_WEIGHT as ROVER_OBSTACLE_WEIGHT, Rover, RoverParams};

/// The problems the binaries of this workspace serve.
pub type Builtin = crate::problems![Rover, Pdg, Rendezvous];
