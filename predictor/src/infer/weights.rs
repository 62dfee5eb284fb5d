//! Reading f32 weights from a model's safetensors file into nalgebra matrices.

use crate::model_file::ModelError;
use nalgebra::{DMatrix, DVector};
use safetensors::SafeTensors;
use safetensors::tensor::Dtype;
use std::path::{Path, PathBuf};

/// The tensors of one weights file.
pub struct Weights {
    path: PathBuf,
    bytes: Vec<u8>,
}

impl Weights {
    /// Reads the file.
    pub fn read(path: &Path) -> Result<Self, ModelError> {
        let bytes = std::fs::read(path).map_err(|source| ModelError::Read { path: path.into(), source })?;
        SafeTensors::deserialize(&bytes)
            .map_err(|e| ModelError::Weights { path: path.into(), message: e.to_string() })?;
        Ok(Self { path: path.into(), bytes })
    }

    /// A refusal of this file, saying `message`.
    pub fn refuse(&self, message: &str) -> ModelError {
        ModelError::Weights { path: self.path.clone(), message: message.into() }
    }

    /// The tensor `name`, which must be f32 of `shape`, row-major.
    pub fn tensor(&self, name: &str, shape: &[usize]) -> Result<Vec<f32>, ModelError> {
        let bad = |message: String| ModelError::Weights { path: self.path.clone(), message };
        let st = SafeTensors::deserialize(&self.bytes).map_err(|e| bad(e.to_string()))?;
        let t = st.tensor(name).map_err(|_| bad(format!("has no tensor `{name}`")))?;
        if t.dtype() != Dtype::F32 || t.shape() != shape {
            return Err(bad(format!("tensor `{name}` is {:?} {:?}, expected F32 {shape:?}", t.dtype(), t.shape())));
        }
        Ok(t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
    }

    /// A `[rows, cols]` row-major tensor as a matrix.
    pub fn matrix(&self, name: &str, rows: usize, cols: usize) -> Result<DMatrix<f32>, ModelError> {
        Ok(DMatrix::from_row_slice(rows, cols, &self.tensor(name, &[rows, cols])?))
    }

    /// A `[n]` tensor as a vector.
    pub fn vector(&self, name: &str, n: usize) -> Result<DVector<f32>, ModelError> {
        Ok(DVector::from_vec(self.tensor(name, &[n])?))
    }
}
