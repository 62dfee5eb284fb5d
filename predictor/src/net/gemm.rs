//! Strided f32 matrix products by the `gemm` crate (the kernel candle's own CPU matmul
//! calls): the one `unsafe` of this crate, behind a safe function that checks every
//! operand's extent against its slice before handing raw pointers over.
//!
//! The fused LSTM needs what candle's tensor matmul does not offer: products into a
//! slice of a larger buffer, accumulated onto what is there (`C += A B`), on strided
//! views of sequence buffers, without allocating.
#![allow(unsafe_code)]

use candle_core::{Error, Result};
pub use gemm::Parallelism;

/// The shape of a strided matrix in a slice: element `(r, c)` lives at
/// `r * row_stride + c * col_stride`.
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

    /// Whether distinct elements live at distinct offsets (a product may write them from
    /// several threads at once).
    fn is_injective(self) -> bool {
        match (self.rows, self.cols) {
            (0 | 1, 0 | 1) => true,
            (0 | 1, _) => self.col_stride >= 1,
            (_, 0 | 1) => self.row_stride >= 1,
            _ => {
                self.col_stride >= 1 && self.row_stride >= self.cols * self.col_stride
                    || self.row_stride >= 1 && self.col_stride >= self.rows * self.row_stride
            }
        }
    }
}

/// `dst = lhs rhs`, or `dst += lhs rhs` when `accumulate`.
#[allow(clippy::too_many_arguments)] // three operands, each a slice and its view
pub fn matmul(
    dst: &mut [f32],
    d: View,
    accumulate: bool,
    lhs: &[f32],
    l: View,
    rhs: &[f32],
    r: View,
    parallelism: Parallelism,
) -> Result<()> {
    if l.rows != d.rows || r.cols != d.cols || l.cols != r.rows {
        return Err(Error::Msg(format!("matmul of {l:?} by {r:?} into {d:?}")));
    }
    if d.extent() > dst.len() || l.extent() > lhs.len() || r.extent() > rhs.len() || !d.is_injective() {
        return Err(Error::Msg(format!("matmul views {d:?} {l:?} {r:?} exceed their buffers")));
    }
    if d.rows == 0 || d.cols == 0 {
        return Ok(());
    }
    if l.cols == 0 {
        if !accumulate {
            for i in 0..d.rows {
                for j in 0..d.cols {
                    dst[i * d.row_stride + j * d.col_stride] = 0.0;
                }
            }
        }
        return Ok(());
    }
    let s = |x: usize| x as isize; // strides of in-bounds views of slices fit an isize
    // SAFETY: every element gemm reads, `lhs[i rs + k cs]` for i < m, k < depth (and
    // likewise `rhs`), and every element it writes, `dst[i rs + j cs]` for i < m, j < n,
    // lies inside its slice: the views' extents were checked against the slice lengths
    // above, and all sizes are non-zero. `dst` is borrowed mutably, so it cannot alias
    // `lhs` or `rhs`, and its view is injective, so no two threads write one element.
    // The element type is f32, which gemm supports (it panics only on other types).
    unsafe {
        gemm::gemm(
            d.rows,
            d.cols,
            l.cols,
            dst.as_mut_ptr(),
            s(d.col_stride),
            s(d.row_stride),
            accumulate,
            lhs.as_ptr(),
            s(l.col_stride),
            s(l.row_stride),
            rhs.as_ptr(),
            s(r.col_stride),
            s(r.row_stride),
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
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
        matmul(
            &mut c,
            View::row_major(m, n),
            true,
            &a,
            View::row_major(m, k),
            &b,
            View::row_major(k, n),
            Parallelism::None,
        )
        .unwrap();
        for i in 0..m {
            for j in 0..n {
                assert!((c[i * n + j] - 1.0 - want(i, j)).abs() < 1e-5);
            }
        }
        // The transpose product `b^T a^T` written into a column-major view of `c`.
        let mut ct = vec![0.0; m * n];
        let d = View::row_major(m, n).t();
        matmul(&mut ct, d, false, &b, View::row_major(k, n).t(), &a, View::row_major(m, k).t(), Parallelism::None)
            .unwrap();
        for i in 0..m {
            for j in 0..n {
                assert!((ct[i * n + j] - want(i, j)).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn out_of_bounds_views_are_errors() {
        let (mut c, a, b) = (vec![0.0; 3], vec![0.0; 4], vec![0.0; 4]);
        let v = View::row_major(2, 2);
        assert!(matmul(&mut c, v, false, &a, v, &b, v, Parallelism::None).is_err());
        let mut c = vec![0.0; 4];
        assert!(matmul(&mut c, v, false, &a, View::row_major(2, 3), &b, v, Parallelism::None).is_err());
        let overlapping = View { rows: 2, cols: 2, row_stride: 1, col_stride: 1 };
        assert!(matmul(&mut c, overlapping, false, &a, v, &b, v, Parallelism::None).is_err());
        assert!(matmul(&mut c, v, false, &a, v, &b, v, Parallelism::None).is_ok());
    }
}
