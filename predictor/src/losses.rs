//! The five TOAST losses (SPEC section 6), per sample, with their exact gradients.
//!
//! Computed in f64 by the planner (rollout, Lagrangian, its derivatives and
//! Hessian-vector products), outside the network's graph: a loss returns its value and
//! its gradient with respect to the raw prediction vector, which the trainer feeds back
//! into the graph as `sum(grad * prediction)` (a surrogate with the same gradient). The
//! problem math thus exists once, in `toast-planner`, runs on any training device, and
//! is tested against finite differences (`tests/losses.rs`).

use crate::normalize::Normalization;
use crate::outputs::OutputMap;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use toast_planner::{Nlp, Ocp, Scratch};

/// Which loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LossKind {
    /// MSE of states, controls and multipliers.
    Mse,
    /// MSE of states and controls.
    PrimalMse,
    /// `(L* - L_hat)^2`.
    Lagrangian,
    /// `beta_L (L* - L_hat)^2 + beta_grad |grad_w L_hat|^2`.
    LagrangianGrad,
    /// `beta_L (L* - L_hat)^2 + MSE of states, controls and multipliers`.
    LagrangianMse,
}

impl LossKind {
    /// Every loss.
    pub const ALL: [LossKind; 5] =
        [LossKind::Mse, LossKind::PrimalMse, LossKind::Lagrangian, LossKind::LagrangianGrad, LossKind::LagrangianMse];

    /// Its name on the command line and in model names.
    pub fn name(self) -> &'static str {
        match self {
            LossKind::Mse => "mse",
            LossKind::PrimalMse => "primal-mse",
            LossKind::Lagrangian => "lagrangian",
            LossKind::LagrangianGrad => "lagrangian-grad",
            LossKind::LagrangianMse => "lagrangian-mse",
        }
    }
}

impl fmt::Display for LossKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for LossKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        LossKind::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            format!("unknown loss `{s}` (known: mse, primal-mse, lagrangian, lagrangian-grad, lagrangian-mse)")
        })
    }
}

/// Weights of the loss terms (SPEC defaults: `beta_L` 0.1, `beta_grad` 0.01).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossSettings {
    /// The loss.
    pub kind: LossKind,
    /// Weight of `(L* - L_hat)^2` in the combined losses.
    pub beta_l: f64,
    /// Weight of `|grad_w L_hat|^2` in `lagrangian-grad`.
    pub beta_grad: f64,
    /// The unit `L* - L_hat` is measured in: 1 (the paper's raw term, whose weight then
    /// depends on the problem's cost scale: rover 0.02-0.4, PDG 1e4-6e4), or the spread
    /// of `L*` over the training split (scale-free: `toast-predictor train
    /// --lagrangian-unit spread`). Older models have none: raw.
    #[serde(default = "raw_unit")]
    pub l_unit: f64,
}

fn raw_unit() -> f64 {
    1.0
}

/// One training target: the optimum, as a prediction vector and as `w`, and `L*`.
#[derive(Debug, Clone)]
pub struct Target {
    /// Controls, lambda and nu of the optimum (multipliers clipped if asked).
    pub pred: Vec<f64>,
    /// The optimal `w`.
    pub w: Vec<f64>,
    /// `L(w*, lambda*, nu*)`.
    pub l_star: f64,
}

/// Working memory of the losses for one problem (one per thread).
pub struct LossWorkspace<P: Ocp> {
    /// The problem's NLP (retargeted at each sample's theta).
    pub nlp: Nlp<P>,
    scratch: Scratch,
    w_hat: Vec<f64>,
    d_w: Vec<f64>,
    d_lambda: Vec<f64>,
    d_nu: Vec<f64>,
    lag_w: Vec<f64>,
    residual: Vec<f64>,
    h_r: Vec<f64>,
    j_r: Vec<f64>,
}

impl<P: Ocp> LossWorkspace<P> {
    /// Workspace for `nlp`.
    pub fn new(nlp: Nlp<P>) -> Self {
        let (n_w, n_g) = (nlp.n_w(), nlp.n_g());
        Self {
            scratch: nlp.scratch(),
            w_hat: vec![0.0; n_w],
            d_w: vec![0.0; n_w],
            d_lambda: vec![0.0; n_g],
            d_nu: vec![0.0; n_w],
            lag_w: vec![0.0; n_w],
            residual: vec![0.0; n_w],
            h_r: vec![0.0; n_w],
            j_r: vec![0.0; n_g],
            nlp,
        }
    }

