//! The FFI boundary: a thin, safe wrapper over the C API of `ipopt-sys`. All the unsafe
//! code of toast-rt lives in this file.
//!
//! Invariants the safe surface relies on:
//! 1. `IpoptApp::ptr` comes from a successful `cnlp_create_problem`, is owned by exactly
//!    one `IpoptApp`, and is freed once, in `Drop`.
//! 2. During `cnlp_solve`, IPOPT's `user_data` is a pointer to a `Session` on the stack of
//!    [`IpoptApp::solve`], which outlives the call. IPOPT calls back synchronously on the
//!    calling thread, so the `&mut Session` each trampoline builds from it is the only
//!    live reference.
//! 3. IPOPT's array arguments have the lengths it passes (`n`, `m`, `nele_jac`,
//!    `nele_hess`). Trampolines check them against the sizes the callbacks reported
//!    before building slices, and refuse (return false) on any mismatch or null pointer.
//! 4. No panic unwinds into C++: every trampoline runs its callback inside
//!    `catch_unwind`; a panic makes the callback report failure, IPOPT stops, and the
//!    solve reports it.
//! 5. At most one IPOPT call that can reach MUMPS (a solve with `linear_solver mumps`, a
//!    free) runs at a time in the process: Debian's sequential MUMPS keeps global state,
//!    and two solves on two threads corrupt it (seen here: "PB allocation in
//!    DMUMPS_LOAD_INIT", then SIGSEGV). Those calls hold [`MUMPS_LOCK`]. Solves with
//!    `linear_solver faer` do not reach MUMPS and run on several threads at once, one
//!    application per thread (a portfolio's lanes): IPOPT's algorithm objects belong to
//!    their application, toast-kkt's solvers to theirs, and reference BLAS/LAPACK keep no
//!    state (tests/threads.rs checks the answers against one thread's, bit for bit).

use ipopt_sys as sys;
use std::ffi::{CString, c_void};
use std::marker::PhantomData;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Mutex, MutexGuard};

/// Serializes the IPOPT calls that reach MUMPS (invariant 5).
static MUMPS_LOCK: Mutex<()> = Mutex::new(());

fn mumps_lock() -> MutexGuard<'static, ()> {
    // A panic cannot happen while the lock is held (invariant 4), but if it ever did the
    // guarded state is MUMPS's, not the mutex's: carry on.
    MUMPS_LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Sizes of the NLP as IPOPT sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Sizes {
    pub n: usize,
    pub m: usize,
    pub nnz_jac: usize,
    pub nnz_hess: usize,
}

/// What IPOPT asks of an NLP. Safe Rust on both sides of the boundary.
pub(crate) trait Callbacks {
    fn sizes(&self) -> Sizes;
    fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64], g_l: &mut [f64], g_u: &mut [f64]);
    /// Fills the starting point; `z` and `lambda` are asked for in warm-start mode only.
    fn starting_point(&self, x: Option<&mut [f64]>, z: Option<(&mut [f64], &mut [f64])>, lambda: Option<&mut [f64]>);
    fn objective(&mut self, x: &[f64]) -> Option<f64>;
    fn objective_gradient(&mut self, x: &[f64], grad: &mut [f64]) -> bool;
    fn constraints(&mut self, x: &[f64], g: &mut [f64]) -> bool;
    fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]);
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) -> bool;
    fn hessian_structure(&self, rows: &mut [i32], cols: &mut [i32]);
    fn hessian_values(&mut self, x: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]) -> bool;
    /// Called once per iteration (IPOPT's intermediate callback); false stops the solve.
    fn iteration(&mut self, progress: Progress) -> bool;
}

/// What IPOPT reports at the end of an iteration, from its intermediate callback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Progress {
    /// IPOPT's iteration counter.
    pub iteration: usize,
    /// The iteration is one of the restoration phase (IPOPT's `RestorationPhaseMode`),
    /// whose iterates minimize the constraint violation, not the objective.
    pub restoration: bool,
    /// The objective at the current iterate, in the problem's units (IPOPT's
    /// `unscaled_curr_f`).
    pub objective: f64,
}

/// What one `cnlp_solve` returned.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RawOutcome {
    /// IPOPT's `ApplicationReturnStatus` code.
    pub status: i32,
    /// A callback panicked (a bug); IPOPT was told the evaluation failed.
    pub panicked: bool,
    /// The final point was copied into the output slices.
    pub copied: bool,
    /// The KKT solver's work in this solve (zero with MUMPS).
    pub kkt: toast_kkt::Counters,
}

