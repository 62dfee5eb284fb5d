//! Counters of the solver's work on this thread, for `toast-solver bench --breakdown`
//! and each solve's record: read before and after a solve and subtract.

use std::cell::Cell;
use std::time::Duration;

thread_local! {
    /// This thread's totals. Per thread, because IPOPT calls its linear solver on the
    /// thread that runs the solve: two solves on two threads (the solver's lanes) each
    /// see their own work.
    static TOTALS: Cell<Counters> = const { Cell::new(Counters::ZERO) };
}

/// Totals since this thread started.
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
    const ZERO: Self = Self {
        analyses: 0,
        analysis_hits: 0,
        analysis_ns: 0,
        factorizations: 0,
        factor_ns: 0,
        regularized_pivots: 0,
        solves: 0,
        solve_ns: 0,
        refinements: 0,
    };

    /// This thread's totals now.
    pub fn now() -> Self {
        TOTALS.get()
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

fn add(f: impl FnOnce(&mut Counters)) {
    TOTALS.with(|t| {
        let mut c = t.get();
        f(&mut c);
        t.set(c);
    });
}

pub(crate) fn record_analysis(hit: bool, took: Duration) {
    add(|c| {
        *if hit { &mut c.analysis_hits } else { &mut c.analyses } += 1;
        c.analysis_ns += ns(took);
    });
}

pub(crate) fn record_factorization(took: Duration, regularized: usize) {
    add(|c| {
        c.factorizations += 1;
        c.factor_ns += ns(took);
        c.regularized_pivots += regularized as u64;
    });
}

pub(crate) fn record_solve(took: Duration, rhs: usize, refinements: usize) {
    add(|c| {
        c.solves += rhs as u64;
        c.refinements += refinements as u64;
        c.solve_ns += ns(took);
    });
}
