//! The second FFI boundary: the table of C functions through which IPOPT's
//! `linear_solver faer` (scripts/ipopt/IpToastSolverInterface.cpp, compiled into the
//! IPOPT build) reaches [`toast_kkt::KktSolver`]. Registered once per process, before
//! the first IPOPT application is created ([`register`]).
//!
//! Invariants:
//! 1. A handle is a `Box<KktSolver>` made by `create` and freed once by `destroy`; IPOPT's
//!    interface object owns it and calls every other function with it on the thread that
//!    runs its solve, one call at a time, so the `&mut KktSolver` built from it is the
//!    only live reference.
//! 2. Array arguments have the lengths the header documents: `rows` and `cols`
//!    nonzeros (`analyze`), `values` the nonzeros of the analyzed structure (`factor`),
//!    `rhs` nrhs x dim (`solve`). Each function checks pointers and lengths against the
//!    solver's own sizes before building a slice, and fails on a mismatch.
//! 3. No panic unwinds into C++: each function runs inside `catch_unwind` and reports
//!    a panic as failure.

use std::cell::Cell;
use std::ffi::{c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use toast_kkt::{FactorError, KktSettings, KktSolver, Triplets};

/// `ToastLinearSolverVTable` of IpToastSolverInterface.hpp, field for field.
#[repr(C)]
struct VTable {
    create: unsafe extern "C" fn() -> *mut c_void,
    destroy: unsafe extern "C" fn(*mut c_void),
    analyze: unsafe extern "C" fn(*mut c_void, c_int, c_int, *const c_int, *const c_int) -> c_int,
    factor: unsafe extern "C" fn(*mut c_void, *const f64, c_int, *mut c_int) -> c_int,
    solve: unsafe extern "C" fn(*mut c_void, c_int, *mut f64) -> c_int,
    increase_quality: unsafe extern "C" fn(*mut c_void) -> c_int,
}

#[cfg(ipopt_toast_shim)]
unsafe extern "C" {
    fn toast_ipopt_set_linear_solver(table: *const VTable);
}

static TABLE: VTable = VTable { create, destroy, analyze, factor, solve, increase_quality };

thread_local! {
    /// The settings of the solvers IPOPT creates on this thread: `create` takes no
    /// arguments, and IPOPT creates its linear solvers inside a solve, on the solving
    /// thread ([`with_settings`]).
    static SETTINGS: Cell<KktSettings> = Cell::new(KktSettings::default());
}

/// Runs `f` (an IPOPT solve) with `settings` for the KKT solvers it creates. Solvers
/// made by an earlier solve keep theirs: a [`crate::Solver`] passes the same each time.
pub(crate) fn with_settings<R>(settings: KktSettings, f: impl FnOnce() -> R) -> R {
    let before = SETTINGS.replace(settings);
    let result = f();
    SETTINGS.set(before);
    result
}

/// Whether this build's IPOPT has the hook (`linear_solver faer` exists).
pub(crate) const AVAILABLE: bool = cfg!(ipopt_toast_shim);

/// Registers the table with IPOPT, once per process.
pub(crate) fn register() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        #[cfg(ipopt_toast_shim)]
        // SAFETY: `TABLE` is a static with the C layout of the header's table, its
        // functions have the header's signatures; IPOPT copies it.
        unsafe {
            toast_ipopt_set_linear_solver(&TABLE)
        };
        let _ = &TABLE;
    });
}

/// Runs `f` on the solver behind `handle`; `fail` when the handle is null or `f` panics.
///
/// # Safety
/// `handle` is null or a live handle from [`create`] (invariant 1).
unsafe fn with_solver(handle: *mut c_void, fail: c_int, f: impl FnOnce(&mut KktSolver) -> c_int) -> c_int {
    if handle.is_null() {
        return fail;
    }
    // SAFETY: invariant 1: a live `Box<KktSolver>` with no other reference.
    let solver = unsafe { &mut *(handle as *mut KktSolver) };
    catch_unwind(AssertUnwindSafe(|| f(solver))).unwrap_or(fail)
}

