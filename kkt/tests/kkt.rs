//! The KKT solver against dense linear algebra on random saddle-point systems of
//! IPOPT's layout (primal rows, then constraint rows).

use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};
use toast_kkt::{Counters, FactorError, KktSolver, Triplets};

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// A random `[H J^T; J 0]` with `n` primal and `m` constraint rows; `h_shift` moves
/// the Hessian's diagonal (negative values make it indefinite).
fn kkt(rng: &mut ChaCha8Rng, n: usize, m: usize, h_shift: f64) -> DMatrix<f64> {
    let dim = n + m;
    let mut a = DMatrix::zeros(dim, dim);
    for i in 0..n {
        a[(i, i)] = 2.0 + uniform(rng) + h_shift;
        if i + 1 < n && rng.next_u32() % 2 == 0 {
            let v = uniform(rng) * 0.5;
            a[(i, i + 1)] = v;
            a[(i + 1, i)] = v;
        }
    }
    for c in 0..m {
        // A banded Jacobian with a dominant entry: full row rank.
        let j = c * n / m;
        a[(n + c, j)] = 1.0 + uniform(rng).abs();
        a[(j, n + c)] = a[(n + c, j)];
        for k in 1..3 {
            if j + k < n {
                let v = uniform(rng) * 0.3;
                a[(n + c, j + k)] = v;
                a[(j + k, n + c)] = v;
            }
        }
    }
    a
}

/// IPOPT's triplets (1-based) of a dense symmetric matrix: its structural nonzeros only,
/// so that the constraint block has no diagonal entries (the solver adds them). In
/// reverse order, every third entry from the upper triangle and every fifth one split
/// into two halves: the solver must sort, fold and sum.
fn triplets(a: &DMatrix<f64>) -> (Vec<i32>, Vec<i32>, Vec<f64>) {
    let (mut rows, mut cols, mut v) = (Vec::new(), Vec::new(), Vec::new());
    let mut count = 0;
    for j in (0..a.ncols()).rev() {
        for i in (j..a.nrows()).rev() {
            if a[(i, j)] == 0.0 {
                continue;
            }
            count += 1;
            let (r, c) = if count % 3 == 0 { (j, i) } else { (i, j) };
            let parts: &[f64] = if count % 5 == 0 { &[0.5, 0.5] } else { &[1.0] };
            for part in parts {
                rows.push(r as i32 + 1);
                cols.push(c as i32 + 1);
                v.push(a[(i, j)] * part);
            }
        }
    }
    (rows, cols, v)
}

fn structure<'a>(dim: usize, rows: &'a [i32], cols: &'a [i32]) -> Triplets<'a> {
    Triplets { dim, rows, cols, base: 1 }
}

fn negative_eigenvalues(a: &DMatrix<f64>) -> usize {
    a.clone().symmetric_eigen().eigenvalues.iter().filter(|&&e| e < 0.0).count()
}

/// Solves `a x = b` with the factorization and iterative refinement on `a` itself, as
/// IPOPT does; returns the relative residual.
fn refined_residual(solver: &mut KktSolver, a: &DMatrix<f64>, b: &DVector<f64>) -> f64 {
    let mut x = DVector::zeros(b.len());
    for _ in 0..5 {
        let mut r: Vec<f64> = (b - a * &x).iter().copied().collect();
        solver.solve(&mut r).unwrap();
        x += DVector::from_vec(r);
    }
    (b - a * &x).amax() / b.amax()
}

#[test]
fn the_inertia_and_solutions_match_dense_linear_algebra() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (case, &(n, m, shift)) in [(40, 15, 0.0), (60, 30, -2.5), (120, 50, -1.0), (30, 29, 0.5)].iter().enumerate() {
        let a = kkt(&mut rng, n, m, shift);
        let (rows, cols, values) = triplets(&a);
        let mut solver = KktSolver::default();
        solver.analyze(structure(n + m, &rows, &cols)).unwrap();
        let inertia = solver.factor(&values, m).unwrap();
        assert_eq!(inertia.negative, negative_eigenvalues(&a), "case {case}: inertia");
        let b = DVector::from_fn(n + m, |_, _| uniform(&mut rng));
        let residual = refined_residual(&mut solver, &a, &b);
        assert!(residual < 1e-12, "case {case}: residual {residual:e}");
    }
}

