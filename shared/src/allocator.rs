//! mimalloc keeps the pages it frees (`purge_delay` -1), in the processes that link it
//! (the solver and the predictor: this crate's `mimalloc` feature).
//!
//! By default mimalloc returns freed pages to the kernel a second after they empty. IPOPT
//! allocates and frees its vectors in every iteration, so a solver's resident memory then
//! follows the size of its last solves, and pages that a long solve leaves partly used
//! stay resident: over a closed loop it climbs in steps of a megabyte or two, and every
//! purge is a system call inside a solve. Kept, the resident memory is the high-water
//! mark of the first solves and stays there (docs/faults.md), at no cost of time.
//!
//! The only `unsafe` here: two calls of mimalloc's option functions, which take and
//! return plain integers and may be called at any time from any thread (mimalloc's
//! `mimalloc.h`). The option's index is that of the mimalloc bundled by
//! libmimalloc-sys 0.1.49 (`mi_option_purge_delay` = 15 in v2 and v3), checked at run
//! time by its default (v3 1000 ms, v2 10 ms) before it is set.

use std::ffi::{c_int, c_long};

// Links mimalloc (and its `override` of malloc) into whatever links this crate, so that
// the two symbols below resolve in the library's own tests too.
extern crate mimalloc;

/// `mi_option_purge_delay` in mimalloc's `mi_option_t` (v2 and v3).
const PURGE_DELAY: c_int = 15;
/// Its default, ms: mimalloc v3's (`src/options.c`) and v2's.
const PURGE_DELAY_DEFAULTS: [c_long; 2] = [1000, 10];

unsafe extern "C" {
    fn mi_option_get(option: c_int) -> c_long;
    fn mi_option_set(option: c_int, value: c_long);
}

/// What [`keep_freed_pages`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PagesKept {
    /// Freed pages are kept from now on.
    Kept,
    /// `MIMALLOC_PURGE_DELAY` is set: the user's choice stands.
    UserSetting,
    /// The option did not read as the expected default: another mimalloc, left alone.
    UnknownOption(c_long),
}

/// Makes mimalloc keep the pages it frees, unless `MIMALLOC_PURGE_DELAY` says otherwise.
pub fn keep_freed_pages() -> PagesKept {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_some() {
        return PagesKept::UserSetting;
    }
    // SAFETY: mimalloc's option getter takes an option index and returns its value; an
    // index it does not know reads as 0 (mimalloc.h, `mi_option_get`).
    let now = unsafe { mi_option_get(PURGE_DELAY) };
    if !PURGE_DELAY_DEFAULTS.contains(&now) {
        return PagesKept::UnknownOption(now);
    }
    // SAFETY: as above; setting an option is a store of an integer, thread-safe.
    unsafe { mi_option_set(PURGE_DELAY, -1) };
    PagesKept::Kept
}

/// Turns transparent huge pages off for this process (`prctl(PR_SET_THP_DISABLE)`), unless
/// `MIMALLOC_ALLOW_THP` says otherwise; returns whether it did.
///
/// mimalloc asks the kernel for huge pages on its arenas (`madvise(MADV_HUGEPAGE)`,
/// honoured where THP is `always` or `madvise`, as on Debian's default). The heap then
/// becomes resident 2 MB at a time: a solve that reaches one byte past the high-water
/// mark makes the kernel zero a whole 2 MB page inside that solve, and the resident
/// memory steps by 2,048 kB (the soak's steps; docs/faults.md). With 4 kB pages it grows
/// by what is touched. Real-time practice turns THP off for the same reason (the
/// zeroing and khugepaged's compaction are latency). Memory made huge before the call
/// stays so.
pub fn no_transparent_huge_pages() -> Result<bool, String> {
    if std::env::var_os("MIMALLOC_ALLOW_THP").is_some() {
        return Ok(false);
    }
    rustix::thread::disable_transparent_huge_pages(true)
        .map(|()| true)
        .map_err(|e| format!("cannot turn transparent huge pages off: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_purge_delay_is_found_and_set() {
        // The test binary links mimalloc too (`extern crate` above).
        if std::env::var_os("MIMALLOC_PURGE_DELAY").is_some() {
            return;
        }
        assert_eq!(keep_freed_pages(), PagesKept::Kept);
        // SAFETY: as in keep_freed_pages.
        assert_eq!(unsafe { mi_option_get(PURGE_DELAY) }, -1);
        // Once set, it reads -1: a second call leaves it alone.
        assert_eq!(keep_freed_pages(), PagesKept::UnknownOption(-1));
    }

    #[test]
    fn transparent_huge_pages_are_turned_off() {
        if std::env::var_os("MIMALLOC_ALLOW_THP").is_some() {
            return;
        }
        assert_eq!(no_transparent_huge_pages(), Ok(true));
        assert_eq!(rustix::thread::transparent_huge_pages_are_disabled(), Ok(true));
    }
}
