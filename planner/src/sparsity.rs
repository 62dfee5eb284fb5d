//! Sparsity of the derivatives, detected once from the stage functions themselves.
//!
//! The NLP is a sum of *units*: one per cost term and one per constraint block and node.
//! A unit reads only its stage window (at most `2 nx + nu` variables), so its Jacobian
//! and Hessian are small dense blocks; their nonzeros are found by evaluating the unit
//! with dual numbers at a few random points (an exact zero at all of them is a
//! structural zero: the functions are smooth and branch-free, see [`crate::Ocp`]).
//! Each Jacobian column is also classified: *varying* if some second derivative in that
//! column is nonzero, *constant* otherwise. Constant entries depend on `theta` only and
//! are computed once per `theta`; a Jacobian evaluation then differentiates along the
//! few varying columns only (three of fourteen for a rover dynamics stage). Second
//! derivatives are classified the same way: an entry whose value is the same at every
//! detection point (a quadratic cost, an obstacle's squared distance) is computed once per
//! `theta` and only weighted by the multipliers at each evaluation.

use crate::Scalar;
use crate::sampling::Sampler;
use num_dual::{Dual64, HyperDual64};
use std::collections::BTreeMap;
use std::ops::Range;

/// Largest stage window a unit may read.
pub(crate) const MAX_WINDOW: usize = 32;
/// Largest number of rows a unit may have.
pub(crate) const MAX_ROWS: usize = 32;
/// Random points at which structure is detected.
const DETECTION_POINTS: usize = 3;

/// What a unit evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Func {
    /// The stage cost of node `t` (one row, summed into the objective).
    Cost,
    /// Rows of constraint block `b` (an index into the NLP's block table) at node `t`.
    Block(usize),
}

/// One cost term or one constraint block at one node.
#[derive(Debug, Clone)]
pub(crate) struct Unit {
    pub func: Func,
    pub t: usize,
    /// Its window of `w`.
    pub window: Range<usize>,
    pub rows: usize,
    /// First row in `g` (0 for cost units).
    pub row_offset: usize,
    /// Columns differentiated at every evaluation (into [`Sparsity::columns`]).
    pub varying: Range<usize>,
    /// Columns whose entries depend on `theta` only (into [`Sparsity::columns`]).
    pub constant: Range<usize>,
    /// Lower-triangle second-derivative entries that vary with `w` (into
    /// [`Sparsity::hess_entries`]).
    pub hess: Range<usize>,
    /// Second-derivative entries that depend on `theta` only (into
    /// [`Sparsity::hess_entries`]); their per-row values live at `coef .. coef + rows`
    /// of the NLP's coefficient cache.
    pub hess_const: Range<usize>,
}

impl Unit {
    pub fn new(func: Func, t: usize, window: Range<usize>, rows: usize, row_offset: usize) -> Self {
        Self { func, t, window, rows, row_offset, varying: 0..0, constant: 0..0, hess: 0..0, hess_const: 0..0 }
    }
}

/// One local column of a unit's Jacobian and the entries it fills.
#[derive(Debug, Clone)]
pub(crate) struct Column {
    pub col: usize,
    pub entries: Range<usize>,
}

/// A Jacobian entry: local row, and its slot in the global value array (the Jacobian's
/// nonzero index for constraints, the variable index for the cost gradient).
#[derive(Debug, Clone, Copy)]
pub(crate) struct JacEntry {
    pub row: usize,
    pub nz: usize,
}

/// A second-derivative entry of a unit (local `a >= b`) and its global Hessian slot.
#[derive(Debug, Clone, Copy)]
pub(crate) struct HessEntry {
    pub a: usize,
    pub b: usize,
    pub nz: usize,
    /// For a constant entry: where its per-row values start in the coefficient cache.
    pub coef: usize,
}

