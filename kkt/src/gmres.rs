//! Refinement by GMRES, preconditioned by the factor of the regularized matrix.
//!
//! Why not plain iterative refinement: where the KKT matrix is badly conditioned, the
//! regularized (or unpivoted) factor is a poor inverse in a few directions, and plain
//! refinement (`x += M^-1 (b - A x)`) converges slowly there or stalls, leaving solves
//! whose residual IPOPT then finds 1e-9 where MUMPS's is 1e-12. GMRES minimizes the
//! true residual over the Krylov space of `A M^-1`, so those few directions cost a few
//! iterations instead of many (the refinement PARDISO and HSL's MA57 use for perturbed
//! pivots).

use crate::norms::{at_most, below, dot, inf_norm};

/// Working memory of [`solve`] for one dimension and restart length.
pub(crate) struct Gmres {
    dim: usize,
    restart: usize,
    /// Orthonormal basis `V`, `restart + 1` vectors.
    v: Vec<f64>,
    /// Preconditioned basis `Z = M^-1 V`, `restart` vectors (so that the update needs no
    /// further solve).
    z: Vec<f64>,
    /// Hessenberg matrix, column-major `(restart + 1) x restart`.
    h: Vec<f64>,
    /// Givens rotations and the rotated right-hand side.
    cs: Vec<f64>,
    sn: Vec<f64>,
    g: Vec<f64>,
    y: Vec<f64>,
    r: Vec<f64>,
    zeros: Vec<f64>,
}

/// What a refinement reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Refined {
    /// `|b - A x|_inf / (|A x|_inf + |b|_inf)` of the returned `x`.
    pub relative_residual: f64,
    /// Preconditioner applications (solves with the factor) after the first.
    pub steps: usize,
}

impl Gmres {
    pub(crate) fn new(dim: usize, restart: usize) -> Self {
        let restart = restart.max(1);
        Self {
            dim,
            restart,
            v: vec![0.0; (restart + 1) * dim],
            z: vec![0.0; restart * dim],
            h: vec![0.0; (restart + 1) * restart],
            cs: vec![0.0; restart],
            sn: vec![0.0; restart],
            g: vec![0.0; restart + 1],
            y: vec![0.0; restart],
            r: vec![0.0; dim],
            zeros: vec![0.0; dim],
        }
    }

