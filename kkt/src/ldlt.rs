//! One KKT solver: the numeric LDL^T of a matrix with an analyzed structure, its
//! inertia, and solves with it.

use crate::analysis::{self, Analysis, AnalysisError};
use crate::pattern::Triplets;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::{LdltError, LdltRegularization};
use faer::sparse::SparseColMatRef;
use faer::sparse::linalg::cholesky::{LdltRef, SymbolicCholeskyRaw, supernodal};
use faer::{Conj, MatMut, Par, Side};
use std::sync::Arc;
use std::time::Instant;

/// Regularization and refinement of the factorization. Absolute values (IPOPT's systems
/// here are unscaled); the defaults were chosen against MUMPS on validation instances
/// (docs/linear-solver.md), refinement takes out what the regularization adds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktSettings {
    /// Subtracted from the diagonal of the constraint rows, so that the matrix is
    /// quasi-definite where IPOPT's `delta_c` is 0 (1e-10). What suits a problem
    /// differs: toast-solver chooses it per problem (1e-8 for PDG, docs/linear-solver.md).
    pub static_regularization: f64,
    /// Pivots of at most this magnitude are replaced (1e-13).
    pub pivot_tolerance: f64,
    /// ... by this value with their sign (1e-8).
    pub pivot_replacement: f64,
    /// What [`KktSolver::increase_quality`] divides the two regularizations by (100).
    pub quality_step: f64,
    /// Below this static regularization there is no more quality to give (1e-16).
    pub min_static_regularization: f64,
    /// Iterative refinement steps at most, against the unregularized matrix, in every
    /// solve (10): the regularization then costs accuracy only where refinement
    /// cannot take it out, and IPOPT gets solves as accurate as a pivoting solver's.
    pub refinement_steps: usize,
    /// Refinement stops at this residual, relative to `|A x| + |b|` (1e-13).
    pub refinement_tolerance: f64,
    /// A solve whose refined residual stays above this (relative, 1e-10: IPOPT's own
    /// `residual_ratio_max`) reports the matrix singular: the regularized factor is then
    /// no approximation of it, which is what a pivoting solver reports as a zero pivot,
    /// and IPOPT answers with its perturbation for singular systems.
    pub singular_residual: f64,
}

impl Default for KktSettings {
    fn default() -> Self {
        Self {
            static_regularization: 1e-10,
            pivot_tolerance: 1e-13,
            pivot_replacement: 1e-8,
            quality_step: 100.0,
            min_static_regularization: 1e-16,
            refinement_steps: 10,
            refinement_tolerance: 1e-13,
            singular_residual: 1e-10,
        }
    }
}

/// What a factorization found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Inertia {
    /// Negative pivots: the negative eigenvalues of the (regularized) matrix.
    pub negative: usize,
    /// Pivots that were tiny and replaced.
    pub regularized: usize,
}

