//! The sparse symmetric indefinite solver that IPOPT calls for toast-rt's KKT systems
//! (`linear_solver faer`): faer's sparse LDL^T with the inertia read off its pivots.
//!
//! Why not MUMPS: on these small systems (the rover's is 1455 x 1455 with ~4k
//! nonzeros) MUMPS spends most of its time outside the arithmetic: its analysis, which
//! IPOPT redoes on every solve, and the frontal bookkeeping of every factorization.
//! Here the analysis (AMD ordering, elimination tree, supernodes) is done once per
//! sparsity structure and kept for the life of the process ([`analysis`]), and a
//! factorization is one pass of faer's simplicial or supernodal LDL^T ([`ldlt`]).
//!
//! What it gives up against MUMPS: pivoting. An LDL^T without pivoting exists for any
//! ordering of a quasi-definite matrix, so the constraint rows get a small static
//! regularization (`-epsilon` on their diagonal), and tiny pivots are replaced by a
//! small one of the same sign. The inertia (negative pivots, by Sylvester's law of
//! inertia) is then that of the regularized matrix; IPOPT's own iterative refinement
//! on the unregularized system removes the regularization's error, and when it cannot,
//! IPOPT asks for more quality ([`KktSolver::increase_quality`]: less regularization).
//!
//! The layout IPOPT's augmented system has, relied on to place the static
//! regularization: primal and slack rows first, then the constraint rows, as many as
//! the negative eigenvalues IPOPT expects (`StdAugSystemSolver`'s `[x, s, c, d]`).

pub mod analysis;
pub mod ldlt;
mod pattern;
pub mod stats;

pub use ldlt::{FactorError, Inertia, KktSettings, KktSolver};
pub use pattern::{PatternError, Triplets};
pub use stats::Counters;