/// Output buffers of a solve, with the lengths of [`Sizes`].
pub(crate) struct Outputs<'a> {
    pub x: &'a mut [f64],
    pub mult_g: &'a mut [f64],
    pub mult_x_l: &'a mut [f64],
    pub mult_x_u: &'a mut [f64],
}

/// An IPOPT application with its options, for NLPs of type `C`.
pub(crate) struct IpoptApp<C> {
    ptr: sys::CNLP_ProblemPtr,
    /// IPOPT has queried the sizes at least once, so its solution buffers have them.
    sized: bool,
    _callbacks: PhantomData<fn(&mut C)>,
}

// SAFETY: the application is owned by one `IpoptApp` (invariant 1) and only used through
// `&mut self`, so moving it to another thread moves its sole owner; IPOPT keeps no
// thread-local state between calls, and MUMPS's global state is guarded by the lock of
// invariant 5. It is not `Sync`.
unsafe impl<C> Send for IpoptApp<C> {}

impl<C> Drop for IpoptApp<C> {
    fn drop(&mut self) {
        let _mumps = mumps_lock();
        // SAFETY: `ptr` is valid and freed only here (invariant 1), under the MUMPS lock
        // (invariant 5).
        unsafe { sys::cnlp_free_problem(self.ptr) }
    }
}

/// The state trampolines reach through `user_data` (invariant 2).
struct Session<'a, C> {
    callbacks: &'a mut C,
    sizes: Sizes,
    panicked: bool,
    /// IPOPT asked for the sizes, and so sized its solution buffers from them.
    queried: bool,
}

