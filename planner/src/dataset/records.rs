//! Records in columns, and their chunk files.

use super::DatasetError;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

/// Solved (or not) instances, one row per record, in columns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Records {
    /// Length of theta.
    pub n_theta: usize,
    /// Length of w and nu.
    pub n_w: usize,
    /// Length of lambda.
    pub n_g: usize,
    /// Sample index of each record.
    pub index: Vec<u64>,
    /// `[n, n_theta]`, row-major.
    pub theta: Vec<f64>,
    /// `[n, n_w]` (NaN unless solved).
    pub w: Vec<f64>,
    /// `[n, n_g]` (NaN unless solved).
    pub lambda: Vec<f64>,
    /// `[n, n_w]` (NaN unless solved).
    pub nu: Vec<f64>,
    /// Objective at the final iterate.
    pub cost: Vec<f64>,
    /// IPOPT iterations.
    pub iterations: Vec<u64>,
    /// Wall time inside IPOPT, s.
    pub solve_time_s: Vec<f64>,
    /// IPOPT status code.
    pub status: Vec<i32>,
}

/// One record to append.
#[derive(Debug, Clone, Copy)]
pub struct Record<'a> {
    /// Sample index.
    pub index: u64,
    /// Parameters.
    pub theta: &'a [f64],
    /// The optimum, or `None` when the solve did not converge (stored as NaN).
    pub optimum: Option<(&'a [f64], &'a [f64], &'a [f64])>,
    /// Objective at the final iterate.
    pub cost: f64,
    /// IPOPT iterations.
    pub iterations: u64,
    /// IPOPT wall time, s.
    pub solve_time_s: f64,
    /// IPOPT status code.
    pub status: i32,
}

