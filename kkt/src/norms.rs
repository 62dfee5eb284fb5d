//! The vector norms and NaN-aware comparisons of the refinement: a NaN residual is never
//! accurate and never an improvement.

pub(crate) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `x <= limit`, false for NaN.
pub(crate) fn at_most(x: f64, limit: f64) -> bool {
    x.partial_cmp(&limit).is_some_and(|o| o.is_le())
}

/// `x < limit`, false for NaN.
pub(crate) fn below(x: f64, limit: f64) -> bool {
    x.partial_cmp(&limit).is_some_and(|o| o.is_lt())
}
