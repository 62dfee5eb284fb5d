//! Instance and solution files (`SPEC.md` section 5): the interface between this
//! implementation and any other.

use crate::ProblemSettings;
use serde::{Deserialize, Serialize, de::DeserializeOwned};
use std::path::{Path, PathBuf};

/// One problem instance: `{"problem": "rover", "theta": [...], "r_dist": 0.075}`: the
/// problem's name, its parameters, and its settings ([`ProblemSettings`]) as numbers
/// beside them (absent ones take their defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InstanceFile {
    /// The problem's name (`"rover"`, `"pdg"`, ...).
    pub problem: String,
    /// The parameters.
    pub theta: Vec<f64>,
    /// The problem's settings, by name.
    #[serde(flatten)]
    pub settings: ProblemSettings,
}

/// A primal-dual point and how it was obtained; also the format of warm starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolutionFile {
    /// IPOPT's status name (`"Solve_Succeeded"`, ...) or `"Predicted"`.
    pub status: String,
    /// Objective at `w`.
    pub cost: f64,
    /// IPOPT iterations.
    pub iterations: u64,
    /// Wall time inside IPOPT, s.
    pub solve_time_s: f64,
    /// Primal point in the stacking of SPEC section 1.
    pub w: Vec<f64>,
    /// Constraint multipliers in the row order of SPEC section 4.
    pub lambda: Vec<f64>,
    /// Net bound multipliers `mult_x_U - mult_x_L`.
    pub nu: Vec<f64>,
}

/// A file that cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not JSON of the expected shape.
    #[error("{}: not a valid {what} file: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// `"instance"` or `"solution"`.
        what: &'static str,
        /// The parser's message (with line and column).
        message: String,
    },
    /// The file holds `NaN`, `Infinity` or `null` where a number belongs.
    #[error("{}: the {what} file holds a non-finite number (`{token}`); every number must be finite", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// `"instance"` or `"solution"`.
        what: &'static str,
        /// The offending token.
        token: &'static str,
    },
    /// The file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

fn read<T: DeserializeOwned>(path: &Path, what: &'static str) -> Result<T, FileError> {
    let text = std::fs::read_to_string(path).map_err(|source| FileError::Read { path: path.into(), source })?;
    serde_json::from_str(&text).map_err(|e| {
        // JSON has no NaN or infinity; writers that emit them anyway (Python's json,
        // serde_json's `null` for NaN) deserve a clearer message than a type error.
        let token = ["NaN", "-Infinity", "Infinity", "null"].into_iter().find(|t| text.contains(t));
        match token {
            Some(token) if !e.is_syntax() || token != "null" => FileError::NonFinite { path: path.into(), what, token },
            _ => FileError::Parse { path: path.into(), what, message: e.to_string() },
        }
    })
}

/// Reads an instance file.
pub fn read_instance(path: &Path) -> Result<InstanceFile, FileError> {
    read(path, "instance")
}

/// Reads a solution (or warm-start) file.
pub fn read_solution(path: &Path) -> Result<SolutionFile, FileError> {
    read(path, "solution")
}

/// Writes `value` as JSON, atomically: to a temporary file beside `path`, then renamed,
/// so a reader never sees half a file.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), FileError> {
    let err = |source| FileError::Write { path: path.into(), source };
    let mut text = serde_json::to_string(value).map_err(|e| err(std::io::Error::other(e)))?;
    text.push('\n');
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, text).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_tokens_are_named() {
        let dir = std::env::temp_dir().join(format!("toast-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("nan.json");
        std::fs::write(&path, r#"{"problem": "pdg", "theta": [1, NaN, 3]}"#).unwrap();
        let err = read_instance(&path).unwrap_err();
        assert!(matches!(err, FileError::NonFinite { token: "NaN", .. }), "{err}");
        std::fs::write(&path, r#"{"problem": "pdg", "theta": [1, null, 3]}"#).unwrap();
        assert!(matches!(read_instance(&path).unwrap_err(), FileError::NonFinite { token: "null", .. }));
        std::fs::write(&path, r#"{"problem": "pdg", "theta": [1, 2"#).unwrap();
        assert!(matches!(read_instance(&path).unwrap_err(), FileError::Parse { .. }));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn round_trip() {
        let dir = std::env::temp_dir().join(format!("toast-files-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("i.json");
        let settings = ProblemSettings::parse(&["r_dist=0.075"]).unwrap();
        let inst = InstanceFile { problem: "rover".into(), theta: vec![0.1, -2.5e-17, 1.0 / 3.0], settings };
        write_json(&path, &inst).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            format!("{}\n", r#"{"problem":"rover","theta":[0.1,-2.5e-17,0.3333333333333333],"r_dist":0.075}"#)
        );
        assert_eq!(read_instance(&path).unwrap(), inst);
        // A setting that is no number is refused.
        std::fs::write(&path, r#"{"problem": "rover", "theta": [1], "r_dist": "big"}"#).unwrap();
        assert!(matches!(read_instance(&path).unwrap_err(), FileError::Parse { .. }));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