    /// The target of an optimum, clipping its multipliers to `[-c, c]` when asked.
    pub fn target(
        &mut self,
        map: &OutputMap,
        theta: &[f64],
        w: &[f64],
        lambda: &[f64],
        nu: &[f64],
        dual_clip: Option<f64>,
    ) -> Target {
        let clip = |x: f64| dual_clip.map_or(x, |c| x.clamp(-c, c));
        let lambda: Vec<f64> = lambda.iter().map(|&x| clip(x)).collect();
        let nu: Vec<f64> = nu.iter().map(|&x| clip(x)).collect();
        let layout = self.nlp.layout();
        let controls = (0..layout.intervals()).flat_map(|t| layout.controls(t)).map(|j| w[j]);
        let mut pred = Vec::new();
        map.target(controls, &lambda, &nu, &mut pred);
        self.nlp.set_theta(theta).expect("dataset theta is valid");
        let l_star = self.nlp.lagrangian(w, &lambda, &nu, &mut self.scratch);
        Target { pred, w: w.to_vec(), l_star }
    }

    /// The loss of one prediction (raw units) and, into `grad`, its gradient with
    /// respect to the prediction vector.
    #[allow(clippy::too_many_arguments)] // the loss's inputs, each of its own kind
    pub fn loss(
        &mut self,
        settings: &LossSettings,
        norm: &Normalization,
        map: &OutputMap,
        theta: &[f64],
        pred: &[f64],
        target: &Target,
        grad: &mut [f64],
    ) -> f64 {
        self.nlp.set_theta(theta).expect("dataset theta is valid");
        let (u, lambda, nu) = map.split(pred);
        self.nlp.rollout(u, &mut self.w_hat);
        let (n_w, n_g) = (self.nlp.n_w(), self.nlp.n_g());
        let (_, t_lambda, t_nu) = map.split(&target.pred);
        let (_, s_lambda, s_nu) = map.split(&norm.pred_scale);
        self.d_w.fill(0.0);
        self.d_lambda.fill(0.0);
        self.d_nu.fill(0.0);
        let mut value = 0.0;

        let (mse_all, mse_primal, beta_l, beta_grad) = match settings.kind {
            LossKind::Mse => (true, false, 0.0, 0.0),
            LossKind::PrimalMse => (false, true, 0.0, 0.0),
            LossKind::Lagrangian => (false, false, 1.0, 0.0),
            LossKind::LagrangianGrad => (false, false, settings.beta_l, settings.beta_grad),
            LossKind::LagrangianMse => (true, false, settings.beta_l, 0.0),
        };
        if mse_all || mse_primal {
            let n = if mse_all { 2 * n_w + n_g } else { n_w } as f64;
            for j in 0..n_w {
                let e = (self.w_hat[j] - target.w[j]) / norm.w_scale[j];
                value += e * e / n;
                self.d_w[j] += 2.0 * e / norm.w_scale[j] / n;
            }
            if mse_all {
                for i in 0..n_g {
                    let e = (lambda[i] - t_lambda[i]) / s_lambda[i];
                    value += e * e / n;
                    self.d_lambda[i] += 2.0 * e / s_lambda[i] / n;
                }
                for j in 0..n_w {
                    let e = (nu[j] - t_nu[j]) / s_nu[j];
                    value += e * e / n;
                    self.d_nu[j] += 2.0 * e / s_nu[j] / n;
                }
            }
        }
        if beta_l > 0.0 {
            let l_hat = self.nlp.lagrangian(&self.w_hat, lambda, nu, &mut self.scratch);
            let e = (l_hat - target.l_star) / settings.l_unit;
            value += beta_l * e * e;
            let (dw, dl, dn) = (&mut self.lag_w, &mut self.j_r, &mut self.h_r);
            self.nlp.lagrangian_derivatives(&self.w_hat, lambda, nu, &mut self.scratch, dw, dl, dn);
            let c = 2.0 * beta_l * e / settings.l_unit;
            for j in 0..n_w {
                self.d_w[j] += c * dw[j];
                self.d_nu[j] += c * dn[j];
            }
            for (d, &l) in self.d_lambda.iter_mut().zip(dl.iter()) {
                *d += c * l;
            }
        }
        if beta_grad > 0.0 {
            self.nlp.lagrangian_gradient(&self.w_hat, lambda, nu, &mut self.scratch, &mut self.residual);
            value += beta_grad * self.residual.iter().map(|r| r * r).sum::<f64>();
            self.nlp.hessian_vector_product(&self.w_hat, 1.0, lambda, &self.residual, &mut self.scratch, &mut self.h_r);
            self.nlp.jacobian_vector_product(&self.w_hat, &self.residual, &mut self.scratch, &mut self.j_r);
            let c = 2.0 * beta_grad;
            for j in 0..n_w {
                self.d_w[j] += c * self.h_r[j];
                self.d_nu[j] += c * self.residual[j];
            }
            for i in 0..n_g {
                self.d_lambda[i] += c * self.j_r[i];
            }
        }
        let (g_u, rest) = grad.split_at_mut(map.n_controls());
        let (g_lambda, g_nu) = rest.split_at_mut(n_g);
        self.nlp.rollout_vjp(&self.w_hat, u, &self.d_w, g_u);
        g_lambda.copy_from_slice(&self.d_lambda);
        g_nu.copy_from_slice(&self.d_nu);
        value
    }
}

