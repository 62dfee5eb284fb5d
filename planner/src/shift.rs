//! Warm starts from the previous cycle's primal-dual solution: the classic MPC shift
//! (advanced by one node, the last node repeated), the baseline a learned warm start has
//! to beat, and the same solution re-timed over the new horizon.

use crate::{Nlp, Ocp};

impl<P: Ocp> Nlp<P> {
    /// Shifts `(w, lambda, nu)` of the previous cycle by one node into the `out_*`
    /// buffers: states, controls, bound multipliers and every per-node constraint
    /// multiplier of node `t` take the values of node `t + 1`; the last node (the last
    /// control interval, the last node of each block) keeps its own. The initial-state
    /// rows keep their multipliers (they bind `z_0` whatever the state).
    pub fn shift(
        &self,
        w: &[f64],
        lambda: &[f64],
        nu: &[f64],
        out_w: &mut [f64],
        out_lambda: &mut [f64],
        out_nu: &mut [f64],
    ) {
        self.remap([w, lambda, nu], [out_w, out_lambda, out_nu], shifted);
    }

    /// Re-times the previous cycle's `(w, lambda, nu)` into the `out_*` buffers: what is
    /// left of the last plan (from node 1 to its end, `N - 2` intervals) spread over the
    /// new horizon's `N - 1` intervals, each node and each block row linearly
    /// interpolated at its fractional position. Why: with a fixed final time, the new
    /// cycle's problem lands (or reaches its goal) one interval later than the shifted
    /// plan does, and the shift makes up for it all in its last interval.
    pub fn stretch(
        &self,
        w: &[f64],
        lambda: &[f64],
        nu: &[f64],
        out_w: &mut [f64],
        out_lambda: &mut [f64],
        out_nu: &mut [f64],
    ) {
        self.remap([w, lambda, nu], [out_w, out_lambda, out_nu], retimed);
    }

    /// Writes each node, control interval and block row `k` of `count` of the outputs
    /// from the item(s) of the last plan that `at(k, count)` names: `(lo, hi, a)`, the
    /// blend `(1 - a) lo + a hi` (`a = 0`: a copy).
    fn remap(&self, [w, lambda, nu]: [&[f64]; 3], [out_w, out_lambda, out_nu]: [&mut [f64]; 3], at: Place) {
        let l = self.layout();
        for (src, dst) in [(w, out_w), (nu, out_nu)] {
            for t in 0..l.nodes {
                let (lo, hi, a) = at(t, l.nodes);
                blend(&mut dst[l.states(t)], &src[l.states(lo)], &src[l.states(hi)], a);
                if t + 1 < l.nodes {
                    let (lo, hi, a) = at(t, l.intervals());
                    blend(&mut dst[l.controls(t)], &src[l.controls(lo)], &src[l.controls(hi)], a);
                }
            }
        }
        for b in self.blocks() {
            let rows = |k: usize| b.row_offset + k * b.rows..b.row_offset + (k + 1) * b.rows;
            for k in 0..b.nodes.len() {
                let (lo, hi, a) = at(k, b.nodes.len());
                blend(&mut out_lambda[rows(k)], &lambda[rows(lo)], &lambda[rows(hi)], a);
            }
        }
    }
}

/// Where item `k` of `count` (nodes, intervals or a block's rows) of the new horizon is
/// taken from in the last plan: the two items around it and the weight of the second.
type Place = fn(usize, usize) -> (usize, usize, f64);

/// `dst = (1 - a) x + a y`, an exact copy of `x` where `a` is 0.
fn blend(dst: &mut [f64], x: &[f64], y: &[f64], a: f64) {
    if a == 0.0 {
        dst.copy_from_slice(x);
    } else {
        for ((d, x), y) in dst.iter_mut().zip(x).zip(y) {
            *d = (1.0 - a) * x + a * y;
        }
    }
}

/// The shift's [`Place`]: item `k + 1`, the last item keeping its own.
fn shifted(k: usize, count: usize) -> (usize, usize, f64) {
    let k = (k + 1).min(count - 1);
    (k, k, 0.0)
}

/// The re-timing's [`Place`]: items `1..count` of the last plan spread over `0..count`.
/// Fewer than three items are shifted.
fn retimed(k: usize, count: usize) -> (usize, usize, f64) {
    if count < 3 {
        return shifted(k, count);
    }
    let s = 1.0 + k as f64 * (count - 2) as f64 / (count - 1) as f64;
    let lo = (s.floor() as usize).min(count - 1);
    let hi = (lo + 1).min(count - 1);
    (lo, hi, s - lo as f64)
}

