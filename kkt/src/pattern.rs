//! The structure IPOPT passes (triplets, 1-based, one triangle, duplicates allowed), as
//! the lower triangle in compressed columns that faer factors, with every diagonal
//! entry present (the regularization needs them) and where each of IPOPT's values goes.
//!
//! Why triplets and not IPOPT's compressed rows: IPOPT rebuilds its triplet-to-CSR
//! converter (a sort of every entry) at the start of every solve; triplets go through
//! unchanged, and the conversion here runs once per structure (the analysis cache).

/// A structure that is not a valid symmetric triplet matrix.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PatternError {
    /// Row and column index arrays of different lengths.
    #[error("{rows} row indices but {cols} column indices")]
    Lengths {
        /// Row indices given.
        rows: usize,
        /// Column indices given.
        cols: usize,
    },
    /// An index outside the matrix.
    #[error("entry {index} at ({row}, {col}) is outside a {dim} x {dim} matrix with {base}-based indices")]
    Entry {
        /// Position of the entry.
        index: usize,
        /// Row as given.
        row: i64,
        /// Column as given.
        col: i64,
        /// Matrix dimension.
        dim: usize,
        /// First index (0 or 1).
        base: i32,
    },
}

/// A symmetric matrix's structure as triplets: entry `k` at `(rows[k], cols[k])`, in
/// either triangle (`(i, j)` and `(j, i)` are the same entry), duplicates summed.
#[derive(Debug, Clone, Copy)]
pub struct Triplets<'a> {
    /// Matrix dimension.
    pub dim: usize,
    /// Row index of each entry.
    pub rows: &'a [i32],
    /// Column index of each entry.
    pub cols: &'a [i32],
    /// Index of the first row and column: 1 for IPOPT's (Fortran) triplets, or 0.
    pub base: i32,
}

/// Lower-triangular compressed columns, sorted, duplicates merged, diagonal present.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Pattern {
    pub dim: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Position of `(k, k)` in `row_idx`.
    pub diag: Vec<usize>,
    /// Position of IPOPT's `k`-th value in `row_idx` (duplicates share one).
    pub from_ipopt: Vec<usize>,
}

impl Pattern {
    /// Reads triplets into the lower triangle: `(i, j)` goes to row `max`, column `min`.
    pub fn from_triplets(t: Triplets<'_>) -> Result<Self, PatternError> {
        let (dim, base) = (t.dim, t.base);
        if t.rows.len() != t.cols.len() {
            return Err(PatternError::Lengths { rows: t.rows.len(), cols: t.cols.len() });
        }
        let index = |i: i32| usize::try_from(i64::from(i) - i64::from(base)).ok().filter(|&i| i < dim);
        // (column, row, k) of every entry in the lower triangle, then sorted: columns
        // in order, rows sorted within each, duplicates side by side.
        let mut entries = Vec::with_capacity(t.rows.len());
        for (k, (&r, &c)) in t.rows.iter().zip(t.cols).enumerate() {
            let (Some(i), Some(j)) = (index(r), index(c)) else {
                return Err(PatternError::Entry { index: k, row: r.into(), col: c.into(), dim, base });
            };
            entries.push((i.min(j), i.max(j), k));
        }
        entries.sort_unstable();
        let mut col_ptr = Vec::with_capacity(dim + 1);
        let mut row_idx = Vec::with_capacity(entries.len() + dim);
        let mut diag = Vec::with_capacity(dim);
        let mut from_ipopt = vec![0; entries.len()];
        let mut next = entries.iter().peekable();
        for j in 0..dim {
            col_ptr.push(row_idx.len());
            diag.push(row_idx.len());
            row_idx.push(j);
            while let Some(&&(_, row, k)) = next.peek().filter(|e| e.0 == j) {
                if row != *row_idx.last().unwrap_or(&usize::MAX) {
                    row_idx.push(row);
                }
                from_ipopt[k] = row_idx.len() - 1;
                next.next();
            }
        }
        col_ptr.push(row_idx.len());
        Ok(Self { dim, col_ptr, row_idx, diag, from_ipopt })
    }

