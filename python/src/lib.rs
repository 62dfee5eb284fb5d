//! # toast_rt: toast-rt from Python
//!
//! A thin PyO3 layer over the toast-rt crates (docs/python.md): every problem of the
//! built-in registry with its NLP's functions and exact derivatives, the five losses
//! and their gradients (the trainer's own code), IPOPT solves, datasets, models and
//! predictions, NumPy arrays in and out. The Rust crates stay the source of truth: no
//! numerics are written here, only checks of what Python passes (shapes, lengths,
//! theta) so that a bad argument is a `toast_rt.ToastError` with the library's one-line
//! message, never a panic. No `unsafe` code (PyO3 and numpy hold the FFI).

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod arrays;
mod data;
mod problem;
mod py_problem;

create_exception!(
    toast_rt,
    ToastError,
    PyValueError,
    "What toast-rt refuses: a bad argument or file, with the one-line message the command line prints."
);

/// The names of the problems this build serves (the built-in registry).
#[pyfunction]
fn problems() -> Vec<&'static str> {
    problem::names()
}

/// The native module, `toast_rt._native` (re-exported by `toast_rt`).
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ToastError", m.py().get_type::<ToastError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(problems, m)?)?;
    m.add_class::<py_problem::PyProblem>()?;
    m.add_class::<py_problem::PySolution>()?;
    m.add_class::<data::PyNormalization>()?;
    m.add_class::<data::PyDataset>()?;
    m.add_class::<data::PyModel>()?;
    m.add_class::<data::PyPredictor>()?;
    Ok(())
}
