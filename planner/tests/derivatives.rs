//! Every exact derivative against central finite differences, for the shipped problems,
//! at random points ([`toast_planner::check::derivatives`]: the dense Jacobian and
//! Hessian are compared entry by entry, so an entry missing from the detected sparsity
//! shows up as a mismatch), and the structures' sizes.

use toast_planner::check::derivatives;
use toast_planner::{Nlp, Pdg, Rover};

#[test]
fn rover_derivatives_match_finite_differences() {
    derivatives(Rover::default()).unwrap();
}

#[test]
fn rendezvous_derivatives_match_finite_differences() {
    derivatives(toast_planner::problems::Rendezvous::default()).unwrap();
}

#[test]
fn pdg_derivatives_match_finite_differences() {
    derivatives(Pdg::default()).unwrap();
}

#[test]
fn structures_have_no_duplicates_and_grow_linearly() {
    use std::collections::HashSet;
    let nlp = Nlp::new(Rover::default()).unwrap();
    let (r, c) = nlp.jacobian_structure();
    let jac: HashSet<_> = r.iter().zip(c).collect();
    assert_eq!(jac.len(), nlp.jacobian_nnz());
    assert!(r.iter().all(|&i| i < nlp.n_g()) && c.iter().all(|&j| j < nlp.n_w()));
    let (r, c) = nlp.hessian_structure();
    let hess: HashSet<_> = r.iter().zip(c).collect();
    assert_eq!(hess.len(), nlp.hessian_nnz());

    // Half the horizon, about half the nonzeros: the cost is linear in N.
    let short =
        Nlp::new(Rover::new(toast_planner::RoverParams { nodes: 31, final_time: 15.0, ..Default::default() })).unwrap();
    let ratio = nlp.jacobian_nnz() as f64 / short.jacobian_nnz() as f64;
    assert!((1.9..2.1).contains(&ratio), "Jacobian nnz ratio {ratio}");
    let ratio = nlp.hessian_nnz() as f64 / short.hessian_nnz() as f64;
    assert!((1.9..2.1).contains(&ratio), "Hessian nnz ratio {ratio}");
}