/// Why a factorization or solve failed.
#[derive(Debug, thiserror::Error)]
pub enum FactorError {
    /// No structure analyzed yet.
    #[error("no structure analyzed")]
    NotAnalyzed,
    /// The structure is invalid.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// Values of the wrong length.
    #[error("{got} values for a structure of {expected}")]
    Values {
        /// IPOPT's nonzero count.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// A zero or non-finite pivot: numerically singular (or NaN in the matrix).
    #[error("singular matrix (pivot {index})")]
    Singular {
        /// Position in the elimination order.
        index: usize,
    },
    /// Refinement could not bring the residual of a solve below
    /// [`KktSettings::singular_residual`]: numerically singular.
    #[error("inaccurate solve (relative residual {relative_residual:e}): singular matrix")]
    Inaccurate {
        /// The residual reached, relative to `|A x| + |b|`.
        relative_residual: f64,
    },
    /// A solve without a factorization, or a right-hand side of the wrong length.
    #[error("no factorization for this solve, or {got} values for {dim} rows")]
    Solve {
        /// Matrix dimension.
        dim: usize,
        /// What was given.
        got: usize,
    },
}

/// The factorization state of one IPOPT linear solver instance.
pub struct KktSolver {
    settings: KktSettings,
    /// Current regularizations (lowered by `increase_quality`).
    static_reg: f64,
    pivot_replacement: f64,
    analysis: Option<Arc<Analysis>>,
    ipopt_nonzeros: usize,
    /// The matrix in the analysis' layout (permuted, upper triangle), as IPOPT gave it.
    values: Vec<f64>,
    /// The same with the static regularization: what is factored.
    regularized: Vec<f64>,
    /// Work vectors of the refinement: residual, correction.
    residual: Vec<f64>,
    correction: Vec<f64>,
    permuted: Vec<f64>,
    l_values: Vec<f64>,
    factor_mem: MemBuffer,
    /// Scratch of one triangular solve (every right-hand side is solved on its own).
    solve_mem: MemBuffer,
    factored: bool,
    /// The next solve is the first with a new factorization: only that one may report
    /// [`FactorError::Inaccurate`] (IPOPT takes "singular" as an answer about a new
    /// matrix, not about a later solve with an accepted one).
    first_solve: bool,
}

impl Default for KktSolver {
    fn default() -> Self {
        Self::new(KktSettings::default())
    }
}

impl KktSolver {
    /// A solver with these settings and no structure.
    pub fn new(settings: KktSettings) -> Self {
        Self {
            settings,
            static_reg: settings.static_regularization,
            pivot_replacement: settings.pivot_replacement,
            analysis: None,
            ipopt_nonzeros: 0,
            values: Vec::new(),
            regularized: Vec::new(),
            residual: Vec::new(),
            correction: Vec::new(),
            permuted: Vec::new(),
            l_values: Vec::new(),
            factor_mem: MemBuffer::new(StackReq::EMPTY),
            solve_mem: MemBuffer::new(StackReq::EMPTY),
            factored: false,
            first_solve: false,
        }
    }

