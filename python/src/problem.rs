//! A problem of the registry behind one object-safe trait: the Python classes hold a
//! `Box<dyn DynProblem>` built by [`build`], whatever the problem's type.
//!
//! Every method checks what it is given (theta through [`Nlp::check_theta`], every
//! vector's length) before it calls the planner, solver or predictor, whose functions
//! assert their lengths: a wrong input is an `Err` with a one-line message, never a
//! panic.

use toast_planner::dataset::LayoutInfo;
use toast_planner::frame::PointMut;
use toast_planner::{Builtin, Nlp, Problem, ProblemSettings, ProblemTask, Registry, Sampler, Scratch};
use toast_predictor::infer::{Conditioning, Predictor};
use toast_predictor::losses::{LossSettings, LossWorkspace, Target};
use toast_predictor::normalize::Normalization;
use toast_predictor::outputs::OutputMap;
use toast_solver::{Solution, Solver, SolverOptions, WarmStart};

/// What a problem says of itself.
#[derive(Debug, Clone)]
pub struct Info {
    /// Its registry name.
    pub name: &'static str,
    /// The sizes and names of its NLP.
    pub layout: LayoutInfo,
    /// Its settings, every declared one resolved.
    pub settings: ProblemSettings,
    /// The output map of its predictions.
    pub map: OutputMap,
    /// The dual-feasible sign of each prediction element (0: free).
    pub dual_signs: Vec<f64>,
    /// Bounds: `w_L, w_U, g_L, g_U`.
    pub bounds: [Vec<f64>; 4],
}

/// One solved sample as the normalization fits it: `(theta, w, lambda, nu)`.
pub type Sample<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a [f64]);

/// A primal-dual point `(w, lambda, nu)`.
pub type PrimalDual = (Vec<f64>, Vec<f64>, Vec<f64>);

/// One loss call's inputs, all flat and row-major: `b` samples.
pub struct Batch<'a> {
    /// The loss and its weights.
    pub settings: LossSettings,
    /// The scaling the MSE terms are measured in.
    pub norm: &'a Normalization,
    /// `b * n_theta` parameters.
    pub theta: &'a [f64],
    /// `b * n_pred` predictions.
    pub pred: &'a [f64],
    /// `b * n_pred` targets' prediction vectors.
    pub target_pred: &'a [f64],
    /// `b * n_w` targets' `w`.
    pub target_w: &'a [f64],
    /// `b` values of `L*`.
    pub l_star: &'a [f64],
}

/// A loaded predictor of one problem.
pub trait DynPredictor: Send {
    /// The warm start predicted for `theta`.
    fn predict(&mut self, theta: &[f64]) -> Result<PrimalDual, String>;
    /// The network's raw outputs for `theta`.
    fn network_outputs(&mut self, theta: &[f64]) -> Result<Vec<f32>, String>;
}

