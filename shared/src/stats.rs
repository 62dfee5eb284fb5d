//! The one percentile definition of every report (solver benches, dataset info, lab
//! evaluations, the simulator's phase tables).

/// How every report computes a percentile, for its captions.
pub const PERCENTILE_METHOD: &str = "linear interpolation between order statistics (NumPy's default)";

/// The `q`-quantile (`0 <= q <= 1`, clamped) of `sorted` (ascending) by
/// [`PERCENTILE_METHOD`], so numbers compare with those computed in Python; NaN when
/// `sorted` is empty.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

/// `values` sorted ascending (NaNs last), ready for [`quantile`].
pub fn sorted(mut values: Vec<f64>) -> Vec<f64> {
    values.sort_by(f64::total_cmp);
    values
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_numpy_linear_percentiles() {
        // numpy.percentile([1, 2, 3, 4, 10], [0, 50, 90, 99, 100]) = [1, 3, 7.6, 9.76, 10]
        let s = sorted(vec![4.0, 1.0, 10.0, 3.0, 2.0]);
        let q: Vec<f64> = [0.0, 0.5, 0.9, 0.99, 1.0].iter().map(|&q| quantile(&s, q)).collect();
        assert_eq!((q[0], q[1], q[4]), (1.0, 3.0, 10.0));
        assert!((q[2] - 7.6).abs() < 1e-12 && (q[3] - 9.76).abs() < 1e-12);
        assert!(quantile(&[], 0.5).is_nan());
        assert_eq!(quantile(&[7.0], 0.99), 7.0);
    }
}
