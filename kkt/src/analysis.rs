//! The symbolic analysis of a structure (fill-reducing ordering, elimination tree,
//! supernodes), computed once per structure and shared by every later solve in the
//! process: IPOPT hands over the same structure at the start of every solve of a
//! problem, and this is what MUMPS recomputes each time.

use crate::pattern::{Pattern, PatternError, Triplets};
use faer::Side;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Structures kept; a process solves one or two problems.
const CACHE_CAPACITY: usize = 8;

/// A structure and its symbolic factorization. The matrix is stored already permuted
/// by the fill-reducing ordering, as the upper triangle in compressed columns: the
/// layout faer's simplicial LDL^T reads, so that a factorization moves no index.
#[derive(Debug)]
pub struct Analysis {
    /// The permuted matrix: upper triangle, compressed columns, sorted, diagonal present;
    /// its `from_ipopt` says where IPOPT's values go.
    pub(crate) pattern: Pattern,
    /// `perm[new] = old` and `inv[old] = new` of the fill-reducing ordering.
    pub(crate) perm: Vec<usize>,
    pub(crate) inv: Vec<usize>,
    pub(crate) symbolic: SymbolicCholesky<usize>,
    /// IPOPT's structure as given, the cache key.
    key: (usize, i32, Vec<i32>, Vec<i32>),
}

impl Analysis {
    /// Matrix dimension.
    pub fn dim(&self) -> usize {
        self.pattern.dim
    }

    /// Entries of the lower triangle (with the diagonal).
    pub fn matrix_len(&self) -> usize {
        self.pattern.len()
    }

    /// Entries of the factor L (with the diagonal).
    pub fn factor_len(&self) -> usize {
        self.symbolic.len_val()
    }

    pub(crate) fn matrix_structure(&self) -> SymbolicSparseColMatRef<'_, usize> {
        let p = &self.pattern;
        SymbolicSparseColMatRef::new_checked(p.dim, p.dim, &p.col_ptr, None, &p.row_idx)
    }
}

/// Why a structure could not be analyzed.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// Not a valid structure.
    #[error(transparent)]
    Pattern(#[from] PatternError),
    /// faer's symbolic factorization failed (out of memory or index overflow).
    #[error("symbolic factorization failed: {0:?}")]
    Symbolic(faer::sparse::FaerError),
}

static CACHE: Mutex<Vec<Arc<Analysis>>> = Mutex::new(Vec::new());

/// The analysis of a structure, from the cache when this structure was seen before in
/// the process (the same triplets in the same order).
pub fn analyze(t: Triplets<'_>) -> Result<Arc<Analysis>, AnalysisError> {
    let started = Instant::now();
    let same = |a: &Analysis| a.key.0 == t.dim && a.key.1 == t.base && a.key.2 == t.rows && a.key.3 == t.cols;
    let hit = |cache: &Vec<Arc<Analysis>>| cache.iter().find(|a| same(a)).cloned();
    {
        let cache = CACHE.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(found) = hit(&cache) {
            crate::stats::record_analysis(true, started.elapsed());
            return Ok(found);
        }
    }
    let lower = Pattern::from_triplets(t)?;
    let dim = t.dim;
    let structure = SymbolicSparseColMatRef::new_checked(dim, dim, &lower.col_ptr, None, &lower.row_idx);
    let (mut perm, mut inv) = (vec![0usize; dim], vec![0usize; dim]);
    let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(dim, lower.len()))
        .map_err(|_| AnalysisError::Symbolic(faer::sparse::FaerError::OutOfMemory))?;
    amd::order(&mut perm, &mut inv, structure, amd::Control::default(), MemStack::new(&mut mem))
        .map_err(AnalysisError::Symbolic)?;
    let (pattern, _) = lower.permuted_upper(&inv);
    let structure = SymbolicSparseColMatRef::new_checked(dim, dim, &pattern.col_ptr, None, &pattern.row_idx);
    let symbolic = factorize_symbolic_cholesky(
        structure,
        Side::Upper,
        SymmetricOrdering::Identity,
        CholeskySymbolicParams::default(),
    )
    .map_err(AnalysisError::Symbolic)?;
    let key = (t.dim, t.base, t.rows.to_vec(), t.cols.to_vec());
    let analysis = Arc::new(Analysis { pattern, perm, inv, symbolic, key });
    let mut cache = CACHE.lock().unwrap_or_else(|p| p.into_inner());
    if cache.len() >= CACHE_CAPACITY {
        cache.remove(0);
    }
    cache.push(Arc::clone(&analysis));
    crate::stats::record_analysis(false, started.elapsed());
    Ok(analysis)
}