/// Runs `f` on the session behind `user_data`, catching panics (invariant 4).
///
/// # Safety
/// `user_data` must be the `Session<C>` pointer given to `cnlp_solve` by
/// [`IpoptApp::solve`], during that call.
unsafe fn with_session<C>(user_data: *mut c_void, f: impl FnOnce(&mut Session<'_, C>) -> bool) -> sys::CNLP_Bool {
    if user_data.is_null() {
        return 0;
    }
    // SAFETY: per this function's contract and invariant 2, `user_data` points to a live
    // `Session<C>` with no other reference to it.
    let session = unsafe { &mut *(user_data as *mut Session<'_, C>) };
    if session.panicked {
        return 0;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *session))) {
        Ok(ok) => sys::CNLP_Bool::from(ok),
        Err(_) => {
            session.panicked = true;
            0
        }
    }
}

/// A slice of `len` elements at `ptr`, or `None` for a null pointer or a length that is
/// not the `expected` one (invariant 3).
///
/// # Safety
/// A non-null `ptr` must point to `len` initialized elements valid for the duration of
/// the callback, not aliased by another live slice.
unsafe fn slice<'a, T>(ptr: *const T, len: i32, expected: usize) -> Option<&'a [T]> {
    if ptr.is_null() || usize::try_from(len).ok()? != expected {
        return None;
    }
    // SAFETY: non-null, and IPOPT owns `len` = `expected` elements there (contract).
    Some(unsafe { std::slice::from_raw_parts(ptr, expected) })
}

/// Mutable twin of [`slice`].
///
/// # Safety
/// As for [`slice`], and the memory must be writable.
unsafe fn slice_mut<'a, T>(ptr: *mut T, len: i32, expected: usize) -> Option<&'a mut [T]> {
    if ptr.is_null() || usize::try_from(len).ok()? != expected {
        return None;
    }
    // SAFETY: non-null, writable, `expected` elements owned by IPOPT for this callback.
    Some(unsafe { std::slice::from_raw_parts_mut(ptr, expected) })
}

/// The structure call of the Jacobian or the Hessian: fills the two index arrays.
///
/// # Safety
/// As for [`slice_mut`], for both arrays, which must not overlap.
unsafe fn structure(
    rows: *mut sys::CNLP_Index,
    cols: *mut sys::CNLP_Index,
    nele: sys::CNLP_Index,
    nnz: usize,
    fill: impl FnOnce(&mut [i32], &mut [i32]),
) -> bool {
    // SAFETY: per this function's contract.
    match unsafe { (slice_mut(rows, nele, nnz), slice_mut(cols, nele, nnz)) } {
        (Some(r), Some(c)) => {
            fill(r, c);
            true
        }
        _ => false,
    }
}

unsafe extern "C" fn sizes_cb<C: Callbacks>(
    n: *mut sys::CNLP_Index,
    m: *mut sys::CNLP_Index,
    nnz_jac: *mut sys::CNLP_Index,
    nnz_hess: *mut sys::CNLP_Index,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let body = |s: &mut Session<'_, C>| {
        s.queried = true;
        let z = s.sizes;
        let (Ok(zn), Ok(zm), Ok(zj), Ok(zh)) =
            (i32::try_from(z.n), i32::try_from(z.m), i32::try_from(z.nnz_jac), i32::try_from(z.nnz_hess))
        else {
            return false;
        };
        if n.is_null() || m.is_null() || nnz_jac.is_null() || nnz_hess.is_null() {
            return false;
        }
        // SAFETY: four non-null out-pointers to IPOPT's `Index` variables.
        unsafe {
            *n = zn;
            *m = zm;
            *nnz_jac = zj;
            *nnz_hess = zh;
        }
        true
    };
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

unsafe extern "C" fn bounds_cb<C: Callbacks>(
    n: sys::CNLP_Index,
    x_l: *mut sys::CNLP_Number,
    x_u: *mut sys::CNLP_Number,
    m: sys::CNLP_Index,
    g_l: *mut sys::CNLP_Number,
    g_u: *mut sys::CNLP_Number,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let body = |s: &mut Session<'_, C>| {
        let z = s.sizes;
        // SAFETY: four distinct IPOPT arrays of the lengths it names (invariant 3).
        let arrays =
            unsafe { (slice_mut(x_l, n, z.n), slice_mut(x_u, n, z.n), slice_mut(g_l, m, z.m), slice_mut(g_u, m, z.m)) };
        match arrays {
            (Some(xl), Some(xu), Some(gl), Some(gu)) => {
                s.callbacks.bounds(xl, xu, gl, gu);
                true
            }
            _ => false,
        }
    };
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

#[allow(clippy::too_many_arguments)] // IPOPT's signature
unsafe extern "C" fn init_cb<C: Callbacks>(
    n: sys::CNLP_Index,
    init_x: sys::CNLP_Bool,
    x: *mut sys::CNLP_Number,
    init_z: sys::CNLP_Bool,
    z_l: *mut sys::CNLP_Number,
    z_u: *mut sys::CNLP_Number,
    m: sys::CNLP_Index,
    init_lambda: sys::CNLP_Bool,
    lambda: *mut sys::CNLP_Number,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let body = |s: &mut Session<'_, C>| {
        let z = s.sizes;
        // SAFETY: for each part IPOPT asks for, a distinct array of the length it names
        // (invariant 3).
        let (x, bounds, lambda) = unsafe {
            (
                (init_x != 0).then(|| slice_mut(x, n, z.n)),
                (init_z != 0).then(|| (slice_mut(z_l, n, z.n), slice_mut(z_u, n, z.n))),
                (init_lambda != 0).then(|| slice_mut(lambda, m, z.m)),
            )
        };
        let x = match x {
            Some(None) => return false,
            other => other.flatten(),
        };
        let bounds = match bounds {
            Some((Some(l), Some(u))) => Some((l, u)),
            Some(_) => return false,
            None => None,
        };
        let lambda = match lambda {
            Some(None) => return false,
            other => other.flatten(),
        };
        s.callbacks.starting_point(x, bounds, lambda);
        true
    };
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

unsafe extern "C" fn eval_f_cb<C: Callbacks>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    obj: *mut sys::CNLP_Number,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let body = |s: &mut Session<'_, C>| {
        // SAFETY: IPOPT's `n` numbers at `x` (invariant 3).
        let Some(x) = (unsafe { slice(x, n, s.sizes.n) }) else { return false };
        match s.callbacks.objective(x) {
            Some(f) if !obj.is_null() => {
                // SAFETY: a non-null out-pointer to IPOPT's `Number`.
                unsafe { *obj = f };
                true
            }
            _ => false,
        }
    };
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

unsafe extern "C" fn eval_grad_f_cb<C: Callbacks>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    grad: *mut sys::CNLP_Number,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let body = |s: &mut Session<'_, C>| {
        // SAFETY: two distinct IPOPT arrays of `n` numbers (invariant 3).
        match unsafe { (slice(x, n, s.sizes.n), slice_mut(grad, n, s.sizes.n)) } {
            (Some(x), Some(grad)) => s.callbacks.objective_gradient(x, grad),
            _ => false,
        }
    };
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

unsafe extern "C" fn eval_g_cb<C: Callbacks>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    m: sys::CNLP_Index,
    g: *mut sys::CNLP_Number,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let body = |s: &mut Session<'_, C>| {
        // SAFETY: IPOPT's `n` numbers at `x` and `m` at `g` (invariant 3).
        match unsafe { (slice(x, n, s.sizes.n), slice_mut(g, m, s.sizes.m)) } {
            (Some(x), Some(g)) => s.callbacks.constraints(x, g),
            _ => false,
        }
    };
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

