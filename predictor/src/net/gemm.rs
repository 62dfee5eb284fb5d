//! Strided f32 matrix products by faer, in safe code: every operand's extent is checked
//! against its slice here, so faer's own assertions never fire. (Through the `gemm`
//! crate, candle's own kernel, this took raw pointers; faer's kernels are about as fast
//! at the fused LSTM's shapes: docs/history/training.md.)
//!
//! The fused LSTM needs what candle's tensor matmul does not offer: products into a
//! slice of a larger buffer, accumulated onto what is there (`C += A B`), on strided
//! views of sequence buffers, without allocating.

use candle_core::{Error, Result};
use faer::{Accum, MatMut, MatRef, Par};

/// The shape of a strided matrix in a slice: element `(r, c)` lives at
/// `r * row_stride + c * col_stride`. Built row-major (column stride 1), or as the
/// transpose of such a view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct View {
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl View {
    /// A dense row-major `rows x cols` matrix.
    pub fn row_major(rows: usize, cols: usize) -> Self {
        Self { rows, cols, row_stride: cols, col_stride: 1 }
    }

    /// A row-major `rows x cols` matrix whose rows start `row_stride` apart (columns of
    /// a wider matrix).
    pub fn rows_apart(rows: usize, cols: usize, row_stride: usize) -> Self {
        Self { rows, cols, row_stride, col_stride: 1 }
    }

    /// The transpose (the same elements, rows and columns swapped).
    pub fn t(self) -> Self {
        Self { rows: self.cols, cols: self.rows, row_stride: self.col_stride, col_stride: self.row_stride }
    }

    /// One past the largest offset the view touches (0 when empty).
    fn extent(self) -> usize {
        if self.rows == 0 || self.cols == 0 {
            return 0;
        }
        (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride + 1
    }

    /// The row-major view this one is (`false`) or is the transpose of (`true`), if any.
    fn row_major_base(self) -> Option<(Self, bool)> {
        if self.col_stride == 1 && (self.rows <= 1 || self.row_stride >= self.cols) {
            Some((self, false))
        } else if self.row_stride == 1 && (self.cols <= 1 || self.col_stride >= self.rows) {
            Some((self.t(), true))
        } else {
            None
        }
    }

    fn of<'a>(self, slice: &'a [f32]) -> Result<MatRef<'a, f32>> {
        let (base, transposed) = self.row_major_base().ok_or_else(|| bad_view(self))?;
        let stride = base.row_stride.max(base.cols);
        let slice = slice.get(..base.extent()).ok_or_else(|| bad_view(self))?;
        let m = MatRef::from_row_major_slice_with_stride(slice, base.rows, base.cols, stride);
        Ok(if transposed { m.transpose() } else { m })
    }

    fn of_mut<'a>(self, slice: &'a mut [f32]) -> Result<MatMut<'a, f32>> {
        let (base, transposed) = self.row_major_base().ok_or_else(|| bad_view(self))?;
        let stride = base.row_stride.max(base.cols);
        let slice = slice.get_mut(..base.extent()).ok_or_else(|| bad_view(self))?;
        // The transpose of a column-major view: faer 0.24.4's
        // `from_row_major_slice_with_stride_mut` builds a column-major view instead (it
        // passes its strides to `from_raw_parts_mut` swapped: faer-rs pull request 267)
        // and writes out of bounds.
        let m = MatMut::from_column_major_slice_with_stride_mut(slice, base.cols, base.rows, stride);
        Ok(if transposed { m } else { m.transpose_mut() })
    }
}

fn bad_view(v: View) -> Error {
    Error::Msg(format!("matmul view {v:?} is neither row- nor column-major"))
}

/// `dst = lhs rhs`, or `dst += lhs rhs` when `accumulate`; one thread (training
/// parallelizes over the batch instead).
pub fn matmul(dst: &mut [f32], d: View, accumulate: bool, lhs: &[f32], l: View, rhs: &[f32], r: View) -> Result<()> {
    if l.rows != d.rows || r.cols != d.cols || l.cols != r.rows {
        return Err(Error::Msg(format!("matmul of {l:?} by {r:?} into {d:?}")));
    }
    if d.extent() > dst.len() || l.extent() > lhs.len() || r.extent() > rhs.len() {
        return Err(Error::Msg(format!("matmul views {d:?} {l:?} {r:?} exceed their buffers")));
    }
    let beta = if accumulate { Accum::Add } else { Accum::Replace };
    faer::linalg::matmul::matmul(d.of_mut(dst)?, beta, l.of(lhs)?, r.of(rhs)?, 1.0f32, Par::Seq);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_match_the_plain_sums() {
        let (m, k, n) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|x| (x as f32 * 0.3).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|x| (x as f32 * 0.7).cos()).collect();
        let want = |i: usize, j: usize| (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum::<f32>();
        let mut c = vec![1.0; m * n];
        matmul(&mut c, View::row_major(m, n), true, &a, View::row_major(m, k), &b, View::row_major(k, n)).unwrap();
        for i in 0..m {
            for j in 0..n {
                assert!((c[i * n + j] - 1.0 - want(i, j)).abs() < 1e-5);
            }
        }
        // The transpose product `b^T a^T` written into a column-major view of `c`.
        let mut ct = vec![0.0; m * n];
        let d = View::row_major(m, n).t();
        matmul(&mut ct, d, false, &b, View::row_major(k, n).t(), &a, View::row_major(m, k).t()).unwrap();
        for i in 0..m {
            for j in 0..n {
                assert!((ct[i * n + j] - want(i, j)).abs() < 1e-5);
            }
        }
    }

    /// The destination as columns of a wider row-major matrix (the fused LSTM's weight
    /// gradients): faer's own strided row-major constructor gets this case wrong.
    #[test]
    fn products_into_columns_of_a_wider_matrix_leave_the_rest() {
        let (m, k, n, wide, offset) = (4, 5, 3, 7, 2);
        let a: Vec<f32> = (0..m * k).map(|x| (x as f32 * 0.4).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|x| (x as f32 * 0.9).cos()).collect();
        let mut c = vec![-7.0; m * wide];
        let d = View::rows_apart(m, n, wide);
        let (l, r) = (View::row_major(m, k), View::row_major(k, n));
        matmul(&mut c[offset..], d, false, &a, l, &b, r).unwrap();
        for i in 0..m {
            for j in 0..wide {
                let got = c[i * wide + j];
                if (offset..offset + n).contains(&j) {
                    let want = (0..k).map(|p| a[i * k + p] * b[p * n + j - offset]).sum::<f32>();
                    assert!((got - want).abs() < 1e-5, "({i}, {j}): {got} against {want}");
                } else {
                    assert_eq!(got, -7.0, "({i}, {j}) outside the view was written");
                }
            }
        }
    }

    #[test]
    fn out_of_bounds_views_are_errors() {
        let (mut c, a, b) = (vec![0.0; 3], vec![0.0; 4], vec![0.0; 4]);
        let v = View::row_major(2, 2);
        assert!(matmul(&mut c, v, false, &a, v, &b, v).is_err());
        let mut c = vec![0.0; 4];
        assert!(matmul(&mut c, v, false, &a, View::row_major(2, 3), &b, v).is_err());
        let overlapping = View { rows: 2, cols: 2, row_stride: 1, col_stride: 1 };
        assert!(matmul(&mut c, overlapping, false, &a, v, &b, v).is_err());
        assert!(matmul(&mut c, v, false, &a, v, &b, v).is_ok());
    }
}
