//! Process-wide counters of the solver's work, for `toast-solver bench --breakdown`:
//! read before and after a solve and subtract.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

static ANALYSES: AtomicU64 = AtomicU64::new(0);
static ANALYSIS_HITS: AtomicU64 = AtomicU64::new(0);
static ANALYSIS_NS: AtomicU64 = AtomicU64::new(0);
static FACTORIZATIONS: AtomicU64 = AtomicU64::new(0);
static FACTOR_NS: AtomicU64 = AtomicU64::new(0);
static REGULARIZED_PIVOTS: AtomicU64 = AtomicU64::new(0);
static SOLVES: AtomicU64 = AtomicU64::new(0);
static SOLVE_NS: AtomicU64 = AtomicU64::new(0);
static REFINEMENTS: AtomicU64 = AtomicU64::new(0);

/// Totals since the process started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Structures analyzed (cache misses).
    pub analyses: u64,
    /// Structures found analyzed already.
    pub analysis_hits: u64,
    /// Time in analysis, both kinds, ns.
    pub analysis_ns: u64,
    /// Numeric factorizations.
    pub factorizations: u64,
    /// Time in them, ns (value scatter and inertia count included).
    pub factor_ns: u64,
    /// Pivots replaced because they were tiny.
    pub regularized_pivots: u64,
    /// Right-hand sides solved.
    pub solves: u64,
    /// Time in them, ns (refinement included).
    pub solve_ns: u64,
    /// Iterative refinement steps in them.
    pub refinements: u64,
}

impl Counters {
    /// The totals now.
    pub fn now() -> Self {
        let r = |c: &AtomicU64| c.load(Ordering::Relaxed);
        Self {
            analyses: r(&ANALYSES),
            analysis_hits: r(&ANALYSIS_HITS),
            analysis_ns: r(&ANALYSIS_NS),
            factorizations: r(&FACTORIZATIONS),
            factor_ns: r(&FACTOR_NS),
            regularized_pivots: r(&REGULARIZED_PIVOTS),
            solves: r(&SOLVES),
            solve_ns: r(&SOLVE_NS),
            refinements: r(&REFINEMENTS),
        }
    }

    /// The work done between `earlier` and `self`.
    pub fn since(&self, earlier: &Self) -> Self {
        Self {
            analyses: self.analyses - earlier.analyses,
            analysis_hits: self.analysis_hits - earlier.analysis_hits,
            analysis_ns: self.analysis_ns - earlier.analysis_ns,
            factorizations: self.factorizations - earlier.factorizations,
            factor_ns: self.factor_ns - earlier.factor_ns,
            regularized_pivots: self.regularized_pivots - earlier.regularized_pivots,
            solves: self.solves - earlier.solves,
            solve_ns: self.solve_ns - earlier.solve_ns,
            refinements: self.refinements - earlier.refinements,
        }
    }
}

fn ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

pub(crate) fn record_analysis(hit: bool, took: Duration) {
    if hit { &ANALYSIS_HITS } else { &ANALYSES }.fetch_add(1, Ordering::Relaxed);
    ANALYSIS_NS.fetch_add(ns(took), Ordering::Relaxed);
}

pub(crate) fn record_factorization(took: Duration, regularized: usize) {
    FACTORIZATIONS.fetch_add(1, Ordering::Relaxed);
    FACTOR_NS.fetch_add(ns(took), Ordering::Relaxed);
    REGULARIZED_PIVOTS.fetch_add(regularized as u64, Ordering::Relaxed);
}

pub(crate) fn record_solve(took: Duration, rhs: usize, refinements: usize) {
    SOLVES.fetch_add(rhs as u64, Ordering::Relaxed);
    REFINEMENTS.fetch_add(refinements as u64, Ordering::Relaxed);
    SOLVE_NS.fetch_add(ns(took), Ordering::Relaxed);
}
