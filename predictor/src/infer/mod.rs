//! Real-time inference: the allocation-free forward pass plus the rollout, producing a
//! full warm start `(w, lambda, nu)` for IPOPT. What the predictor process runs.

mod engines;
mod kernels;
mod weights;

pub use engines::Engine;
pub use weights::Weights;

use crate::model_file::{ModelError, ModelFile, model_paths};
use std::path::Path;
use toast_planner::{Nlp, Ocp, ThetaError};

/// A trained model ready to predict warm starts for one problem.
pub struct Predictor<P: Ocp> {
    /// The model's description.
    pub model: ModelFile,
    engine: Engine,
    nlp: Nlp<P>,
    theta_norm: Vec<f32>,
    out: Vec<f32>,
    pred: Vec<f64>,
    /// The last prediction's primal point (the rollout of its controls).
    pub w: Vec<f64>,
    /// The last prediction's constraint multipliers.
    pub lambda: Vec<f64>,
    /// The last prediction's bound multipliers.
    pub nu: Vec<f64>,
}

impl<P: Ocp> Predictor<P> {
    /// Loads `stem.json` and `stem.safetensors` for `problem`, refusing a model of another
    /// problem or layout.
    pub fn load(stem: &Path, problem: P) -> Result<Self, ModelError> {
        let (json, weights) = model_paths(stem);
        let model = ModelFile::read(&json)?;
        let nlp = Nlp::new(problem).map_err(|e| ModelError::Parse { path: json.clone(), message: e.to_string() })?;
        if model.problem != nlp.problem().name() || model.layout != toast_planner::dataset::LayoutInfo::of(&nlp) {
            return Err(ModelError::Parse {
                path: json,
                message: format!(
                    "is a {} model, not one of this build's {} problem",
                    model.problem,
                    nlp.problem().name()
                ),
            });
        }
        let engine = Engine::load(&model.net, &Weights::read(&weights)?)?;
        let (n_w, n_g) = (nlp.n_w(), nlp.n_g());
        Ok(Self {
            theta_norm: vec![0.0; model.layout.n_theta],
            out: vec![0.0; model.output_map.n_outputs()],
            pred: vec![0.0; model.output_map.n_pred()],
            w: vec![0.0; n_w],
            lambda: vec![0.0; n_g],
            nu: vec![0.0; n_w],
            engine,
            nlp,
            model,
        })
    }

    /// The network's raw outputs for `theta` (no rollout), for tests and benchmarks.
    pub fn network_outputs(&mut self, theta: &[f64]) -> &[f32] {
        self.model.normalization.theta(theta, &mut self.theta_norm);
        self.engine.forward(&self.theta_norm, &mut self.out);
        &self.out
    }

    /// Predicts a warm start for `theta` into [`w`](Predictor::w),
    /// [`lambda`](Predictor::lambda), [`nu`](Predictor::nu). No allocation.
    pub fn predict(&mut self, theta: &[f64]) -> Result<(), ThetaError> {
        self.nlp.set_theta(theta)?;
        self.model.normalization.theta(theta, &mut self.theta_norm);
        self.engine.forward(&self.theta_norm, &mut self.out);
        let norm = &self.model.normalization;
        for (k, p) in self.pred.iter_mut().enumerate() {
            *p = norm.prediction(k, self.out[self.model.output_map.slot[k]]);
        }
        let (u, lambda, nu) = self.model.output_map.split(&self.pred);
        self.nlp.rollout(u, &mut self.w);
        self.lambda.copy_from_slice(lambda);
        self.nu.copy_from_slice(nu);
        Ok(())
    }

    /// The NLP (for the cost of a prediction).
    pub fn nlp(&self) -> &Nlp<P> {
        &self.nlp
    }
}
