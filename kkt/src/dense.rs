//! The pivoting fallback: a dense Bunch-Kaufman LBL^T of a KKT matrix whose unpivoted
//! sparse factor cannot give an accurate solve.
//!
//! Why: without pivoting, a nearly singular or badly scaled KKT matrix (large
//! multipliers, barrier terms many orders apart) leaves errors in the factor that
//! iterative refinement cannot remove. MUMPS pivots there and IPOPT goes on. Calling such
//! a matrix singular instead sent IPOPT to perturbations and to its restoration phase
//! where MUMPS's IPOPT took a plain step (docs/linear-solver.md, "The pivoting
//! fallback"). The systems here are small (PDG 442 rows, the rover 1455), so a dense
//! factorization with pivoting is affordable for the few matrices that need it; the
//! working memory is allocated at the first such matrix and kept.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::lblt;
use faer::perm::PermRef;
use faer::{ColMut, ColRef, Conj, MatMut, MatRef, Par};

/// One dense LBL^T: `P A P^T = L B L^T`, `B` block diagonal with 1x1 and 2x2 blocks.
pub(crate) struct DenseLblt {
    dim: usize,
    /// The matrix, column-major, then `L` below the diagonal.
    a: Vec<f64>,
    /// The diagonal of `B`.
    diag: Vec<f64>,
    /// The subdiagonal of `B`: nonzero at `k` where `(k, k + 1)` is a 2x2 block.
    subdiag: Vec<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
}

/// A dense factor of a matrix with a zero or non-finite pivot: singular.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct DenseSingular;

impl DenseLblt {
    pub(crate) fn new(dim: usize) -> Self {
        let params = Default::default();
        let factor_req = lblt::factor::cholesky_in_place_scratch::<usize, f64>(dim, Par::Seq, params);
        let solve_req = lblt::solve::solve_in_place_scratch::<usize, f64>(dim, 1, Par::Seq);
        Self {
            dim,
            a: vec![0.0; dim * dim],
            diag: vec![0.0; dim],
            subdiag: vec![0.0; dim],
            perm: vec![0; dim],
            perm_inv: vec![0; dim],
            factor_mem: MemBuffer::new(factor_req),
            solve_mem: MemBuffer::new(solve_req),
        }
    }

    pub(crate) fn dim(&self) -> usize {
        self.dim
    }

    /// Factors the symmetric matrix whose one triangle is in compressed columns
    /// (`col_ptr`, `row_idx`, `values`, of this dimension); returns its number of
    /// negative eigenvalues (exact, up to rounding: Sylvester's law on `B`).
    pub(crate) fn factor(
        &mut self,
        col_ptr: &[usize],
        row_idx: &[usize],
        values: &[f64],
    ) -> Result<usize, DenseSingular> {
        let n = self.dim;
        self.a.fill(0.0);
        for j in 0..n {
            for (&i, &v) in row_idx[col_ptr[j]..col_ptr[j + 1]].iter().zip(&values[col_ptr[j]..col_ptr[j + 1]]) {
                // Both triangles: the factorization reads the lower one.
                self.a[j * n + i] = v;
                self.a[i * n + j] = v;
            }
        }
        if self.a.iter().any(|v| !v.is_finite()) {
            return Err(DenseSingular);
        }
        let a = MatMut::from_column_major_slice_mut(&mut self.a, n, n);
        let subdiag = ColMut::from_slice_mut(&mut self.subdiag).as_diagonal_mut();
        let stack = MemStack::new(&mut self.factor_mem);
        lblt::factor::cholesky_in_place(
            a,
            subdiag,
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            stack,
            Default::default(),
        );
        for k in 0..n {
            self.diag[k] = self.a[k * n + k];
        }
        self.negative_eigenvalues()
    }

    /// The inertia of `B`: a 1x1 block counts by its sign, a 2x2 block `[a b; b c]` has
    /// one negative eigenvalue when `ac - b^2 < 0`, two when it is positive and `a < 0`.
    fn negative_eigenvalues(&self) -> Result<usize, DenseSingular> {
        let (d, s) = (&self.diag, &self.subdiag);
        let mut negative = 0;
        let mut k = 0;
        while k < self.dim {
            if s[k] == 0.0 || k + 1 == self.dim {
                if d[k] == 0.0 || !d[k].is_finite() {
                    return Err(DenseSingular);
                }
                negative += usize::from(d[k] < 0.0);
                k += 1;
            } else {
                let det = d[k] * d[k + 1] - s[k] * s[k];
                if det == 0.0 || !det.is_finite() {
                    return Err(DenseSingular);
                }
                negative += if det < 0.0 { 1 } else { 2 * usize::from(d[k] < 0.0) };
                k += 2;
            }
        }
        Ok(negative)
    }

    /// Solves `A x = b` in place (one right-hand side of this dimension).
    pub(crate) fn solve(&mut self, x: &mut [f64]) {
        let n = self.dim;
        let l = MatRef::from_column_major_slice(&self.a, n, n);
        let diag = ColRef::from_slice(&self.diag).as_diagonal();
        let subdiag = ColRef::from_slice(&self.subdiag).as_diagonal();
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, n);
        let rhs = MatMut::from_column_major_slice_mut(x, n, 1);
        let stack = MemStack::new(&mut self.solve_mem);
        lblt::solve::solve_in_place_with_conj(l, diag, subdiag, Conj::No, perm, rhs, Par::Seq, stack);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The full lower triangle of a dense symmetric matrix as compressed columns.
    fn lower(a: &[Vec<f64>]) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let n = a.len();
        let (mut ptr, mut idx, mut val) = (vec![0], vec![], vec![]);
        for j in 0..n {
            for (i, row) in a.iter().enumerate().skip(j) {
                if row[j] != 0.0 {
                    idx.push(i);
                    val.push(row[j]);
                }
            }
            ptr.push(idx.len());
        }
        (ptr, idx, val)
    }

    #[test]
    fn a_saddle_point_that_needs_pivoting_is_solved_with_its_inertia() {
        // Zero diagonal in the first rows: no LDL^T without pivoting exists in this
        // order. Eigenvalues: two positive, two negative.
        let a = vec![
            vec![0.0, 0.0, 1.0, 2.0],
            vec![0.0, 0.0, 3.0, -1.0],
            vec![1.0, 3.0, 4.0, 0.0],
            vec![2.0, -1.0, 0.0, 1.0],
        ];
        let (ptr, idx, val) = lower(&a);
        let mut f = DenseLblt::new(4);
        assert_eq!(f.factor(&ptr, &idx, &val), Ok(2));
        let want = [1.0, -2.0, 0.5, 3.0];
        let mut x: Vec<f64> = a.iter().map(|row| row.iter().zip(&want).map(|(a, x)| a * x).sum()).collect();
        f.solve(&mut x);
        for (got, want) in x.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{got} against {want}");
        }
    }

    #[test]
    fn a_singular_matrix_is_reported() {
        let a = vec![vec![1.0, 1.0, 0.0], vec![1.0, 1.0, 0.0], vec![0.0, 0.0, -2.0]];
        let (ptr, idx, val) = lower(&a);
        assert_eq!(DenseLblt::new(3).factor(&ptr, &idx, &val), Err(DenseSingular));
        let nan = vec![vec![f64::NAN]];
        let (ptr, idx, val) = lower(&nan);
        assert_eq!(DenseLblt::new(1).factor(&ptr, &idx, &val), Err(DenseSingular));
    }
}
