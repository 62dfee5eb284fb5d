//! Real-time inference: the allocation-free forward pass plus the rollout, producing a
//! full warm start `(w, lambda, nu)` for IPOPT. What the predictor process runs.

mod engines;
pub(crate) mod kernels;
mod onnx;
mod weights;

pub use engines::Engine;
pub use weights::Weights;

use crate::model_file::{ModelError, ModelFile, model_paths};
use crate::outputs::OutputMap;
use std::path::Path;
use toast_planner::frame::{Frame, PointMut};
use toast_planner::{MeritWork, Nlp, Ocp, RepairWork, Scratch, ThetaError};

/// Overrides of a model's own warm-start conditioning (each `None`: keep the model's
/// setting from its JSON).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Conditioning {
    /// Repair steps after the rollout ([`Predictor::repair`]).
    pub repair: Option<usize>,
    /// The dual floor ([`Predictor::floor_duals`]).
    pub floor_duals: Option<bool>,
}

/// A trained model ready to predict warm starts for one problem.
pub struct Predictor<P: Ocp> {
    /// The model's description.
    pub model: ModelFile,
    engine: Engine,
    nlp: Nlp<P>,
    theta_norm: Vec<f32>,
    /// theta in the network's frame.
    theta_frame: Vec<f64>,
    /// Dual-feasible sign of each prediction element (all zero: no projection).
    signs: Vec<f64>,
    /// Gauss-Newton repair steps after the rollout ([`Nlp::repair`]; 0: none). Starts
    /// at the model's own setting.
    pub repair: usize,
    /// Raise the multipliers of the constraints the predicted point touches to
    /// [`toast_planner::DUAL_FLOOR`] ([`Nlp::floor_active_duals`]). Starts at the
    /// model's own setting.
    pub floor_duals: bool,
    repair_work: RepairWork,
    controls: Vec<f64>,
    scratch: Scratch,
    out: Vec<f32>,
    pred: Vec<f64>,
    /// The last prediction's primal point (the rollout of its controls).
    pub w: Vec<f64>,
    /// The last prediction's constraint multipliers.
    pub lambda: Vec<f64>,
    /// The last prediction's bound multipliers.
    pub nu: Vec<f64>,
    /// Which of the network's plans the last prediction is (0 with one plan): the one of
    /// least merit at theta.
    pub plan: usize,
    /// A network of several plans: the merit of each at the last theta.
    pub plan_merits: Vec<f64>,
    merit_work: MeritWork,
    /// The best plan so far while the plans are compared.
    best: (Vec<f64>, Vec<f64>, Vec<f64>),
}

impl<P: Ocp> Predictor<P> {
    /// Applies `c`'s overrides to the model's conditioning.
    pub fn condition(&mut self, c: Conditioning) {
        if let Some(r) = c.repair {
            self.repair = r;
        }
        if let Some(f) = c.floor_duals {
            self.floor_duals = f;
        }
    }