    /// The matrix `P A P^T` with `inv[old] = new`, as its upper triangle in compressed
    /// columns (sorted, `diag` indexed by new row, `from_ipopt` through the permutation),
    /// and where each entry of `self` went.
    pub fn permuted_upper(&self, inv: &[usize]) -> (Self, Vec<usize>) {
        let n = self.dim;
        // Entry (i, j) of the lower triangle moves to column max(i', j'), row min(i', j').
        let mut entries: Vec<(usize, usize, usize)> = Vec::with_capacity(self.len());
        for j in 0..n {
            for k in self.col_ptr[j]..self.col_ptr[j + 1] {
                let (a, b) = (inv[self.row_idx[k]], inv[j]);
                entries.push((a.max(b), a.min(b), k));
            }
        }
        entries.sort_unstable();
        let mut col_ptr = vec![0; n + 1];
        let mut row_idx = Vec::with_capacity(entries.len());
        let mut diag = vec![0; n];
        let mut moved = vec![0; entries.len()];
        for (pos, &(col, row, k)) in entries.iter().enumerate() {
            col_ptr[col + 1] = pos + 1;
            row_idx.push(row);
            if row == col {
                diag[col] = pos;
            }
            moved[k] = pos;
        }
        for j in 0..n {
            col_ptr[j + 1] = col_ptr[j + 1].max(col_ptr[j]);
        }
        let from_ipopt = self.from_ipopt.iter().map(|&k| moved[k]).collect();
        (Self { dim: n, col_ptr, row_idx, diag, from_ipopt }, moved)
    }

    /// Number of stored entries of the lower triangle.
    pub fn len(&self) -> usize {
        self.row_idx.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_based<'a>(dim: usize, rows: &'a [i32], cols: &'a [i32]) -> Triplets<'a> {
        Triplets { dim, rows, cols, base: 1 }
    }

    #[test]
    fn adds_missing_diagonals_merges_duplicates_and_folds_the_upper_triangle() {
        // 3 x 3, 1-based: (1,1), (3,1), (1,3) (the same entry from above), (3,2), (3,3).
        // Column 1 (0-based) has no diagonal entry.
        let p = Pattern::from_triplets(one_based(3, &[1, 3, 1, 3, 3], &[1, 1, 3, 2, 3])).unwrap();
        assert_eq!(p.col_ptr, vec![0, 2, 4, 5]);
        assert_eq!(p.row_idx, vec![0, 2, 1, 2, 2]);
        assert_eq!(p.diag, vec![0, 2, 4]);
        assert_eq!(p.from_ipopt, vec![0, 1, 1, 3, 4]);
        let zero = Pattern::from_triplets(Triplets { dim: 3, rows: &[0, 2, 0, 2, 2], cols: &[0, 0, 2, 1, 2], base: 0 });
        assert_eq!(zero.unwrap(), p);
    }

    #[test]
    fn permuting_keeps_every_entry_and_its_diagonal() {
        let p = Pattern::from_triplets(one_based(3, &[1, 3, 1, 3, 3], &[1, 1, 3, 2, 3])).unwrap();
        // Reverse the order: old 0 -> new 2, old 2 -> new 0.
        let (q, moved) = p.permuted_upper(&[2, 1, 0]);
        // Lower entries (0,0) (2,0) (1,1) (2,1) (2,2) become upper entries
        // (2,2) (0,2) (1,1) (0,1) (0,0).
        assert_eq!(q.col_ptr, vec![0, 1, 3, 5]);
        assert_eq!(q.row_idx, vec![0, 0, 1, 0, 2]);
        assert_eq!(q.diag, vec![0, 2, 4]);
        assert_eq!(moved, vec![4, 3, 2, 1, 0]);
        assert_eq!(q.from_ipopt, vec![4, 3, 3, 1, 0]);
    }

    #[test]
    fn refuses_bad_structures() {
        let bad = |rows: &[i32], cols: &[i32]| Pattern::from_triplets(one_based(2, rows, cols)).unwrap_err();
        assert!(matches!(bad(&[1], &[1, 1]), PatternError::Lengths { rows: 1, cols: 2 }));
        assert!(matches!(bad(&[1, 0], &[1, 1]), PatternError::Entry { index: 1, row: 0, .. }));
        assert!(matches!(bad(&[3], &[1]), PatternError::Entry { index: 0, row: 3, .. }));
        assert!(matches!(bad(&[1], &[i32::MIN]), PatternError::Entry { .. }));
        let p = Pattern::from_triplets(one_based(2, &[], &[])).unwrap();
        assert_eq!((p.row_idx, p.diag), (vec![0, 1], vec![0, 1]));
    }
}
