//! `toast_rt.Normalization`, `Dataset`, `Model` and `Predictor`: the project's files
//! opened as NumPy arrays, and predictions.

use crate::arrays::{In, out_rows, out1, refuse, vector};
use crate::problem::{DynPredictor, check_len};
use crate::py_problem::PyProblem;
use numpy::{PyArray1, PyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use safetensors::SafeTensors;
use safetensors::tensor::Dtype;
use std::path::PathBuf;
use std::sync::Mutex;
use toast_planner::SolveStatus;
use toast_planner::dataset::Dataset;
use toast_predictor::infer::Conditioning;
use toast_predictor::model_file::{ModelFile, model_paths};
use toast_predictor::normalize::Normalization;

type Arr<'py> = Bound<'py, PyArray1<f64>>;

/// `json.loads(text)`.
fn json_value<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The min-max scaling of a model's inputs and outputs (fit on its training split).
#[pyclass(module = "toast_rt", name = "Normalization", frozen)]
pub struct PyNormalization {
    n: Normalization,
}

impl From<Normalization> for PyNormalization {
    fn from(n: Normalization) -> Self {
        Self { n }
    }
}

impl PyNormalization {
    /// The scaling.
    pub fn get(&self) -> &Normalization {
        &self.n
    }
}

fn finite(what: &str, v: Vec<f64>) -> PyResult<Vec<f64>> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(refuse(format!("normalization {what}[{i}] is {}, not a finite number", v[i]))),
        None => Ok(v),
    }
}

#[pymethods]
impl PyNormalization {
    /// A scaling from its six vectors (as in a model JSON's `normalization`), checked
    /// against `problem`'s sizes.
    #[new]
    fn new(
        problem: &PyProblem,
        theta_min: In<'_>,
        theta_scale: In<'_>,
        pred_min: In<'_>,
        pred_scale: In<'_>,
        pred_mean: In<'_>,
        w_scale: In<'_>,
    ) -> PyResult<Self> {
        let info = problem.info();
        let (name, nt, np, nw) = (info.name, info.layout.n_theta, info.map.n_pred(), info.layout.n_w);
        let v = |a: &In<'_>, what: &str, n: usize| finite(what, vector(a, name, what, n)?);
        Ok(Self {
            n: Normalization {
                theta_min: v(&theta_min, "theta_min", nt)?,
                theta_scale: v(&theta_scale, "theta_scale", nt)?,
                pred_min: v(&pred_min, "pred_min", np)?,
                pred_scale: v(&pred_scale, "pred_scale", np)?,
                pred_mean: v(&pred_mean, "pred_mean", np)?,
                w_scale: v(&w_scale, "w_scale", nw)?,
            },
        })
    }
    /// Minimum of each theta element over the training data.
    #[getter]
    fn theta_min<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.n.theta_min.clone())
    }
    /// Range of each theta element.
    #[getter]
    fn theta_scale<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.n.theta_scale.clone())
    }
    /// Minimum of each prediction element's group.
    #[getter]
    fn pred_min<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.n.pred_min.clone())
    }
    /// Range of each prediction element's group (the MSE terms' unit).
    #[getter]
    fn pred_scale<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.n.pred_scale.clone())
    }
    /// Mean of each prediction element's group: a prediction is `pred_mean + pred_scale * y / 2`.
    #[getter]
    fn pred_mean<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.n.pred_mean.clone())
    }
    /// Range of each `w` element's group (the states' MSE unit).
    #[getter]
    fn w_scale<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.n.w_scale.clone())
    }
    /// The network's input for theta (already in the network's frame): `2 (theta -
    /// theta_min) / theta_scale - 1`, as float32, as the engines compute it.
    fn theta<'py>(&self, py: Python<'py>, theta: In<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let t = vector(&theta, "this normalization", "theta", self.n.theta_min.len())?;
        let mut out = vec![0.0f32; t.len()];
        self.n.theta(&t, &mut out);
        Ok(out1(py, out))
    }
    /// The model JSON's `normalization` object.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.n).map_err(|e| refuse(e.to_string()))
    }
}

/// A dataset of solved instances (`toast-solver dataset`'s folder), its records as arrays.
#[pyclass(module = "toast_rt", name = "Dataset", frozen)]
pub struct PyDataset {
    d: Dataset,
    dir: PathBuf,
}