/// Evaluates a unit on its window, for any number type.
pub(crate) trait UnitEval {
    fn eval<D: Scalar>(&self, unit: &Unit, window: &[D], out: &mut [D]);
}

/// The derivative structure of a whole NLP.
#[derive(Debug, Clone)]
pub(crate) struct Sparsity {
    pub cost_units: Vec<Unit>,
    pub constraint_units: Vec<Unit>,
    pub columns: Vec<Column>,
    pub jac_entries: Vec<JacEntry>,
    pub hess_entries: Vec<HessEntry>,
    pub jac_rows: Vec<usize>,
    pub jac_cols: Vec<usize>,
    pub hess_rows: Vec<usize>,
    pub hess_cols: Vec<usize>,
    /// Length of the coefficient cache of the constant second derivatives.
    pub n_hess_coef: usize,
}

/// Which local entries of one unit are structurally nonzero.
struct LocalPattern {
    width: usize,
    /// `jac[r * width + c]`.
    jac: Vec<bool>,
    /// `varying[r * width + c]`: entry `(r, c)` changes with the variables.
    varying: Vec<bool>,
    /// `hess[a * width + b]`, `a >= b`, union over the rows.
    hess: Vec<bool>,
    /// `hess_const[a * width + b]`: the same value at every point, for every row.
    hess_const: Vec<bool>,
}

fn is_nonzero(x: f64) -> bool {
    x != 0.0 // NaN counts as nonzero: when in doubt, keep the entry.
}

fn detect_local<E: UnitEval>(eval: &E, unit: &Unit, stream: u64) -> LocalPattern {
    let width = unit.window.len();
    let rows = unit.rows;
    let mut pattern = LocalPattern {
        width,
        jac: vec![false; rows * width],
        varying: vec![false; rows * width],
        hess: vec![false; width * width],
        hess_const: vec![true; width * width],
    };
    // Second derivatives at the first point, to compare the others with.
    let mut first = vec![0.0; rows * width * width];
    let mut rng = Sampler::for_sample(0x5EED_5BA5, stream);
    let mut point = [0.0; MAX_WINDOW];
    let mut dual = [Dual64::from(0.0); MAX_WINDOW];
    let mut dual_out = [Dual64::from(0.0); MAX_ROWS];
    let mut hyper = [HyperDual64::from(0.0); MAX_WINDOW];
    let mut hyper_out = [HyperDual64::from(0.0); MAX_ROWS];
    for point_index in 0..DETECTION_POINTS {
        // Magnitudes in [0.2, 1) of either sign: away from the zeros and poles of the
        // usual elementary functions, so that an exact zero is a structural one.
        for x in point.iter_mut().take(width) {
            let magnitude = rng.uniform(0.2, 1.0);
            *x = if rng.uniform(0.0, 1.0) < 0.5 { -magnitude } else { magnitude };
        }
        for c in 0..width {
            for (d, &x) in dual.iter_mut().zip(&point[..width]) {
                *d = Dual64::from(x);
            }
            dual[c].eps = 1.0;
            eval.eval(unit, &dual[..width], &mut dual_out[..rows]);
            for (r, out) in dual_out[..rows].iter().enumerate() {
                if is_nonzero(out.eps) {
                    pattern.jac[r * width + c] = true;
                }
            }
        }
        for a in 0..width {
            for b in 0..=a {
                for (h, &x) in hyper.iter_mut().zip(&point[..width]) {
                    *h = HyperDual64::from(x);
                }
                hyper[a].eps1 = 1.0;
                hyper[b].eps2 = 1.0;
                eval.eval(unit, &hyper[..width], &mut hyper_out[..rows]);
                for (r, out) in hyper_out[..rows].iter().enumerate() {
                    let v = out.eps1eps2;
                    if is_nonzero(v) {
                        pattern.hess[a * width + b] = true;
                        pattern.varying[r * width + a] = true;
                        pattern.varying[r * width + b] = true;
                    }
                    let k = r * width * width + a * width + b;
                    if point_index == 0 {
                        first[k] = v;
                    }
                    if !v.is_finite() || v != first[k] {
                        pattern.hess_const[a * width + b] = false;
                    }
                }
            }
        }
    }
    pattern
}

