//! NumPy arrays in and out: any array-like of numbers in (converted to f64, copied only
//! where its layout or type asks), new arrays out; every shape checked, with the
//! bindings' one-line messages.

use crate::ToastError;
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// An array-like argument of numbers.
pub type In<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// A bad argument, as Python's exception.
pub fn refuse(message: impl Into<String>) -> PyErr {
    ToastError::new_err(message.into())
}

/// The numbers of `a` in row-major order.
pub fn flat(a: &In<'_>) -> Vec<f64> {
    match a.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => a.as_array().iter().copied().collect(),
    }
}

/// A vector of `n` numbers.
pub fn vector(a: &In<'_>, problem: &str, what: &str, n: usize) -> PyResult<Vec<f64>> {
    if a.ndim() != 1 {
        return Err(refuse(format!("{what} must be one-dimensional, not of shape {:?}", a.shape())));
    }
    crate::problem::check_len(problem, what, a.len(), n).map_err(refuse)?;
    Ok(flat(a))
}

/// Rows of `width` numbers: a vector (one row) or a `[rows, width]` matrix. Returns the
/// numbers, the number of rows, and whether it was a vector.
pub fn rows(a: &In<'_>, problem: &str, what: &str, width: usize) -> PyResult<(Vec<f64>, usize, bool)> {
    match a.shape() {
        [n] => {
            crate::problem::check_len(problem, what, *n, width).map_err(refuse)?;
            Ok((flat(a), 1, true))
        }
        [r, n] => {
            if *n != width {
                return Err(refuse(format!("{what} has rows of {n} numbers, {problem} needs {width}")));
            }
            Ok((flat(a), *r, false))
        }
        s => Err(refuse(format!("{what} must be a vector or a matrix of rows, not of shape {s:?}"))),
    }
}

/// A new 1-D array.
pub fn out1<T: numpy::Element>(py: Python<'_>, v: Vec<T>) -> Bound<'_, PyArray1<T>> {
    PyArray1::from_vec(py, v)
}

/// A new array of rows of `width` numbers, `[rows, width]` even with no rows (a vector
/// when `vector`).
pub fn out_rows<T: numpy::Element>(
    py: Python<'_>,
    v: Vec<T>,
    width: usize,
    vector: bool,
) -> PyResult<Bound<'_, numpy::PyArrayDyn<T>>> {
    let a = PyArray1::from_vec(py, v);
    if vector {
        return Ok(a.to_dyn().clone());
    }
    let rows = a.len().checked_div(width).unwrap_or(0);
    Ok(a.reshape(vec![rows, width])?.to_dyn().clone())
}