#[pymethods]
impl PyDataset {
    /// Opens and checks the dataset folder `dir` (dataset.json and its shards).
    #[new]
    fn new(py: Python<'_>, dir: PathBuf) -> PyResult<Self> {
        let d = py.detach(|| Dataset::open(&dir)).map_err(|e| refuse(e.to_string()))?;
        Ok(Self { d, dir })
    }
    fn __repr__(&self) -> String {
        format!(
            "Dataset('{}', {} records of {})",
            self.dir.display(),
            self.d.records.len(),
            self.d.meta.settings.problem
        )
    }
    fn __len__(&self) -> usize {
        self.d.records.len()
    }
    /// Its problem's name.
    #[getter]
    fn problem_name(&self) -> String {
        self.d.meta.settings.problem.clone()
    }
    /// Its problem built with the settings the dataset records.
    fn problem(&self) -> PyResult<PyProblem> {
        PyProblem::build(&self.d.meta.settings.problem, &self.d.meta.settings.problem_settings)
    }
    /// dataset.json, as a dict.
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, &serde_json::to_string(&self.d.meta).map_err(|e| refuse(e.to_string()))?)
    }
    /// Each record's sample index (its draw of the dataset's seed).
    #[getter]
    fn index<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        out1(py, self.d.records.index.clone())
    }
    /// theta, `[records, n_theta]`.
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out_rows(py, self.d.records.theta.clone(), self.d.meta.layout.n_theta, false)
    }
    /// The optima's w, `[records, n_w]` (NaN for unsolved records).
    #[getter]
    fn w<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out_rows(py, self.d.records.w.clone(), self.d.meta.layout.n_w, false)
    }
    /// The optima's constraint multipliers, `[records, n_g]`.
    #[getter]
    fn lam<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out_rows(py, self.d.records.lambda.clone(), self.d.meta.layout.n_g, false)
    }
    /// The optima's bound multipliers, `[records, n_w]`.
    #[getter]
    fn nu<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out_rows(py, self.d.records.nu.clone(), self.d.meta.layout.n_w, false)
    }
    /// The optima's objective.
    #[getter]
    fn cost<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.d.records.cost.clone())
    }
    /// IPOPT iterations of each cold solve.
    #[getter]
    fn iterations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        out1(py, self.d.records.iterations.clone())
    }
    /// IPOPT time of each cold solve, seconds.
    #[getter]
    fn solve_time_s<'py>(&self, py: Python<'py>) -> Arr<'py> {
        out1(py, self.d.records.solve_time_s.clone())
    }
    /// IPOPT's status code of each solve.
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i32>> {
        out1(py, self.d.records.status.clone())
    }
    /// Whether each record counts as solved.
    #[getter]
    fn solved<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        out1(py, self.d.records.status.iter().map(|&c| SolveStatus::code_is_success(c)).collect())
    }
    /// Whether each record is in the test split.
    #[getter]
    fn test<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        out1(py, self.d.records.index.iter().map(|&i| self.d.is_test(i)).collect())
    }
    /// Positions of the solved records, `(train, test)` (what the trainer and
    /// `toast-lab eval` take).
    fn solved_split<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<u64>>, Bound<'py, PyArray1<u64>>) {
        let (a, b) = self.d.solved_split();
        let u = |v: Vec<usize>| v.into_iter().map(|k| k as u64).collect();
        (out1(py, u(a)), out1(py, u(b)))
    }
}

/// A model (`NAME.json` and its weights or ONNX file): its description and weights.
#[pyclass(module = "toast_rt", name = "Model", frozen)]
pub struct PyModel {
    m: ModelFile,
    stem: PathBuf,
}