#[allow(clippy::too_many_arguments)] // IPOPT's signature
unsafe extern "C" fn eval_jac_g_cb<C: Callbacks>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    _m: sys::CNLP_Index,
    nele: sys::CNLP_Index,
    rows: *mut sys::CNLP_Index,
    cols: *mut sys::CNLP_Index,
    values: *mut sys::CNLP_Number,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let body = |s: &mut Session<'_, C>| {
        let nnz = s.sizes.nnz_jac;
        if values.is_null() {
            // SAFETY: the structure call: two distinct index arrays of `nele` (invariant 3).
            unsafe { structure(rows, cols, nele, nnz, |r, c| s.callbacks.jacobian_structure(r, c)) }
        } else {
            // SAFETY: the value call: `n` numbers at `x`, `nele` values (invariant 3).
            match unsafe { (slice(x, n, s.sizes.n), slice_mut(values, nele, nnz)) } {
                (Some(x), Some(v)) => s.callbacks.jacobian_values(x, v),
                _ => false,
            }
        }
    };
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

#[allow(clippy::too_many_arguments)] // IPOPT's signature
unsafe extern "C" fn eval_h_cb<C: Callbacks>(
    n: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _new_x: sys::CNLP_Bool,
    sigma: sys::CNLP_Number,
    m: sys::CNLP_Index,
    lambda: *const sys::CNLP_Number,
    _new_lambda: sys::CNLP_Bool,
    nele: sys::CNLP_Index,
    rows: *mut sys::CNLP_Index,
    cols: *mut sys::CNLP_Index,
    values: *mut sys::CNLP_Number,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let body = |s: &mut Session<'_, C>| {
        let nnz = s.sizes.nnz_hess;
        if values.is_null() {
            // SAFETY: the structure call: two distinct index arrays of `nele` (invariant 3).
            unsafe { structure(rows, cols, nele, nnz, |r, c| s.callbacks.hessian_structure(r, c)) }
        } else {
            // SAFETY: the value call: `n` numbers at `x`, `m` multipliers, `nele` values
            // (invariant 3).
            match unsafe { (slice(x, n, s.sizes.n), slice(lambda, m, s.sizes.m), slice_mut(values, nele, nnz)) } {
                (Some(x), Some(l), Some(v)) => s.callbacks.hessian_values(x, sigma, l, v),
                _ => false,
            }
        }
    };
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

#[allow(clippy::too_many_arguments)] // IPOPT's signature
unsafe extern "C" fn intermediate_cb<C: Callbacks>(
    mode: sys::CNLP_AlgorithmMode,
    iteration: sys::CNLP_Index,
    obj: sys::CNLP_Number,
    _inf_pr: sys::CNLP_Number,
    _inf_du: sys::CNLP_Number,
    _mu: sys::CNLP_Number,
    _d_norm: sys::CNLP_Number,
    _regularization: sys::CNLP_Number,
    _alpha_du: sys::CNLP_Number,
    _alpha_pr: sys::CNLP_Number,
    _ls_trials: sys::CNLP_Index,
    user_data: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    let progress = Progress {
        iteration: usize::try_from(iteration).unwrap_or(0),
        restoration: mode != sys::CNLP_AlgorithmMode_CNLP_REGULAR_MODE,
        objective: obj,
    };
    let body = |s: &mut Session<'_, C>| s.callbacks.iteration(progress);
    // SAFETY: IPOPT passes our session (invariant 2).
    unsafe { with_session::<C>(user_data, body) }
}

/// IPOPT refused to create an application.
#[derive(Debug, thiserror::Error)]
#[error("IPOPT could not create its application (status {0})")]
pub(crate) struct CreateError(u32);

impl<C: Callbacks> IpoptApp<C> {
    /// A new IPOPT application whose callbacks are those of `C`.
    pub fn new() -> Result<Self, CreateError> {
        crate::kkt_ffi::register();
        let mut ptr: sys::CNLP_ProblemPtr = std::ptr::null_mut();
        // SAFETY: `ptr` is a valid out-pointer; every callback is a trampoline of this
        // file with IPOPT's exact signature; no scaling callback.
        let status = unsafe {
            sys::cnlp_create_problem(
                &mut ptr,
                0, // C-style (0-based) indices
                Some(sizes_cb::<C>),
                Some(init_cb::<C>),
                Some(bounds_cb::<C>),
                Some(eval_f_cb::<C>),
                Some(eval_g_cb::<C>),
                Some(eval_grad_f_cb::<C>),
                Some(eval_jac_g_cb::<C>),
                Some(eval_h_cb::<C>),
                None,
            )
        };
        if status != sys::CNLP_CreateProblemStatus_CNLP_SUCCESS || ptr.is_null() {
            return Err(CreateError(status));
        }
        // SAFETY: `ptr` was just created; the trampoline matches IPOPT's signature.
        unsafe { sys::cnlp_set_intermediate_callback(ptr, Some(intermediate_cb::<C>)) };
        Ok(Self { ptr, sized: false, _callbacks: PhantomData })
    }