impl Sparsity {
    /// Detects the structure of every unit and lays out the global Jacobian (rows in
    /// unit order, row-major inside a unit) and the global lower-triangle Hessian
    /// (sorted by row, then column; entries shared by overlapping units are summed).
    pub fn detect<E: UnitEval>(eval: &E, cost_units: Vec<Unit>, constraint_units: Vec<Unit>) -> Self {
        let mut s = Sparsity {
            cost_units,
            constraint_units,
            columns: Vec::new(),
            jac_entries: Vec::new(),
            hess_entries: Vec::new(),
            jac_rows: Vec::new(),
            jac_cols: Vec::new(),
            hess_rows: Vec::new(),
            hess_cols: Vec::new(),
            n_hess_coef: 0,
        };
        let mut hess_keys: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        let mut stream = 0u64;
        for is_cost in [true, false] {
            let units = if is_cost { &mut s.cost_units } else { &mut s.constraint_units };
            for unit in units.iter_mut() {
                stream += 1;
                let p = detect_local(eval, unit, stream);
                let start = unit.window.start;
                // Jacobian slots: constraint entries get the next nonzero index, cost
                // entries the variable index of the gradient.
                let mut slot = vec![usize::MAX; unit.rows * p.width];
                for r in 0..unit.rows {
                    for c in 0..p.width {
                        if p.jac[r * p.width + c] {
                            slot[r * p.width + c] = if is_cost {
                                start + c
                            } else {
                                s.jac_rows.push(unit.row_offset + r);
                                s.jac_cols.push(start + c);
                                s.jac_rows.len() - 1
                            };
                        }
                    }
                }
                for varying in [true, false] {
                    let first = s.columns.len();
                    for c in 0..p.width {
                        let begin = s.jac_entries.len();
                        for r in 0..unit.rows {
                            let k = r * p.width + c;
                            if p.jac[k] && p.varying[k] == varying {
                                s.jac_entries.push(JacEntry { row: r, nz: slot[k] });
                            }
                        }
                        if s.jac_entries.len() > begin {
                            s.columns.push(Column { col: c, entries: begin..s.jac_entries.len() });
                        }
                    }
                    let range = first..s.columns.len();
                    if varying {
                        unit.varying = range;
                    } else {
                        unit.constant = range;
                    }
                }
                for constant in [false, true] {
                    let first = s.hess_entries.len();
                    for a in 0..p.width {
                        for b in 0..=a {
                            let k = a * p.width + b;
                            if p.hess[k] && p.hess_const[k] == constant {
                                hess_keys.insert((start + a, start + b), 0);
                                let coef = if constant { s.n_hess_coef } else { usize::MAX };
                                s.n_hess_coef += if constant { unit.rows } else { 0 };
                                // Global slot filled in below, once all keys are known.
                                s.hess_entries.push(HessEntry { a, b, nz: usize::MAX, coef });
                            }
                        }
                    }
                    let range = first..s.hess_entries.len();
                    if constant {
                        unit.hess_const = range;
                    } else {
                        unit.hess = range;
                    }
                }
            }
        }
        for (k, (key, nz)) in hess_keys.iter_mut().enumerate() {
            *nz = k;
            s.hess_rows.push(key.0);
            s.hess_cols.push(key.1);
        }
        for is_cost in [true, false] {
            let units = if is_cost { &s.cost_units } else { &s.constraint_units };
            for unit in units {
                for e in &mut s.hess_entries[unit.hess.start..unit.hess_const.end] {
                    e.nz = hess_keys[&(unit.window.start + e.a, unit.window.start + e.b)];
                }
            }
        }
        s
    }
}