#[test]
fn a_wrong_inertia_is_seen_and_multiple_right_hand_sides_are_solved() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (n, m) = (50, 20);
    // Strongly indefinite Hessian: more negative eigenvalues than constraints.
    let a = kkt(&mut rng, n, m, -4.0);
    let expected = negative_eigenvalues(&a);
    assert!(expected > m);
    let (rows, cols, values) = triplets(&a);
    let mut solver = KktSolver::default();
    solver.analyze(structure(n + m, &rows, &cols)).unwrap();
    assert_eq!(solver.factor(&values, m).unwrap().negative, expected);
    // Two right-hand sides at once equal two solves.
    let b1: Vec<f64> = (0..n + m).map(|_| uniform(&mut rng)).collect();
    let b2: Vec<f64> = (0..n + m).map(|_| uniform(&mut rng)).collect();
    let mut both = [b1.clone(), b2.clone()].concat();
    solver.solve(&mut both).unwrap();
    let (mut x1, mut x2) = (b1, b2);
    solver.solve(&mut x1).unwrap();
    solver.solve(&mut x2).unwrap();
    assert_eq!(both, [x1, x2].concat());
}

#[test]
fn the_analysis_is_reused_for_a_structure_seen_before() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // A size no other test uses, so the counters see this test's structure only.
    let a = kkt(&mut rng, 77, 33, 0.0);
    let (rows, cols, values) = triplets(&a);
    let before = Counters::now();
    for _ in 0..3 {
        let mut solver = KktSolver::default();
        solver.analyze(structure(110, &rows, &cols)).unwrap();
        solver.factor(&values, 33).unwrap();
    }
    let work = Counters::now().since(&before);
    // Other tests run in parallel threads: at least this test's work, one miss at most.
    assert!(work.analysis_hits >= 2, "{work:?}");
    assert!(work.factorizations >= 3, "{work:?}");
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let mut solver = KktSolver::default();
    assert!(solver.factor(&[1.0], 0).is_err());
    assert!(solver.solve(&mut [1.0]).is_err());
    assert!(solver.analyze(structure(2, &[1, 2], &[1])).is_err(), "lengths differ");
    assert!(solver.analyze(structure(2, &[1, 3], &[1, 1])).is_err(), "outside the matrix");
    solver.analyze(structure(2, &[1, 2], &[1, 2])).unwrap();
    assert!(solver.factor(&[1.0], 0).is_err(), "too few values");
    assert!(solver.solve(&mut [1.0, 2.0]).is_err(), "solve before a factorization");
    // Zero pivots are replaced (a saddle point's may be structural), a NaN is refused.
    assert_eq!(solver.factor(&[0.0, 0.0], 0).unwrap().regularized, 2);
    assert!(solver.factor(&[f64::NAN, 1.0], 0).is_err());
    solver.factor(&[2.0, -4.0], 0).unwrap();
    let mut rhs = [2.0, 2.0, 4.0, 4.0, 6.0];
    assert!(solver.solve(&mut rhs).is_err(), "length not a multiple of the dimension");
    let mut rhs = [2.0, 2.0];
    solver.solve(&mut rhs).unwrap();
    assert_eq!(rhs, [1.0, -0.5]);
}

/// An exactly singular matrix with an inconsistent right-hand side: refinement cannot
/// reach the tolerance, and the first solve reports the matrix singular (what IPOPT
/// answers with its perturbation for singular systems, as it does for MUMPS's zero
/// pivot).
#[test]
fn a_singular_matrix_is_reported_by_its_first_solve() {
    let a = DMatrix::from_row_slice(3, 3, &[1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, -2.0]);
    let (rows, cols, values) = triplets(&a);
    let mut solver = KktSolver::default();
    solver.analyze(structure(3, &rows, &cols)).unwrap();
    solver.factor(&values, 0).unwrap();
    let mut rhs = [1.0, 0.0, 1.0];
    assert!(matches!(solver.solve(&mut rhs), Err(FactorError::Inaccurate { .. })));
    // A later solve with the same factor is not asked about the matrix again.
    let mut rhs = [1.0, 0.0, 1.0];
    assert!(solver.solve(&mut rhs).is_ok());
}