    /// Sets a string option; false if IPOPT rejects it.
    pub fn set_str(&mut self, name: &str, value: &str) -> bool {
        let (Ok(name), Ok(value)) = (CString::new(name), CString::new(value)) else { return false };
        // SAFETY: valid application (invariant 1); NUL-terminated strings IPOPT copies.
        unsafe { sys::cnlp_add_str_option(self.ptr, name.as_ptr(), value.as_ptr()) != 0 }
    }

    /// Sets a numeric option; false if IPOPT rejects it.
    pub fn set_num(&mut self, name: &str, value: f64) -> bool {
        let Ok(name) = CString::new(name) else { return false };
        // SAFETY: valid application (invariant 1); a NUL-terminated string IPOPT copies.
        unsafe { sys::cnlp_add_num_option(self.ptr, name.as_ptr(), value) != 0 }
    }

    /// Sets an integer option; false if IPOPT rejects it.
    pub fn set_int(&mut self, name: &str, value: i32) -> bool {
        let Ok(name) = CString::new(name) else { return false };
        // SAFETY: valid application (invariant 1); a NUL-terminated string IPOPT copies.
        unsafe { sys::cnlp_add_int_option(self.ptr, name.as_ptr(), value) != 0 }
    }

    /// Runs IPOPT on `callbacks` and copies the final point into `out`, whose slices
    /// must have the lengths of `callbacks.sizes()`. The first call optimizes, later
    /// calls re-optimize the same structure (IPOPT keeps its allocations). `exclusive`:
    /// the solve may reach MUMPS, and holds the lock of invariant 5.
    pub fn solve(&mut self, callbacks: &mut C, out: Outputs<'_>, exclusive: bool) -> RawOutcome {
        let sizes = callbacks.sizes();
        assert!(
            out.x.len() == sizes.n
                && out.mult_x_l.len() == sizes.n
                && out.mult_x_u.len() == sizes.n
                && out.mult_g.len() == sizes.m,
            "output buffers do not match the NLP sizes"
        );
        let mut session = Session { callbacks, sizes, panicked: false, queried: false };
        let user_data = &mut session as *mut Session<'_, C> as *mut c_void;
        let mumps = exclusive.then(mumps_lock);
        // Under the lock no other solve of the process runs meanwhile, so the difference
        // is this solve's own KKT work; solves on several threads count each other's.
        let kkt_before = toast_kkt::Counters::now();
        // SAFETY: valid application (invariant 1); `user_data` points to `session`, which
        // lives until after the call and is not otherwise touched during it (invariant 2);
        // the MUMPS lock is held where the solve can reach MUMPS (invariant 5).
        let result = unsafe { sys::cnlp_solve(self.ptr, user_data) };
        let kkt = toast_kkt::Counters::now().since(&kkt_before);
        drop(mumps);
        // IPOPT resizes its solution buffers to our sizes whenever it queries them (in
        // this solve or an earlier one); before that they may be empty.
        self.sized |= session.queried;
        let data = result.data;
        let copied = self.sized
            && !data.x.is_null()
            && !data.mult_g.is_null()
            && !data.mult_x_L.is_null()
            && !data.mult_x_U.is_null();
        if copied {
            // SAFETY: IPOPT's solution buffers hold `n` (x, bound multipliers) and `m`
            // (constraint multipliers) numbers, sized from our sizes callback; they stay
            // valid until the next solve or the free, and do not overlap our buffers.
            unsafe {
                out.x.copy_from_slice(std::slice::from_raw_parts(data.x, sizes.n));
                out.mult_x_l.copy_from_slice(std::slice::from_raw_parts(data.mult_x_L, sizes.n));
                out.mult_x_u.copy_from_slice(std::slice::from_raw_parts(data.mult_x_U, sizes.n));
                if sizes.m > 0 {
                    out.mult_g.copy_from_slice(std::slice::from_raw_parts(data.mult_g, sizes.m));
                }
            }
        }
        RawOutcome { status: result.status, panicked: session.panicked, copied, kkt }
    }
}