    /// Loads `stem.json` and `stem.safetensors` (an ONNX model: the JSON's `onnx` file)
    /// for `problem`, refusing a model of another problem or layout.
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
        if model.output_map != OutputMap::new(&nlp) {
            return Err(ModelError::Parse {
                path: json,
                message: "its output_map is not the one of this build's problem (retrain the model)".into(),
            });
        }
        let engine = match model.onnx_path(&json) {
            Some(onnx) => Engine::onnx(&onnx, &model.net)?,
            None => Engine::load(&model.net, &Weights::read(&weights)?)?,
        };
        let signs =
            if model.dual_feasible { model.output_map.dual_signs(&nlp) } else { vec![0.0; model.output_map.n_pred()] };
        let (n_w, n_g) = (nlp.n_w(), nlp.n_g());
        let several = model.net.plans > 1;
        let best = if several { (vec![0.0; n_w], vec![0.0; n_g], vec![0.0; n_w]) } else { Default::default() };
        Ok(Self {
            theta_norm: vec![0.0; model.layout.n_theta],
            theta_frame: vec![0.0; model.layout.n_theta],
            signs,
            repair: model.repair,
            floor_duals: model.floor_duals,
            repair_work: RepairWork::new(&nlp),
            controls: vec![0.0; model.output_map.n_controls()],
            scratch: nlp.scratch(),
            out: vec![0.0; model.net.outputs()],
            pred: vec![0.0; model.output_map.n_pred()],
            w: vec![0.0; n_w],
            lambda: vec![0.0; n_g],
            nu: vec![0.0; n_w],
            plan: 0,
            plan_merits: vec![f64::NAN; if several { model.net.plans } else { 0 }],
            merit_work: nlp.merit_work(),
            best,
            engine,
            nlp,
            model,
        })
    }

    /// The network's plans (output heads).
    pub fn plans(&self) -> usize {
        self.model.net.plans
    }

    /// The network's raw outputs for `theta` (no rollout), for tests and benchmarks:
    /// every plan's, plan-major.
    pub fn network_outputs(&mut self, theta: &[f64]) -> &[f32] {
        self.frame_theta(theta);
        self.model.normalization.theta(&self.theta_frame, &mut self.theta_norm);
        self.engine.forward(&self.theta_norm, &mut self.out);
        &self.out
    }

    /// `theta` in the network's frame, into `theta_frame`; returns the frame.
    fn frame_theta(&mut self, theta: &[f64]) -> Frame {
        self.theta_frame.copy_from_slice(theta);
        if !self.model.frame {
            return Frame::IDENTITY;
        }
        let problem = self.nlp.problem();
        let frame = problem.frame(theta);
        problem.move_theta(&frame, &mut self.theta_frame, true);
        frame
    }

    /// Predicts a warm start for `theta` into [`w`](Predictor::w),
    /// [`lambda`](Predictor::lambda), [`nu`](Predictor::nu), in the world frame. A
    /// network of several plans gives the one of least merit at `theta` (NaN merit last;
    /// the first of equals), and says which in [`plan`](Predictor::plan). No allocation.
    pub fn predict(&mut self, theta: &[f64]) -> Result<(), ThetaError> {
        self.nlp.check_theta(theta)?;
        let frame = self.frame_theta(theta);
        self.nlp.set_theta(&self.theta_frame)?;
        self.model.normalization.theta(&self.theta_frame, &mut self.theta_norm);
        self.engine.forward(&self.theta_norm, &mut self.out);
        let plans = self.model.net.plans;
        self.plan = 0;
        if plans == 1 {
            self.point_of_plan(0);
        } else {
            let mut least = f64::INFINITY;
            for k in 0..plans {
                self.point_of_plan(k);
                let m =
                    self.nlp.merit(&self.w, &self.lambda, &self.nu, &mut self.scratch, &mut self.merit_work).value();
                self.plan_merits[k] = m;
                // `value()` is never NaN: a plan with a NaN anywhere has an infinite merit.
                if k == 0 || m < least {
                    (self.plan, least) = (k, m);
                    std::mem::swap(&mut self.w, &mut self.best.0);
                    std::mem::swap(&mut self.lambda, &mut self.best.1);
                    std::mem::swap(&mut self.nu, &mut self.best.2);
                }
            }
            std::mem::swap(&mut self.w, &mut self.best.0);
            std::mem::swap(&mut self.lambda, &mut self.best.1);
            std::mem::swap(&mut self.nu, &mut self.best.2);
        }
        if self.model.frame {
            let point = PointMut { w: &mut self.w, lambda: &mut self.lambda, nu: &mut self.nu };
            self.nlp.problem().move_point(&frame, point, false);
        }
        Ok(())
    }

    /// Plan `k` of the network's last outputs as a point in the network's frame
    /// (the NLP set at its theta), into `w`, `lambda`, `nu`.
    fn point_of_plan(&mut self, k: usize) {
        let norm = &self.model.normalization;
        let out = &self.out[k * self.model.net.plan_outputs()..];
        for (j, p) in self.pred.iter_mut().enumerate() {
            *p = norm.prediction(j, out[self.model.output_map.slot[j]]);
        }
        OutputMap::project_signs(&mut self.pred, &self.signs);
        let (u, lambda, nu) = self.model.output_map.split(&self.pred);
        self.nlp.rollout(u, &mut self.w);
        if self.repair > 0 {
            self.controls.copy_from_slice(u);
            self.nlp.repair(&mut self.controls, &mut self.w, self.repair, &mut self.scratch, &mut self.repair_work);
        }
        self.lambda.copy_from_slice(lambda);
        self.nu.copy_from_slice(nu);
        if self.floor_duals {
            self.nlp.floor_active_duals(&self.w, &mut self.lambda, &mut self.nu, &mut self.scratch);
        }
    }
}