/// Everything the bindings ask of a problem.
pub trait DynProblem: Send {
    /// Its description.
    fn info(&self) -> &Info;
    /// A copy with its own working memory.
    fn boxed_clone(&self) -> Box<dyn DynProblem>;
    /// `n` parameter vectors, `Sampler::for_sample(seed, first + i)` (`toast-solver sample`).
    fn sample(&self, seed: u64, first: u64, n: usize) -> Vec<f64>;
    /// The problem's cold start for `theta`.
    fn cold_start(&mut self, theta: &[f64]) -> Result<Vec<f64>, String>;
    /// The rollout of `controls` from theta's initial state.
    fn rollout(&mut self, theta: &[f64], controls: &[f64]) -> Result<Vec<f64>, String>;
    /// The gradient with respect to `controls` of a loss whose gradient with respect to
    /// their rollout is `grad_w`.
    fn rollout_vjp(&mut self, theta: &[f64], controls: &[f64], grad_w: &[f64]) -> Result<Vec<f64>, String>;
    /// `f(w)` and its gradient.
    fn objective(&mut self, theta: &[f64], w: &[f64]) -> Result<(f64, Vec<f64>), String>;
    /// `g(w)`.
    fn constraints(&mut self, theta: &[f64], w: &[f64]) -> Result<Vec<f64>, String>;
    /// `J(w)^T v` (`v` of length `n_g`).
    fn constraints_vjp(&mut self, theta: &[f64], w: &[f64], v: &[f64]) -> Result<Vec<f64>, String>;
    /// `J(w) v` (`v` of length `n_w`).
    fn constraints_jvp(&mut self, theta: &[f64], w: &[f64], v: &[f64]) -> Result<Vec<f64>, String>;
    /// The largest excess of any row or variable over its bounds.
    fn violation(&mut self, theta: &[f64], w: &[f64]) -> Result<f64, String>;
    /// `L(w, lambda, nu)` (the losses' Lagrangian).
    fn lagrangian(&mut self, theta: &[f64], point: (&[f64], &[f64], &[f64])) -> Result<f64, String>;
    /// `dL/dw, dL/dlambda, dL/dnu` (what the Lagrangian losses differentiate).
    fn lagrangian_derivatives(&mut self, theta: &[f64], point: (&[f64], &[f64], &[f64])) -> Result<PrimalDual, String>;
    /// `grad_w L = grad f + J^T lambda + nu` (the stationarity residual).
    fn lagrangian_gradient(&mut self, theta: &[f64], point: (&[f64], &[f64], &[f64])) -> Result<Vec<f64>, String>;
    /// `H v`, `H` the Hessian of `sigma f + lambda^T g`.
    fn hessian_vector_product(
        &mut self,
        theta: &[f64],
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &[f64],
    ) -> Result<Vec<f64>, String>;
    /// theta and a point moved into (or, `to_frame` false, out of) theta's canonical frame.
    fn move_to_frame(
        &self,
        theta: &[f64],
        point: (&[f64], &[f64], &[f64]),
        to_frame: bool,
    ) -> Result<(Vec<f64>, PrimalDual), String>;
    /// The scaling of the training data, fit as the trainer fits it.
    fn fit_normalization(&self, samples: &[Sample<'_>], dual_clip: Option<f64>) -> Normalization;
    /// A training target: the optimum's prediction vector and `L*`.
    fn target(
        &mut self,
        theta: &[f64],
        point: (&[f64], &[f64], &[f64]),
        dual_clip: Option<f64>,
    ) -> Result<(Vec<f64>, f64), String>;
    /// The mean loss of a batch and its gradient with respect to the predictions (the
    /// trainer's `batch_loss`).
    fn batch_loss(&mut self, batch: &Batch<'_>) -> Result<(f64, Vec<f64>), String>;
    /// One IPOPT solve, cold or from `warm`, with a solver built for it.
    fn solve(&self, options: SolverOptions, theta: &[f64], warm: Option<PrimalDual>) -> Result<Solution, String>;
    /// The model `stem` loaded for this problem.
    fn predictor(&self, stem: &std::path::Path, conditioning: Conditioning) -> Result<Box<dyn DynPredictor>, String>;
}

/// The problem named `name` of the built-in registry, built with `settings`.
pub fn build(name: &str, settings: &ProblemSettings) -> Result<Box<dyn DynProblem>, String> {
    struct Build;
    impl ProblemTask for Build {
        type Output = Result<Box<dyn DynProblem>, String>;
        fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Self::Output {
            Ok(Box::new(Erased::new(problem, settings.clone())?))
        }
    }
    Builtin::run(name, settings, Build).map_err(|e| e.to_string())?
}

/// The names of the built-in registry's problems.
pub fn names() -> Vec<&'static str> {
    Builtin::names()
}

/// `what has N numbers, PROBLEM needs M`, unless the lengths agree.
pub fn check_len(problem: &str, what: &str, got: usize, expected: usize) -> Result<(), String> {
    if got == expected { Ok(()) } else { Err(format!("{what} has {got} numbers, {problem} needs {expected}")) }
}

struct Erased<P: Problem> {
    problem: P,
    nlp: Nlp<P>,
    scratch: Scratch,
    info: Info,
    losses: Option<LossWorkspace<P>>,
}

impl<P: Problem> Erased<P> {
    fn new(problem: P, settings: ProblemSettings) -> Result<Self, String> {
        let nlp = Nlp::new(problem.clone()).map_err(|e| e.to_string())?;
        let map = OutputMap::new(&nlp);
        let (w_l, w_u) = nlp.w_bounds();
        let (g_l, g_u) = nlp.g_bounds();
        let info = Info {
            name: problem.name(),
            layout: LayoutInfo::of(&nlp),
            settings,
            dual_signs: map.dual_signs(&nlp),
            map,
            bounds: [w_l.to_vec(), w_u.to_vec(), g_l.to_vec(), g_u.to_vec()],
        };
        Ok(Self { scratch: nlp.scratch(), problem, nlp, info, losses: None })
    }

    fn len(&self, what: &str, got: usize, expected: usize) -> Result<(), String> {
        check_len(self.info.name, what, got, expected)
    }

    /// Checks `theta` and retargets the NLP at it.
    fn at(&mut self, theta: &[f64]) -> Result<(), String> {
        self.nlp.check_theta(theta).map_err(|e| e.to_string())?;
        self.nlp.set_theta(theta).map_err(|e| e.to_string())
    }

    fn at_w(&mut self, theta: &[f64], w: &[f64]) -> Result<(), String> {
        self.len("w", w.len(), self.nlp.n_w())?;
        self.at(theta)
    }

    fn at_point(&mut self, theta: &[f64], (w, lambda, nu): (&[f64], &[f64], &[f64])) -> Result<(), String> {
        self.len("lambda", lambda.len(), self.nlp.n_g())?;
        self.len("nu", nu.len(), self.nlp.n_w())?;
        self.at_w(theta, w)
    }

    fn n_controls(&self) -> usize {
        self.info.map.n_controls()
    }
}

impl<P: Problem> DynProblem for Erased<P> {
    fn info(&self) -> &Info {
        &self.info
    }

    fn boxed_clone(&self) -> Box<dyn DynProblem> {
        Box::new(Self {
            problem: self.problem.clone(),
            nlp: self.nlp.clone(),
            scratch: self.nlp.scratch(),
            info: self.info.clone(),
            losses: None,
        })
    }

    fn sample(&self, seed: u64, first: u64, n: usize) -> Vec<f64> {
        (0..n as u64)
            .flat_map(|i| self.problem.sample_theta(&mut Sampler::for_sample(seed, first.saturating_add(i))))
            .collect()
    }

    fn cold_start(&mut self, theta: &[f64]) -> Result<Vec<f64>, String> {
        self.at(theta)?;
        let mut w = vec![0.0; self.nlp.n_w()];
        self.nlp.cold_start(&mut w);
        Ok(w)
    }

    fn rollout(&mut self, theta: &[f64], controls: &[f64]) -> Result<Vec<f64>, String> {
        self.len("controls", controls.len(), self.n_controls())?;
        self.at(theta)?;
        let mut w = vec![0.0; self.nlp.n_w()];
        self.nlp.rollout(controls, &mut w);
        Ok(w)
    }

    fn rollout_vjp(&mut self, theta: &[f64], controls: &[f64], grad_w: &[f64]) -> Result<Vec<f64>, String> {
        self.len("controls", controls.len(), self.n_controls())?;
        self.len("grad_w", grad_w.len(), self.nlp.n_w())?;
        self.at(theta)?;
        let mut w = vec![0.0; self.nlp.n_w()];
        self.nlp.rollout(controls, &mut w);
        let mut out = vec![0.0; controls.len()];
        self.nlp.rollout_vjp(&w, controls, grad_w, &mut out);
        Ok(out)
    }

    fn objective(&mut self, theta: &[f64], w: &[f64]) -> Result<(f64, Vec<f64>), String> {
        self.at_w(theta, w)?;
        let mut grad = vec![0.0; w.len()];
        self.nlp.objective_gradient(w, &mut grad);
        Ok((self.nlp.objective(w), grad))
    }

    fn constraints(&mut self, theta: &[f64], w: &[f64]) -> Result<Vec<f64>, String> {
        self.at_w(theta, w)?;
        let mut g = vec![0.0; self.nlp.n_g()];
        self.nlp.constraints(w, &mut g);
        Ok(g)
    }

    fn constraints_vjp(&mut self, theta: &[f64], w: &[f64], v: &[f64]) -> Result<Vec<f64>, String> {
        self.len("v", v.len(), self.nlp.n_g())?;
        self.at_w(theta, w)?;
        let mut jac = vec![0.0; self.nlp.jacobian_nnz()];
        self.nlp.jacobian_values(w, &mut jac);
        let (rows, cols) = self.nlp.jacobian_structure();
        let mut out = vec![0.0; w.len()];
        for ((&r, &c), &j) in rows.iter().zip(cols).zip(&jac) {
            out[c] += j * v[r];
        }
        Ok(out)
    }

    fn constraints_jvp(&mut self, theta: &[f64], w: &[f64], v: &[f64]) -> Result<Vec<f64>, String> {
        self.len("v", v.len(), self.nlp.n_w())?;
        self.at_w(theta, w)?;
        let mut out = vec![0.0; self.nlp.n_g()];
        self.nlp.jacobian_vector_product(w, v, &mut self.scratch, &mut out);
        Ok(out)
    }

    fn violation(&mut self, theta: &[f64], w: &[f64]) -> Result<f64, String> {
        self.at_w(theta, w)?;
        let mut g = vec![0.0; self.nlp.n_g()];
        self.nlp.constraints(w, &mut g);
        Ok(self.nlp.constraint_violation(w, &g))
    }

    fn lagrangian(&mut self, theta: &[f64], point: (&[f64], &[f64], &[f64])) -> Result<f64, String> {
        self.at_point(theta, point)?;
        let (w, lambda, nu) = point;
        Ok(self.nlp.lagrangian(w, lambda, nu, &mut self.scratch))
    }

    fn lagrangian_derivatives(&mut self, theta: &[f64], point: (&[f64], &[f64], &[f64])) -> Result<PrimalDual, String> {
        self.at_point(theta, point)?;
        let (w, lambda, nu) = point;
        let (mut d_w, mut d_l, mut d_n) = (vec![0.0; w.len()], vec![0.0; lambda.len()], vec![0.0; nu.len()]);
        self.nlp.lagrangian_derivatives(w, lambda, nu, &mut self.scratch, &mut d_w, &mut d_l, &mut d_n);
        Ok((d_w, d_l, d_n))
    }

    fn lagrangian_gradient(&mut self, theta: &[f64], point: (&[f64], &[f64], &[f64])) -> Result<Vec<f64>, String> {
        self.at_point(theta, point)?;
        let (w, lambda, nu) = point;
        let mut out = vec![0.0; w.len()];
        self.nlp.lagrangian_gradient(w, lambda, nu, &mut self.scratch, &mut out);
        Ok(out)
    }

    fn hessian_vector_product(
        &mut self,
        theta: &[f64],
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &[f64],
    ) -> Result<Vec<f64>, String> {
        self.len("lambda", lambda.len(), self.nlp.n_g())?;
        self.len("v", v.len(), self.nlp.n_w())?;
        self.at_w(theta, w)?;
        let mut out = vec![0.0; w.len()];
        self.nlp.hessian_vector_product(w, sigma, lambda, v, &mut self.scratch, &mut out);
        Ok(out)
    }

    fn move_to_frame(
        &self,
        theta: &[f64],
        (w, lambda, nu): (&[f64], &[f64], &[f64]),
        to_frame: bool,
    ) -> Result<(Vec<f64>, PrimalDual), String> {
        self.len("lambda", lambda.len(), self.nlp.n_g())?;
        self.len("nu", nu.len(), self.nlp.n_w())?;
        self.len("w", w.len(), self.nlp.n_w())?;
        self.nlp.check_theta(theta).map_err(|e| e.to_string())?;
        let frame = self.problem.frame(theta);
        let (mut t, mut w, mut lambda, mut nu) = (theta.to_vec(), w.to_vec(), lambda.to_vec(), nu.to_vec());
        self.problem.move_point(&frame, PointMut { w: &mut w, lambda: &mut lambda, nu: &mut nu }, to_frame);
        // theta last: the frame is theta's in the world, the point's move needs it unmoved.
        if to_frame {
            self.problem.move_theta(&frame, &mut t, true);
        }
        Ok((t, (w, lambda, nu)))
    }

    fn fit_normalization(&self, samples: &[Sample<'_>], dual_clip: Option<f64>) -> Normalization {
        Normalization::fit(&self.info.layout, &self.info.map, samples.iter().copied(), dual_clip)
    }

    fn target(
        &mut self,
        theta: &[f64],
        point: (&[f64], &[f64], &[f64]),
        dual_clip: Option<f64>,
    ) -> Result<(Vec<f64>, f64), String> {
        self.at_point(theta, point)?;
        let (w, lambda, nu) = point;
        let map = &self.info.map;
        let ws = self.losses.get_or_insert_with(|| LossWorkspace::new(self.nlp.clone()));
        let t = ws.target(map, theta, w, lambda, nu, dual_clip);
        Ok((t.pred, t.l_star))
    }

    fn batch_loss(&mut self, b: &Batch<'_>) -> Result<(f64, Vec<f64>), String> {
        let (n_theta, n_pred, n_w) = (self.nlp.n_theta(), self.info.map.n_pred(), self.nlp.n_w());
        let count = b.l_star.len();
        if count == 0 {
            return Err("a batch needs at least one sample".into());
        }
        let name = self.info.name;
        check_len(name, "theta", b.theta.len(), count * n_theta)?;
        check_len(name, "pred", b.pred.len(), count * n_pred)?;
        check_len(name, "target pred", b.target_pred.len(), count * n_pred)?;
        check_len(name, "target w", b.target_w.len(), count * n_w)?;
        let norm = b.norm;
        check_len(name, "normalization w_scale", norm.w_scale.len(), n_w)?;
        check_len(name, "normalization pred_scale", norm.pred_scale.len(), n_pred)?;
        for theta in b.theta.chunks(n_theta) {
            self.nlp.check_theta(theta).map_err(|e| e.to_string())?;
        }
        let targets: Vec<Target> = (0..count)
            .map(|k| Target {
                pred: b.target_pred[k * n_pred..(k + 1) * n_pred].to_vec(),
                w: b.target_w[k * n_w..(k + 1) * n_w].to_vec(),
                l_star: b.l_star[k],
            })
            .collect();
        let map = &self.info.map;
        let ws = self.losses.get_or_insert_with(|| LossWorkspace::new(self.nlp.clone()));
        let mut grad = vec![0.0; b.pred.len()];
        let samples = b.theta.chunks(n_theta).zip(&targets);
        let value = toast_predictor::losses::batch_loss(ws, &b.settings, norm, map, samples, b.pred, Some(&mut grad));
        Ok((value, grad))
    }

    fn solve(&self, options: SolverOptions, theta: &[f64], warm: Option<PrimalDual>) -> Result<Solution, String> {
        options.validate().map_err(|e| e.to_string())?;
        let mut solver = Solver::new(self.problem.clone(), options).map_err(|e| e.to_string())?;
        solver.nlp().check_theta(theta).map_err(|e| e.to_string())?;
        let solution = match &warm {
            None => solver.solve_cold(theta),
            Some((w, lambda, nu)) => {
                let start = WarmStart { w, lambda, nu };
                solver.check_warm(start).map_err(|e| e.to_string())?;
                solver.solve_warm(theta, start)
            }
        };
        solution.cloned().map_err(|e| e.to_string())
    }

    fn predictor(&self, stem: &std::path::Path, conditioning: Conditioning) -> Result<Box<dyn DynPredictor>, String> {
        let mut p = Predictor::load(stem, self.problem.clone()).map_err(|e| e.to_string())?;
        p.condition(conditioning);
        let nlp = Nlp::new(self.problem.clone()).map_err(|e| e.to_string())?;
        Ok(Box::new(Loaded { predictor: p, nlp }))
    }
}

struct Loaded<P: Problem> {
    predictor: Predictor<P>,
    /// For checking theta before the predictor sees it (it checks, too).
    nlp: Nlp<P>,
}

impl<P: Problem> DynPredictor for Loaded<P> {
    fn predict(&mut self, theta: &[f64]) -> Result<PrimalDual, String> {
        self.predictor.predict(theta).map_err(|e| e.to_string())?;
        let p = &self.predictor;
        Ok((p.w.clone(), p.lambda.clone(), p.nu.clone()))
    }

    fn network_outputs(&mut self, theta: &[f64]) -> Result<Vec<f32>, String> {
        self.nlp.check_theta(theta).map_err(|e| e.to_string())?;
        Ok(self.predictor.network_outputs(theta).to_vec())
    }
}