    /// Refines `x` (on entry `M^-1 b`) toward `A x = b` until the relative residual is
    /// at most `tolerance`, the residual stops falling, or `max_steps` preconditioner
    /// applications. `residual(x, b, out)` writes `b - A x` and returns `|A x|_inf`;
    /// `precondition(v)` applies `M^-1` in place.
    pub(crate) fn solve(
        &mut self,
        b: &[f64],
        x: &mut [f64],
        tolerance: f64,
        max_steps: usize,
        mut residual: impl FnMut(&[f64], &[f64], &mut [f64]) -> f64,
        mut precondition: impl FnMut(&mut [f64]),
    ) -> Refined {
        let (n, k) = (self.dim, self.restart);
        let b_norm = inf_norm(b);
        let mut steps = 0;
        let mut last = f64::INFINITY;
        loop {
            let ax_norm = residual(x, b, &mut self.r);
            let r_inf = inf_norm(&self.r);
            let relative = r_inf / (ax_norm + b_norm).max(f64::MIN_POSITIVE);
            if at_most(relative, tolerance) || steps >= max_steps || !below(r_inf, last) {
                return Refined { relative_residual: relative, steps };
            }
            last = r_inf;
            let beta = dot(&self.r, &self.r).sqrt();
            if beta == 0.0 {
                return Refined { relative_residual: 0.0, steps };
            }
            // The cycle's goal on its 2-norm estimate: the inf-norm is at most the
            // 2-norm, so reaching it meets the tolerance.
            let goal = tolerance * (ax_norm + b_norm);
            for (vi, ri) in self.v[..n].iter_mut().zip(&self.r) {
                *vi = ri / beta;
            }
            self.g.fill(0.0);
            self.g[0] = beta;
            let mut used = 0;
            for j in 0..k.min(max_steps - steps) {
                let (head, tail) = self.v.split_at_mut((j + 1) * n);
                let zj = &mut self.z[j * n..(j + 1) * n];
                zj.copy_from_slice(&head[j * n..]);
                precondition(zj);
                steps += 1;
                used = j + 1;
                // w = A z_j, as 0 - (0 - A z_j).
                let w = &mut tail[..n];
                residual(zj, &self.zeros, w);
                w.iter_mut().for_each(|x| *x = -*x);
                let hj = &mut self.h[j * (k + 1)..(j + 1) * (k + 1)];
                for i in 0..=j {
                    let vi = &head[i * n..(i + 1) * n];
                    hj[i] = dot(w, vi);
                    w.iter_mut().zip(vi).for_each(|(wx, vx)| *wx -= hj[i] * vx);
                }
                let w_norm = dot(w, w).sqrt();
                hj[j + 1] = w_norm;
                if w_norm > 0.0 {
                    w.iter_mut().for_each(|x| *x /= w_norm);
                }
                for i in 0..j {
                    let (a, c) = (hj[i], hj[i + 1]);
                    hj[i] = self.cs[i] * a + self.sn[i] * c;
                    hj[i + 1] = -self.sn[i] * a + self.cs[i] * c;
                }
                let (a, c) = (hj[j], hj[j + 1]);
                let d = a.hypot(c);
                (self.cs[j], self.sn[j]) = if d == 0.0 { (1.0, 0.0) } else { (a / d, c / d) };
                hj[j] = d;
                hj[j + 1] = 0.0;
                self.g[j + 1] = -self.sn[j] * self.g[j];
                self.g[j] *= self.cs[j];
                if self.g[j + 1].abs() <= goal || w_norm == 0.0 {
                    break;
                }
            }
            // y = H^-1 g (upper triangular), x += Z y.
            for i in (0..used).rev() {
                let mut s = self.g[i];
                for l in i + 1..used {
                    s -= self.h[l * (k + 1) + i] * self.y[l];
                }
                let hii = self.h[i * (k + 1) + i];
                self.y[i] = if hii != 0.0 { s / hii } else { 0.0 };
            }
            for i in 0..used {
                let zi = &self.z[i * n..(i + 1) * n];
                x.iter_mut().zip(zi).for_each(|(xx, zz)| *xx += self.y[i] * zz);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A poor preconditioner (the diagonal of a non-diagonal matrix) still gives the
    /// solution to the tolerance, where plain refinement with it would diverge.
    #[test]
    fn a_poorly_preconditioned_system_is_solved_to_the_tolerance() {
        let a = [[4.0, 3.0, 0.0], [3.0, 4.0, -1.0], [0.0, -1.0, 4.0]];
        let want = [1.0, -2.0, 0.5];
        let b: Vec<f64> = a.iter().map(|row| row.iter().zip(&want).map(|(a, x)| a * x).sum()).collect();
        let residual = |x: &[f64], b: &[f64], out: &mut [f64]| {
            let mut ax_norm = 0.0f64;
            for i in 0..3 {
                let ax: f64 = (0..3).map(|j| a[i][j] * x[j]).sum();
                out[i] = b[i] - ax;
                ax_norm = ax_norm.max(ax.abs());
            }
            ax_norm
        };
        let precondition = |v: &mut [f64]| v.iter_mut().for_each(|x| *x /= 4.0);
        let mut x: Vec<f64> = b.iter().map(|v| v / 4.0).collect();
        let mut gmres = Gmres::new(3, 5);
        let refined = gmres.solve(&b, &mut x, 1e-14, 20, residual, precondition);
        assert!(refined.relative_residual <= 1e-14, "{refined:?}");
        for (got, want) in x.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{got} against {want}");
        }
    }
}