/// The mean loss of a batch, as the trainer takes it, and, unless `grads` is `None`, the
/// gradient of the mean with respect to the predictions (into `grads`, row-major: one
/// row of [`OutputMap::n_pred`] numbers per sample). `samples` gives each sample's theta
/// and target, `preds` its prediction, in the same order; every theta must be valid for
/// the problem ([`Nlp::check_theta`]) and every vector of its length.
pub fn batch_loss<'a, P: Ocp + 'a>(
    ws: &mut LossWorkspace<P>,
    settings: &LossSettings,
    norm: &Normalization,
    map: &OutputMap,
    samples: impl ExactSizeIterator<Item = (&'a [f64], &'a Target)>,
    preds: &[f64],
    grads: Option<&mut [f64]>,
) -> f64 {
    let n = map.n_pred();
    let b = samples.len();
    let mut local = vec![0.0; if grads.is_some() { 0 } else { b * n }];
    let grads = match grads {
        Some(g) => g,
        None => &mut local,
    };
    let total: f64 = samples
        .zip(preds.chunks(n).zip(grads.chunks_mut(n)))
        .map(|((theta, target), (p, g))| ws.loss(settings, norm, map, theta, p, target, g))
        .sum();
    for g in grads.iter_mut() {
        *g /= b as f64;
    }
    total / b as f64
}

/// [`batch_loss`] for a network of `plans` plans (output heads) trained winner takes
/// all: `preds` holds `plans` rows per sample (the sample's plans in order). Each
/// sample's loss is that of its best plan, weighed `1 - relax`, plus `relax` shared
/// equally by the others (the relaxed winner-takes-all of Rupprecht et al. 2017, which
/// keeps a plan that never wins from dying); `relax` 0 is the plain minimum over the
/// plans, which validation uses. Each plan thus learns the optima it is nearest to:
/// where an instance has several (trained as several samples of one theta), or nearby
/// instances differ in which one IPOPT found, the plans divide them instead of
/// averaging between them. With one plan, [`batch_loss`].
#[allow(clippy::too_many_arguments)] // batch_loss's inputs and the two of the plans
pub fn batch_loss_plans<'a, P: Ocp + 'a>(
    ws: &mut LossWorkspace<P>,
    settings: &LossSettings,
    norm: &Normalization,
    map: &OutputMap,
    samples: impl ExactSizeIterator<Item = (&'a [f64], &'a Target)>,
    preds: &[f64],
    plans: usize,
    relax: f64,
    grads: Option<&mut [f64]>,
) -> f64 {
    if plans <= 1 {
        return batch_loss(ws, settings, norm, map, samples, preds, grads);
    }
    let n = map.n_pred();
    let b = samples.len();
    let mut local = vec![0.0; if grads.is_some() { 0 } else { b * plans * n }];
    let grads = match grads {
        Some(g) => g,
        None => &mut local,
    };
    let mut values = vec![0.0; plans];
    let mut total = 0.0;
    for ((theta, target), (p, g)) in samples.zip(preds.chunks(plans * n).zip(grads.chunks_mut(plans * n))) {
        for (k, (pk, gk)) in p.chunks(n).zip(g.chunks_mut(n)).enumerate() {
            values[k] = ws.loss(settings, norm, map, theta, pk, target, gk);
        }
        // The first of least loss; a NaN loss never wins (and, all NaN, the first).
        let winner = (1..plans)
            .fold(0, |w, k| if !values[k].is_nan() && (values[w].is_nan() || values[k] < values[w]) { k } else { w });
        let other = relax / (plans - 1) as f64;
        for (k, gk) in g.chunks_mut(n).enumerate() {
            let weight = if k == winner { 1.0 - relax } else { other };
            // A loser left out (relax 0) or diverged adds nothing: 0 * inf would be NaN.
            if k != winner && (weight == 0.0 || !values[k].is_finite()) {
                gk.fill(0.0);
                continue;
            }
            total += weight * values[k];
            for x in gk.iter_mut() {
                *x *= weight / b as f64;
            }
        }
    }
    total / b as f64
}
