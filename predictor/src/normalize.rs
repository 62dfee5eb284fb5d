//! Min-max scaling, fit on the training split (SPEC section 6).

use crate::outputs::OutputMap;
use serde::{Deserialize, Serialize};
use toast_planner::dataset::LayoutInfo;

/// Offsets and scales, per element: `(raw - min) / scale` is in `[0, 1]` over the
/// training split. The losses' MSE is taken in these units (SPEC section 6). Networks see
/// inputs scaled to `[-1, 1]` and emit outputs `y` read as `mean + scale y / 2`, centred
/// on the training mean: a freshly initialized network (outputs near zero) then predicts
/// typical values, not the lower bounds (a rover steering at -90 degrees) nor the middle
/// of a skewed range (obstacle multipliers, mostly zero, reach 1e3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    /// Per parameter.
    pub theta_min: Vec<f64>,
    /// Per parameter (max - min, or 1 where constant).
    pub theta_scale: Vec<f64>,
    /// Per element of a prediction vector (controls, lambda, nu).
    pub pred_min: Vec<f64>,
    /// Per element of a prediction vector.
    pub pred_scale: Vec<f64>,
    /// Per element of a prediction vector: the mean of its group.
    pub pred_mean: Vec<f64>,
    /// Per element of w (states and controls), for the primal MSE.
    pub w_scale: Vec<f64>,
}

/// Running min and max of groups of numbers.
struct Range {
    lo: Vec<f64>,
    hi: Vec<f64>,
    sum: Vec<f64>,
    count: Vec<f64>,
}

impl Range {
    fn new(groups: usize) -> Self {
        Self {
            lo: vec![f64::INFINITY; groups],
            hi: vec![f64::NEG_INFINITY; groups],
            sum: vec![0.0; groups],
            count: vec![0.0; groups],
        }
    }

    fn add(&mut self, group: usize, x: f64) {
        if x.is_finite() {
            self.lo[group] = self.lo[group].min(x);
            self.hi[group] = self.hi[group].max(x);
            self.sum[group] += x;
            self.count[group] += 1.0;
        }
    }

    fn mean(&self, group: usize) -> f64 {
        if self.count[group] > 0.0 { self.sum[group] / self.count[group] } else { 0.0 }
    }

    fn min_scale(&self, group: usize) -> (f64, f64) {
        let (lo, hi) = (self.lo[group], self.hi[group]);
        if !(lo.is_finite() && hi.is_finite()) {
            (0.0, 1.0)
        } else if hi - lo > 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
            (lo, hi - lo)
        } else {
            (lo, 1.0)
        }
    }
}

/// Which group each element belongs to: states and controls by component, lambda by
/// constraint block, nu by the component of the variable it bounds.
struct Groups {
    w: Vec<usize>,
    lambda: Vec<usize>,
    n_w_groups: usize,
    n_lambda_groups: usize,
}

impl Groups {
    fn new(layout: &LayoutInfo) -> Self {
        let stride = layout.nx + layout.nu;
        let w = (0..layout.n_w).map(|j| j % stride).collect();
        let mut lambda = vec![0; layout.n_g];
        for (b, (_, offset, rows, first, end)) in layout.blocks.iter().enumerate() {
            lambda[*offset..offset + rows * (end - first)].fill(b);
        }
        Self { w, lambda, n_w_groups: stride, n_lambda_groups: layout.blocks.len() }
    }
}

impl Normalization {
    /// Fits the scaling on training samples given as `(theta, w, lambda, nu)`; multipliers
    /// are clipped to `[-dual_clip, dual_clip]` first when asked.
    pub fn fit<'a>(
        layout: &LayoutInfo,
        map: &OutputMap,
        samples: impl Iterator<Item = (&'a [f64], &'a [f64], &'a [f64], &'a [f64])>,
        dual_clip: Option<f64>,
    ) -> Self {
        let groups = Groups::new(layout);
        let clip = |x: f64| dual_clip.map_or(x, |c| x.clamp(-c, c));
        let mut theta = Range::new(layout.n_theta);
        let mut w = Range::new(groups.n_w_groups);
        let mut lambda = Range::new(groups.n_lambda_groups);
        let mut nu = Range::new(groups.n_w_groups);
        for (t, ws, ls, ns) in samples {
            for (k, &x) in t.iter().enumerate() {
                theta.add(k, x);
            }
            for (j, &x) in ws.iter().enumerate() {
                w.add(groups.w[j], x);
            }
            for (i, &x) in ls.iter().enumerate() {
                lambda.add(groups.lambda[i], clip(x));
            }
            for (j, &x) in ns.iter().enumerate() {
                nu.add(groups.w[j], clip(x));
            }
        }
        let (theta_min, theta_scale) = (0..layout.n_theta).map(|k| theta.min_scale(k)).unzip();
        let stride = layout.nx + layout.nu;
        let mut pred_min = Vec::with_capacity(map.n_pred());
        let mut pred_scale = Vec::with_capacity(map.n_pred());
        let mut pred_mean = Vec::with_capacity(map.n_pred());
        let mut push = |r: &Range, g: usize| {
            let (m, s) = r.min_scale(g);
            pred_min.push(m);
            pred_scale.push(s);
            pred_mean.push(r.mean(g));
        };
        for k in 0..map.n_controls() {
            push(&w, layout.nx + k % layout.nu);
        }
        for i in 0..layout.n_g {
            push(&lambda, groups.lambda[i]);
        }
        for j in 0..layout.n_w {
            push(&nu, j % stride);
        }
        let w_scale = (0..layout.n_w).map(|j| w.min_scale(groups.w[j]).1).collect();
        Self { theta_min, theta_scale, pred_min, pred_scale, pred_mean, w_scale }
    }

    /// Network inputs: the parameters scaled to `[-1, 1]`.
    pub fn theta(&self, theta: &[f64], out: &mut [f32]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = (2.0 * (theta[k] - self.theta_min[k]) / self.theta_scale[k] - 1.0) as f32;
        }
    }

    /// Element `k` of a prediction from the network's output `y`.
    pub fn prediction(&self, k: usize, y: f32) -> f64 {
        self.pred_mean[k] + 0.5 * self.pred_scale[k] * f64::from(y)
    }
}