/// `len` elements at `ptr` (an empty slice for `len` 0), `None` for a null pointer.
///
/// # Safety
/// A non-null `ptr` points to `len` initialized elements that outlive the call.
unsafe fn slice<'a, T>(ptr: *const T, len: usize) -> Option<&'a [T]> {
    if len == 0 {
        return Some(&[]);
    }
    // SAFETY: per the contract.
    (!ptr.is_null()).then(|| unsafe { std::slice::from_raw_parts(ptr, len) })
}

unsafe extern "C" fn create() -> *mut c_void {
    catch_unwind(|| Box::into_raw(Box::new(KktSolver::new(SETTINGS.get()))) as *mut c_void)
        .unwrap_or(std::ptr::null_mut())
}

unsafe extern "C" fn destroy(handle: *mut c_void) {
    if !handle.is_null() {
        // SAFETY: invariant 1: made by `create`, freed once, here.
        drop(unsafe { Box::from_raw(handle as *mut KktSolver) });
    }
}

unsafe extern "C" fn analyze(
    handle: *mut c_void,
    dim: c_int,
    nonzeros: c_int,
    rows: *const c_int,
    cols: *const c_int,
) -> c_int {
    let (Ok(dim), Ok(nonzeros)) = (usize::try_from(dim), usize::try_from(nonzeros)) else {
        return 2;
    };
    // SAFETY: invariant 2 gives the lengths; the handle per invariant 1.
    unsafe {
        let (Some(rows), Some(cols)) = (slice(rows, nonzeros), slice(cols, nonzeros)) else {
            return 2;
        };
        // IPOPT's triplets are 1-based (TripletHelper's Fortran convention).
        let structure = Triplets { dim, rows, cols, base: 1 };
        with_solver(handle, 2, |s| c_int::from(s.analyze(structure).is_err()) * 2)
    }
}

unsafe extern "C" fn factor(handle: *mut c_void, values: *const f64, expected_neg: c_int, neg: *mut c_int) -> c_int {
    if neg.is_null() {
        return 2;
    }
    // SAFETY: the handle per invariant 1; `values` has the analyzed nonzeros
    // (invariant 2), checked against the solver's count; `neg` is a valid out-pointer.
    unsafe {
        with_solver(handle, 2, |s| {
            let Some(values) = slice(values, s.nonzeros()) else { return 2 };
            match s.factor(values, usize::try_from(expected_neg).unwrap_or(0)) {
                Ok(inertia) => {
                    *neg = c_int::try_from(inertia.negative).unwrap_or(c_int::MAX);
                    0
                }
                Err(FactorError::Singular { .. }) => 1,
                Err(_) => 2,
            }
        })
    }
}

unsafe extern "C" fn solve(handle: *mut c_void, nrhs: c_int, rhs: *mut f64) -> c_int {
    let Ok(nrhs) = usize::try_from(nrhs) else { return 2 };
    // SAFETY: the handle per invariant 1; `rhs` holds nrhs x dim writable values
    // (invariant 2) with dim the solver's own.
    unsafe {
        with_solver(handle, 2, |s| {
            let len = nrhs * s.dim();
            if len == 0 {
                return 0;
            }
            if rhs.is_null() {
                return 2;
            }
            let rhs = std::slice::from_raw_parts_mut(rhs, len);
            match s.solve(rhs) {
                Ok(()) => 0,
                Err(FactorError::Inaccurate { .. }) => 1,
                Err(_) => 2,
            }
        })
    }
}

unsafe extern "C" fn increase_quality(handle: *mut c_void) -> c_int {
    // SAFETY: the handle per invariant 1.
    unsafe { with_solver(handle, 0, |s| c_int::from(s.increase_quality())) }
}