    /// Takes a structure (IPOPT's triplets); analyzes it unless this process has seen it
    /// before. Resets the regularization to the settings'.
    pub fn analyze(&mut self, structure: Triplets<'_>) -> Result<(), FactorError> {
        let analysis = analysis::analyze(structure)?;
        self.static_reg = self.settings.static_regularization;
        self.pivot_replacement = self.settings.pivot_replacement;
        self.factored = false;
        // The structure this solver holds already (IPOPT hands it over again at the start
        // of every solve): its buffers fit, and every one is written before it is read.
        if self.analysis.as_ref().is_some_and(|a| Arc::ptr_eq(a, &analysis)) {
            return Ok(());
        }
        let req = analysis.symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
        self.factor_mem = MemBuffer::new(req);
        self.values = vec![0.0; analysis.matrix_len()];
        self.regularized = vec![0.0; analysis.matrix_len()];
        self.residual = vec![0.0; analysis.dim()];
        self.correction = vec![0.0; analysis.dim()];
        self.permuted = vec![0.0; analysis.dim()];
        self.l_values = vec![0.0; analysis.factor_len()];
        self.solve_mem = MemBuffer::new(analysis.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        self.ipopt_nonzeros = structure.rows.len();
        self.analysis = Some(analysis);
        Ok(())
    }

    /// Factorizes IPOPT's values (one per analyzed triplet, in their order). The last
    /// `constraint_rows` rows get the static regularization.
    pub fn factor(&mut self, ipopt_values: &[f64], constraint_rows: usize) -> Result<Inertia, FactorError> {
        let started = Instant::now();
        self.factored = false;
        let analysis = self.analysis.as_ref().ok_or(FactorError::NotAnalyzed)?;
        if ipopt_values.len() != self.ipopt_nonzeros {
            return Err(FactorError::Values { expected: self.ipopt_nonzeros, got: ipopt_values.len() });
        }
        let pattern = &analysis.pattern;
        self.values.fill(0.0);
        for (&dst, &v) in pattern.from_ipopt.iter().zip(ipopt_values) {
            self.values[dst] += v;
        }
        self.regularized.copy_from_slice(&self.values);
        let first_constraint = pattern.dim.saturating_sub(constraint_rows);
        for &new in &analysis.inv[first_constraint..] {
            self.regularized[pattern.diag[new]] -= self.static_reg;
        }
        let matrix = SparseColMatRef::new(analysis.matrix_structure(), &self.regularized);
        let regularization = LdltRegularization {
            dynamic_regularization_signs: None,
            dynamic_regularization_delta: self.pivot_replacement,
            dynamic_regularization_epsilon: self.settings.pivot_tolerance,
        };
        let result = analysis.symbolic.factorize_numeric_ldlt(
            &mut self.l_values,
            matrix,
            Side::Upper,
            regularization,
            Par::Seq,
            MemStack::new(&mut self.factor_mem),
            Default::default(),
        );
        let regularized = match result {
            Ok(_) => count_regularized(&analysis.symbolic, &self.l_values, self.pivot_replacement),
            Err(LdltError::ZeroPivot { index }) => {
                crate::stats::record_factorization(started.elapsed(), 0);
                return Err(FactorError::Singular { index });
            }
        };
        let negative = negative_pivots(&analysis.symbolic, &self.l_values);
        self.factored = true;
        self.first_solve = true;
        crate::stats::record_factorization(started.elapsed(), regularized);
        Ok(Inertia { negative, regularized })
    }

    /// Solves in place for `rhs.len() / dim` right-hand sides stored one after another,
    /// refining each against the unregularized matrix. The first solve after a
    /// factorization fails with [`FactorError::Inaccurate`] when refinement cannot reach
    /// [`KktSettings::singular_residual`].
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<(), FactorError> {
        let started = Instant::now();
        let Some(analysis) = self.analysis.as_ref().filter(|_| self.factored) else {
            return Err(FactorError::Solve { dim: 0, got: rhs.len() });
        };
        let dim = analysis.dim();
        if dim == 0 || rhs.len() % dim != 0 {
            return Err(FactorError::Solve { dim, got: rhs.len() });
        }
        let nrhs = rhs.len() / dim;
        let ldlt = LdltRef::new(&analysis.symbolic, &self.l_values);
        let stack = MemStack::new(&mut self.solve_mem);
        let (a, values, st) = (&analysis.pattern, &self.values, &self.settings);
        let (r, dx, x) = (&mut self.residual, &mut self.correction, &mut self.permuted);
        let (perm, inv) = (&analysis.perm, &analysis.inv);
        let mut solve = |v: &mut [f64]| {
            let m = MatMut::from_column_major_slice_mut(v, dim, 1);
            ldlt.solve_in_place_with_conj(Conj::No, m, Par::Seq, &mut *stack);
        };
        let mut refinements = 0;
        let mut worst = 0.0f64;
        for b in rhs.chunks_exact_mut(dim) {
            // In the permuted order: x = A_reg^-1 b, then x += A_reg^-1 (b - A x) while
            // the residual falls.
            for (new, &old) in perm.iter().enumerate() {
                r[new] = b[old];
            }
            let b_norm = inf_norm(r);
            x.copy_from_slice(r);
            solve(x);
            let mut last = f64::INFINITY;
            for step in 0..=st.refinement_steps {
                let ax_norm = residual(a, values, x, r, dx);
                let r_norm = inf_norm(dx);
                let relative = r_norm / (ax_norm + b_norm).max(f64::MIN_POSITIVE);
                let improved = r_norm < last;
                if !improved || relative <= st.refinement_tolerance || step == st.refinement_steps {
                    worst =
                        worst.max(if improved { relative } else { last / (ax_norm + b_norm).max(f64::MIN_POSITIVE) });
                    break;
                }
                last = r_norm;
                refinements += 1;
                solve(dx);
                for (xi, d) in x.iter_mut().zip(dx.iter()) {
                    *xi += d;
                }
            }
            for (old, &new) in inv.iter().enumerate() {
                b[old] = x[new];
            }
        }
        crate::stats::record_solve(started.elapsed(), nrhs, refinements);
        // NaN (a NaN right-hand side) counts as inaccurate too.
        let accurate = worst <= st.singular_residual;
        if std::mem::take(&mut self.first_solve) && !accurate {
            return Err(FactorError::Inaccurate { relative_residual: worst });
        }
        Ok(())
    }

    /// Lowers both regularizations by the quality step for the factorizations to come;
    /// false once the static one is at its floor (nothing more to give).
    pub fn increase_quality(&mut self) -> bool {
        let next = self.static_reg / self.settings.quality_step;
        if next < self.settings.min_static_regularization {
            return false;
        }
        self.static_reg = next;
        self.pivot_replacement /= self.settings.quality_step;
        true
    }

    /// Dimension of the analyzed structure (0 before one).
    pub fn dim(&self) -> usize {
        self.analysis.as_ref().map_or(0, |a| a.dim())
    }

    /// IPOPT's nonzero count of the analyzed structure: the length `factor` takes.
    pub fn nonzeros(&self) -> usize {
        self.ipopt_nonzeros
    }

    /// The static regularization in use.
    pub fn static_regularization(&self) -> f64 {
        self.static_reg
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// `out = b - A x` for the symmetric `A` stored as one triangle; returns
/// `|A x|_inf`, the scale the residual is measured against.
fn residual(a: &crate::pattern::Pattern, values: &[f64], x: &[f64], b: &[f64], out: &mut [f64]) -> f64 {
    out.copy_from_slice(b);
    let mut abs_ax = 0.0f64;
    for j in 0..a.dim {
        let xj = x[j];
        // Column j's contribution to row j, summed apart: `out[j]` in the loop would be
        // a store-to-load chain through memory.
        let mut row_j = 0.0;
        let column = a.col_ptr[j]..a.col_ptr[j + 1];
        for (&i, &v) in a.row_idx[column.clone()].iter().zip(&values[column]) {
            out[i] -= v * xj;
            if i != j {
                row_j += v * x[i];
            }
        }
        out[j] -= row_j;
    }
    for (o, bi) in out.iter().zip(b) {
        abs_ax = abs_ax.max((bi - o).abs());
    }
    abs_ax
}

/// Calls `f` with every pivot of D.
fn for_each_pivot(
    symbolic: &faer::sparse::linalg::cholesky::SymbolicCholesky<usize>,
    l: &[f64],
    mut f: impl FnMut(f64),
) {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            for &start in &s.col_ptr()[..s.ncols()] {
                f(l[start]);
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let ldlt = supernodal::SupernodalLdltRef::new(s, l);
            for k in 0..s.n_supernodes() {
                let block = ldlt.supernode(k).val();
                for j in 0..block.ncols() {
                    f(block[(j, j)]);
                }
            }
        }
    }
}

fn negative_pivots(symbolic: &faer::sparse::linalg::cholesky::SymbolicCholesky<usize>, l: &[f64]) -> usize {
    let mut negative = 0;
    for_each_pivot(symbolic, l, |d| negative += usize::from(d < 0.0));
    negative
}

/// Pivots equal to the replacement value: faer counts them but its count is not
/// returned through the high-level call.
fn count_regularized(
    symbolic: &faer::sparse::linalg::cholesky::SymbolicCholesky<usize>,
    l: &[f64],
    replacement: f64,
) -> usize {
    let mut n = 0;
    for_each_pivot(symbolic, l, |d| n += usize::from(d.abs() == replacement));
    n
}