#[pymethods]
impl PyModel {
    /// Reads and checks `stem.json` (`stem` may end in .json, .safetensors or .onnx).
    #[new]
    fn new(stem: PathBuf) -> PyResult<Self> {
        let (json, _) = model_paths(&stem);
        let m = ModelFile::read(&json).map_err(|e| refuse(e.to_string()))?;
        Ok(Self { m, stem })
    }
    fn __repr__(&self) -> String {
        format!("Model('{}', {} {:?} {})", self.stem.display(), self.m.problem, self.m.net.arch, self.m.loss.kind)
    }
    /// Its name.
    #[getter]
    fn name(&self) -> String {
        self.m.name.clone()
    }
    /// Its problem's name.
    #[getter]
    fn problem_name(&self) -> String {
        self.m.problem.clone()
    }
    /// Its problem, built with the settings the model records.
    fn problem(&self) -> PyResult<PyProblem> {
        PyProblem::build(&self.m.problem, &self.m.problem_settings)
    }
    /// The loss it was trained with and its weights: `{kind, beta_l, beta_grad, l_unit}`.
    #[getter]
    fn loss<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, &serde_json::to_string(&self.m.loss).map_err(|e| refuse(e.to_string()))?)
    }
    /// Whether the network sees theta in its canonical frame.
    #[getter]
    fn frame(&self) -> bool {
        self.m.frame
    }
    /// Whether its one-sided multipliers get their sign by construction.
    #[getter]
    fn dual_feasible(&self) -> bool {
        self.m.dual_feasible
    }
    /// Multipliers clipped to `[-c, c]` in training, if any.
    #[getter]
    fn dual_clip(&self) -> Option<f64> {
        self.m.dual_clip
    }
    /// Its input and output scaling.
    #[getter]
    fn normalization(&self) -> PyNormalization {
        PyNormalization::from(self.m.normalization.clone())
    }
    /// The whole NAME.json, as a dict.
    #[getter]
    fn json<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, &serde_json::to_string(&self.m).map_err(|e| refuse(e.to_string()))?)
    }
    /// The built-in network's weights by name (float32 arrays, safetensors shapes);
    /// empty for an ONNX model.
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        if self.m.onnx.is_some() {
            return Ok(out);
        }
        let (_, path) = model_paths(&self.stem);
        let bytes = std::fs::read(&path).map_err(|e| refuse(format!("{}: cannot read: {e}", path.display())))?;
        let st = SafeTensors::deserialize(&bytes).map_err(|e| refuse(format!("{}: {e}", path.display())))?;
        for (name, t) in st.tensors() {
            if t.dtype() != Dtype::F32 {
                return Err(refuse(format!("{}: tensor `{name}` is {:?}, not F32", path.display(), t.dtype())));
            }
            let v: Vec<f32> = t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            let a = PyArray1::from_vec(py, v);
            out.set_item(name, numpy::PyArrayMethods::reshape(&a, t.shape().to_vec())?)?;
        }
        Ok(out)
    }
    /// The model loaded for prediction, with optional overrides of its repair steps
    /// and dual floor.
    #[pyo3(signature = (repair = None, floor_duals = None))]
    fn predictor(&self, repair: Option<usize>, floor_duals: Option<bool>) -> PyResult<PyPredictor> {
        let problem = self.problem()?;
        let p = problem.lock()?.predictor(&self.stem, Conditioning { repair, floor_duals }).map_err(refuse)?;
        Ok(PyPredictor { p: Mutex::new(p), name: problem.info().name, n_theta: problem.info().layout.n_theta })
    }
}

/// A model loaded for prediction (`toast-predictor predict`'s engine).
#[pyclass(module = "toast_rt", name = "Predictor", frozen)]
pub struct PyPredictor {
    p: Mutex<Box<dyn DynPredictor>>,
    name: &'static str,
    n_theta: usize,
}

impl PyPredictor {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Box<dyn DynPredictor>>> {
        self.p.lock().map_err(|_| refuse("an earlier call on this predictor panicked (a bug in toast-rt)"))
    }
}

type Point<'py> = (Arr<'py>, Arr<'py>, Arr<'py>);

#[pymethods]
impl PyPredictor {
    /// The warm start `(w, lam, nu)` for theta, in the world frame: the rollout of the
    /// predicted controls (repaired if the model asks), the predicted multipliers.
    fn predict<'py>(&self, py: Python<'py>, theta: In<'py>) -> PyResult<Point<'py>> {
        let t = vector(&theta, self.name, "theta", self.n_theta)?;
        let (w, l, n) = self.lock()?.predict(&t).map_err(refuse)?;
        Ok((out1(py, w), out1(py, l), out1(py, n)))
    }
    /// The network's raw outputs for theta (`plans * steps * width` float32, plan-major, no
    /// rollout).
    fn network_outputs<'py>(&self, py: Python<'py>, theta: In<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let t = vector(&theta, self.name, "theta", self.n_theta)?;
        check_len(self.name, "theta", t.len(), self.n_theta).map_err(refuse)?;
        Ok(out1(py, self.lock()?.network_outputs(&t).map_err(refuse)?))
    }
}
