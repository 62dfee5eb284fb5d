//! The structure IPOPT passes (upper triangle, CSR, 0-based), as the lower triangle in
//! compressed columns that faer factors, with every diagonal entry present (the
//! regularization needs them) and where each of IPOPT's values goes.

/// A structure that is not a valid upper-triangular CSR matrix.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PatternError {
    /// Row pointers of the wrong length, not starting at 0, decreasing, or not ending
    /// at the number of nonzeros.
    #[error("invalid row pointers for a {dim} x {dim} matrix with {nonzeros} nonzeros")]
    RowPointers {
        /// Matrix dimension.
        dim: usize,
        /// Nonzero count.
        nonzeros: usize,
    },
    /// A column index below the diagonal or past the last column.
    #[error("entry ({row}, {col}) is not in the upper triangle of a {dim} x {dim} matrix")]
    Entry {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// Matrix dimension.
        dim: usize,
    },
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
    /// Reads IPOPT's upper CSR: row `i` of the upper triangle is column `i` of the lower.
    pub fn from_upper_csr(dim: usize, ia: &[i32], ja: &[i32]) -> Result<Self, PatternError> {
        let nonzeros = ja.len();
        let bad_ptr = PatternError::RowPointers { dim, nonzeros };
        if ia.len() != dim + 1 || ia[0] != 0 || usize::try_from(ia[dim]).ok() != Some(nonzeros) {
            return Err(bad_ptr);
        }
        let mut col_ptr = Vec::with_capacity(dim + 1);
        let mut row_idx = Vec::with_capacity(nonzeros + dim);
        let mut diag = Vec::with_capacity(dim);
        let mut from_ipopt = vec![0; nonzeros];
        let mut column: Vec<(usize, usize)> = Vec::new();
        col_ptr.push(0);
        for j in 0..dim {
            let (start, end) = (ia[j], ia[j + 1]);
            if start > end {
                return Err(bad_ptr);
            }
            column.clear();
            for (k, &col) in ja.iter().enumerate().take(end as usize).skip(start as usize) {
                let row = usize::try_from(col).ok().filter(|&r| r >= j && r < dim);
                let row = row.ok_or(PatternError::Entry { row: j, col: col.max(0) as usize, dim })?;
                column.push((row, k));
            }
            column.sort_unstable();
            if column.first().map(|&(r, _)| r) != Some(j) {
                diag.push(row_idx.len());
                row_idx.push(j);
            }
            for &(row, k) in &column {
                if row_idx.last() != Some(&row) || row_idx.len() == col_ptr[j] {
                    if row == j {
                        diag.push(row_idx.len());
                    }
                    row_idx.push(row);
                }
                from_ipopt[k] = row_idx.len() - 1;
            }
            col_ptr.push(row_idx.len());
        }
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

    #[test]
    fn adds_missing_diagonals_and_merges_duplicates() {
        // Upper triangle of a 3 x 3: row 0 {0, 2, 2}, row 1 {2} (no diagonal), row 2 {2}.
        let p = Pattern::from_upper_csr(3, &[0, 3, 4, 5], &[2, 0, 2, 2, 2]).unwrap();
        assert_eq!(p.col_ptr, vec![0, 2, 4, 5]);
        assert_eq!(p.row_idx, vec![0, 2, 1, 2, 2]);
        assert_eq!(p.diag, vec![0, 2, 4]);
        assert_eq!(p.from_ipopt, vec![1, 0, 1, 3, 4]);
    }

    #[test]
    fn permuting_keeps_every_entry_and_its_diagonal() {
        let p = Pattern::from_upper_csr(3, &[0, 3, 4, 5], &[2, 0, 2, 2, 2]).unwrap();
        // Reverse the order: old 0 -> new 2, old 2 -> new 0.
        let (q, moved) = p.permuted_upper(&[2, 1, 0]);
        // Lower entries (0,0) (2,0) (1,1) (2,1) (2,2) become upper entries
        // (2,2) (0,2) (1,1) (0,1) (0,0).
        assert_eq!(q.col_ptr, vec![0, 1, 3, 5]);
        assert_eq!(q.row_idx, vec![0, 0, 1, 0, 2]);
        assert_eq!(q.diag, vec![0, 2, 4]);
        assert_eq!(moved, vec![4, 3, 2, 1, 0]);
        assert_eq!(q.from_ipopt, vec![3, 4, 3, 1, 0]);
    }

    #[test]
    fn refuses_bad_structures() {
        assert!(matches!(Pattern::from_upper_csr(2, &[0, 1], &[0]), Err(PatternError::RowPointers { .. })));
        assert!(matches!(Pattern::from_upper_csr(2, &[0, 2, 1], &[0, 1]), Err(PatternError::RowPointers { .. })));
        assert!(matches!(Pattern::from_upper_csr(2, &[0, 1, 2], &[0, 0]), Err(PatternError::Entry { .. })));
        assert!(matches!(Pattern::from_upper_csr(2, &[0, 1, 2], &[0, 2]), Err(PatternError::Entry { .. })));
        assert!(matches!(Pattern::from_upper_csr(1, &[0, 1], &[-1]), Err(PatternError::Entry { .. })));
    }
}