#[cfg(test)]
mod tests {
    use crate::{Nlp, Pdg};

    #[test]
    fn shift_moves_every_node_one_step_earlier() {
        let nlp = Nlp::new(Pdg::default()).unwrap();
        let l = nlp.layout();
        let w: Vec<f64> = (0..nlp.n_w()).map(|i| i as f64).collect();
        let lambda: Vec<f64> = (0..nlp.n_g()).map(|i| i as f64).collect();
        let nu: Vec<f64> = w.iter().map(|v| -v).collect();
        let (mut sw, mut sl, mut sn) = (vec![0.0; nlp.n_w()], vec![0.0; nlp.n_g()], vec![0.0; nlp.n_w()]);
        nlp.shift(&w, &lambda, &nu, &mut sw, &mut sl, &mut sn);
        assert_eq!(sw[l.states(0)], w[l.states(1)]);
        assert_eq!(sw[l.controls(3)], w[l.controls(4)]);
        assert_eq!(sw[l.states(l.nodes - 1)], w[l.states(l.nodes - 1)]);
        assert_eq!(sw[l.controls(l.nodes - 2)], w[l.controls(l.nodes - 2)]);
        assert_eq!(sn[l.states(2)], nu[l.states(3)]);
        for b in nlp.blocks() {
            let n = b.nodes.len();
            let row = |k: usize| b.row_offset + k * b.rows;
            assert_eq!(sl[row(0)], lambda[row(1.min(n - 1))], "{}", b.name);
            assert_eq!(sl[row(n - 1)], lambda[row(n - 1)], "{}", b.name);
        }
        let mut seen = sl.clone();
        seen.sort_by(f64::total_cmp);
        seen.dedup();
        assert!(seen.len() > nlp.n_g() / 2, "rows come from their own block");
    }

    #[test]
    fn stretch_spreads_the_rest_of_a_plan_over_the_whole_horizon() {
        let nlp = Nlp::new(Pdg::default()).unwrap();
        let l = nlp.layout();
        // Every entry of node t (and of interval t) is t; every row of a block's k-th
        // node is k: the re-timed plan shows where each item was taken from.
        let mut w = vec![0.0; nlp.n_w()];
        for t in 0..l.nodes {
            w[l.states(t)].fill(t as f64);
            if t + 1 < l.nodes {
                w[l.controls(t)].fill(t as f64);
            }
        }
        let mut lambda = vec![0.0; nlp.n_g()];
        for b in nlp.blocks() {
            for k in 0..b.nodes.len() {
                lambda[b.row_offset + k * b.rows..][..b.rows].fill(k as f64);
            }
        }
        let nu: Vec<f64> = w.iter().map(|v| -v).collect();
        let (mut sw, mut sl, mut sn) = (vec![0.0; nlp.n_w()], vec![0.0; nlp.n_g()], vec![0.0; nlp.n_w()]);
        nlp.stretch(&w, &lambda, &nu, &mut sw, &mut sl, &mut sn);
        let at = |k: usize, count: usize| 1.0 + k as f64 * (count - 2) as f64 / (count - 1) as f64;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        for t in 0..l.nodes {
            assert!(sw[l.states(t)].iter().all(|&v| close(v, at(t, l.nodes))), "node {t}");
            assert!(sn[l.states(t)].iter().all(|&v| close(v, -at(t, l.nodes))), "node {t}");
            if t + 1 < l.nodes {
                assert!(sw[l.controls(t)].iter().all(|&v| close(v, at(t, l.nodes - 1))), "interval {t}");
            }
        }
        // The new plan starts where the last one stood a node later and ends where it ended.
        assert_eq!(sw[l.states(0)], w[l.states(1)]);
        assert_eq!(sw[l.states(l.nodes - 1)], w[l.states(l.nodes - 1)]);
        for b in nlp.blocks() {
            let n = b.nodes.len();
            for k in 0..n {
                let want = if n < 3 { (k + 1).min(n - 1) as f64 } else { at(k, n) };
                let rows = &sl[b.row_offset + k * b.rows..][..b.rows];
                assert!(rows.iter().all(|&v| close(v, want)), "{} node {k}: {rows:?}", b.name);
            }
        }
    }
}