fn bytes_f64(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn bytes_i64(v: impl Iterator<Item = i64>) -> Vec<u8> {
    v.flat_map(|x| x.to_le_bytes()).collect()
}

impl Records {
    /// No records, for vectors of these lengths.
    pub fn new(n_theta: usize, n_w: usize, n_g: usize) -> Self {
        Self { n_theta, n_w, n_g, ..Default::default() }
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// No records.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Appends one record.
    pub fn push(&mut self, r: Record<'_>) {
        assert_eq!(r.theta.len(), self.n_theta, "theta has the wrong length");
        self.index.push(r.index);
        self.theta.extend_from_slice(r.theta);
        match r.optimum {
            Some((w, lambda, nu)) => {
                assert!(w.len() == self.n_w && lambda.len() == self.n_g && nu.len() == self.n_w, "wrong lengths");
                self.w.extend_from_slice(w);
                self.lambda.extend_from_slice(lambda);
                self.nu.extend_from_slice(nu);
            }
            None => {
                self.w.extend(std::iter::repeat_n(f64::NAN, self.n_w));
                self.lambda.extend(std::iter::repeat_n(f64::NAN, self.n_g));
                self.nu.extend(std::iter::repeat_n(f64::NAN, self.n_w));
            }
        }
        self.cost.push(r.cost);
        self.iterations.push(r.iterations);
        self.solve_time_s.push(r.solve_time_s);
        self.status.push(r.status);
    }

    /// Appends record `k` of `other` (same lengths).
    pub fn push_from(&mut self, other: &Records, k: usize) {
        self.index.push(other.index[k]);
        self.theta.extend_from_slice(other.theta_of(k));
        self.w.extend_from_slice(other.w_of(k));
        self.lambda.extend_from_slice(other.lambda_of(k));
        self.nu.extend_from_slice(other.nu_of(k));
        self.cost.push(other.cost[k]);
        self.iterations.push(other.iterations[k]);
        self.solve_time_s.push(other.solve_time_s[k]);
        self.status.push(other.status[k]);
    }

    /// Appends all records of `other` (same lengths).
    pub fn extend(&mut self, other: &Records) {
        assert!(other.n_theta == self.n_theta && other.n_w == self.n_w && other.n_g == self.n_g, "wrong lengths");
        self.index.extend_from_slice(&other.index);
        self.theta.extend_from_slice(&other.theta);
        self.w.extend_from_slice(&other.w);
        self.lambda.extend_from_slice(&other.lambda);
        self.nu.extend_from_slice(&other.nu);
        self.cost.extend_from_slice(&other.cost);
        self.iterations.extend_from_slice(&other.iterations);
        self.solve_time_s.extend_from_slice(&other.solve_time_s);
        self.status.extend_from_slice(&other.status);
    }

    /// Row `k` of theta.
    pub fn theta_of(&self, k: usize) -> &[f64] {
        &self.theta[k * self.n_theta..(k + 1) * self.n_theta]
    }

    /// Row `k` of w.
    pub fn w_of(&self, k: usize) -> &[f64] {
        &self.w[k * self.n_w..(k + 1) * self.n_w]
    }

    /// Row `k` of lambda.
    pub fn lambda_of(&self, k: usize) -> &[f64] {
        &self.lambda[k * self.n_g..(k + 1) * self.n_g]
    }

    /// Row `k` of nu.
    pub fn nu_of(&self, k: usize) -> &[f64] {
        &self.nu[k * self.n_w..(k + 1) * self.n_w]
    }

    /// Writes the records as one safetensors file: to `<path>.tmp`, synced, then renamed,
    /// so that the file is either complete or absent.
    pub fn write(&self, path: &Path, metadata: HashMap<String, String>) -> Result<(), DatasetError> {
        let n = self.len();
        let io = |source| DatasetError::Io { path: path.into(), source };
        let f64s = [
            ("theta", bytes_f64(&self.theta), vec![n, self.n_theta]),
            ("w", bytes_f64(&self.w), vec![n, self.n_w]),
            ("lambda", bytes_f64(&self.lambda), vec![n, self.n_g]),
            ("nu", bytes_f64(&self.nu), vec![n, self.n_w]),
            ("cost", bytes_f64(&self.cost), vec![n]),
            ("solve_time_s", bytes_f64(&self.solve_time_s), vec![n]),
        ];
        let index = bytes_i64(self.index.iter().map(|&i| i as i64));
        let iterations = bytes_i64(self.iterations.iter().map(|&i| i as i64));
        let status: Vec<u8> = self.status.iter().flat_map(|x| x.to_le_bytes()).collect();
        let mut views = Vec::new();
        let bad = |e: safetensors::SafeTensorError| DatasetError::Corrupt { path: path.into(), message: e.to_string() };
        for (name, data, shape) in &f64s {
            views.push((name.to_string(), TensorView::new(Dtype::F64, shape.clone(), data).map_err(bad)?));
        }
        views.push(("index".into(), TensorView::new(Dtype::I64, vec![n], &index).map_err(bad)?));
        views.push(("iterations".into(), TensorView::new(Dtype::I64, vec![n], &iterations).map_err(bad)?));
        views.push(("status".into(), TensorView::new(Dtype::I32, vec![n], &status).map_err(bad)?));
        let bytes = safetensors::tensor::serialize(views, Some(metadata)).map_err(bad)?;
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = std::path::PathBuf::from(tmp);
        let mut file = std::fs::File::create(&tmp).map_err(io)?;
        file.write_all(&bytes).map_err(io)?;
        file.sync_all().map_err(io)?;
        drop(file);
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Whether every parameter vector is finite, and so is the optimum and cost of every
    /// solved record (unsolved records hold NaN optima by design).
    pub fn check_finite(&self) -> Result<(), String> {
        for k in 0..self.len() {
            if self.theta_of(k).iter().any(|x| !x.is_finite()) {
                return Err(format!("record {k} (sample {}): theta is not finite", self.index[k]));
            }
            if !crate::SolveStatus::code_is_success(self.status[k]) {
                continue;
            }
            let optimum = [("w", self.w_of(k)), ("lambda", self.lambda_of(k)), ("nu", self.nu_of(k))];
            for (what, v) in optimum {
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(format!("record {k} (sample {}): solved, but its {what} is not finite", self.index[k]));
                }
            }
            if !self.cost[k].is_finite() {
                return Err(format!("record {k} (sample {}): solved, but its cost is not finite", self.index[k]));
            }
        }
        Ok(())
    }

    /// Reads a chunk file written by [`write`](Records::write), checking every tensor's
    /// dtype and shape against the expected lengths and its numbers with
    /// [`check_finite`](Records::check_finite).
    pub fn read(
        path: &Path,
        n_theta: usize,
        n_w: usize,
        n_g: usize,
    ) -> Result<(Self, HashMap<String, String>), DatasetError> {
        let corrupt = |message: String| DatasetError::Corrupt { path: path.into(), message };
        let bytes = std::fs::read(path).map_err(|source| DatasetError::Io { path: path.into(), source })?;
        let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| corrupt(e.to_string()))?;
        let metadata = header.metadata().clone().unwrap_or_default();
        let st = SafeTensors::deserialize(&bytes).map_err(|e| corrupt(e.to_string()))?;
        let n = st.tensor("index").map_err(|e| corrupt(e.to_string()))?.shape().first().copied().unwrap_or(0);
        let get = |name: &str, dtype: Dtype, shape: &[usize]| -> Result<Vec<u8>, DatasetError> {
            let t = st.tensor(name).map_err(|e| corrupt(format!("tensor `{name}`: {e}")))?;
            if t.dtype() != dtype || t.shape() != shape {
                return Err(corrupt(format!(
                    "tensor `{name}` is {:?} {:?}, expected {dtype:?} {shape:?}",
                    t.dtype(),
                    t.shape()
                )));
            }
            Ok(t.data().to_vec())
        };
        let f64s =
            |b: Vec<u8>| b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect::<Vec<_>>();
        let i64s =
            |b: Vec<u8>| b.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect::<Vec<_>>();
        let records = Records {
            n_theta,
            n_w,
            n_g,
            index: i64s(get("index", Dtype::I64, &[n])?).into_iter().map(|i| i as u64).collect(),
            theta: f64s(get("theta", Dtype::F64, &[n, n_theta])?),
            w: f64s(get("w", Dtype::F64, &[n, n_w])?),
            lambda: f64s(get("lambda", Dtype::F64, &[n, n_g])?),
            nu: f64s(get("nu", Dtype::F64, &[n, n_w])?),
            cost: f64s(get("cost", Dtype::F64, &[n])?),
            iterations: i64s(get("iterations", Dtype::I64, &[n])?).into_iter().map(|i| i as u64).collect(),
            solve_time_s: f64s(get("solve_time_s", Dtype::F64, &[n])?),
            status: get("status", Dtype::I32, &[n])?
                .chunks_exact(4)
                .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
                .collect(),
        };
        records.check_finite().map_err(corrupt)?;
        Ok((records, metadata))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunk_round_trip_keeps_nan_for_unsolved() {
        let dir = std::env::temp_dir().join(format!("toast-records-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut r = Records::new(2, 3, 1);
        r.push(Record {
            index: 4,
            theta: &[1.0, 2.0],
            optimum: Some((&[1.0, 2.0, 3.0], &[0.5], &[0.0, -1.0, 1.0])),
            cost: 7.0,
            iterations: 12,
            solve_time_s: 0.01,
            status: 0,
        });
        r.push(Record {
            index: 9,
            theta: &[3.0, 4.0],
            optimum: None,
            cost: 1.0,
            iterations: 3000,
            solve_time_s: 2.0,
            status: -1,
        });
        let path = dir.join("c.safetensors");
        r.write(&path, HashMap::from([("k".to_string(), "v".to_string())])).unwrap();
        let (back, meta) = Records::read(&path, 2, 3, 1).unwrap();
        assert_eq!(meta["k"], "v");
        assert_eq!(back.index, vec![4, 9]);
        assert_eq!(back.w_of(0), &[1.0, 2.0, 3.0]);
        assert!(back.w_of(1).iter().all(|x| x.is_nan()));
        assert_eq!(back.status, vec![0, -1]);
        assert!(matches!(Records::read(&path, 2, 4, 1), Err(DatasetError::Corrupt { .. })));
        std::fs::write(&path, b"garbage").unwrap();
        assert!(matches!(Records::read(&path, 2, 3, 1), Err(DatasetError::Corrupt { .. })));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
