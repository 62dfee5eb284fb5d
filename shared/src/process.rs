//! What every process does alike about its own lifetime: stop with its launcher, and keep
//! others out of a directory it writes.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// Asks the kernel to send this process SIGTERM when the thread that started it exits (a
/// launch script killed with `kill -9` leaves no process behind: each stops as on any
/// SIGTERM, its histograms written). Fails if the parent is already gone.
pub fn exit_with_parent() -> Result<(), String> {
    let parent = rustix::process::getppid();
    rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::TERM))
        .map_err(|e| format!("cannot ask to stop with the launcher: {e}"))?;
    // The parent may have died before the request: then it was adopted already.
    if rustix::process::getppid() != parent || parent.is_none_or(|p| p.is_init()) {
        return Err("the launcher is gone".into());
    }
    Ok(())
}

/// Takes this process's standard output for the caller alone: returns a new descriptor
/// of it and points descriptor 1 at standard error. What C libraries print to their
/// stdout (IPOPT's log at `print_level` 3 and above) then goes to stderr, and the
/// returned file carries only what the caller writes: a dataset worker's protocol,
/// which IPOPT's log had broken (`toast-solver dataset --print-level 5`, found by
/// `faults.sh inputs`).
pub fn take_stdout() -> std::io::Result<std::fs::File> {
    std::io::Write::flush(&mut std::io::stdout())?;
    let own = rustix::io::dup(rustix::stdio::stdout())?;
    rustix::stdio::dup2_stdout(rustix::stdio::stderr())?;
    Ok(std::fs::File::from(own))
}

/// This process's resident memory (the `resident` field of `/proc/self/statm`, as
/// VmRSS counts it), kB; `None` where the kernel does not say (not Linux).
pub fn resident_kb() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages.saturating_mul(rustix::param::page_size() as u64) / 1024)
}

/// An exclusive lock on a directory (a `.lock` file in it, holding the holder's pid),
/// released when dropped or when the process dies.
#[derive(Debug)]
pub struct DirLock {
    _file: File,
    path: PathBuf,
}

impl DirLock {
    /// Locks `dir` (created if missing), or says which process holds it.
    pub fn acquire(dir: &Path) -> Result<Self, String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let path = dir.join(".lock");
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        if rustix::fs::flock(&file, rustix::fs::FlockOperation::NonBlockingLockExclusive).is_err() {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            let holder = holder.trim();
            let who = if holder.is_empty() { "another process".to_string() } else { format!("process {holder}") };
            return Err(format!("{} is in use by {who}: wait for it, or choose another directory", dir.display()));
        }
        let _ = file.set_len(0);
        let _ = file.rewind();
        let _ = writeln!(file, "{}", std::process::id());
        Ok(Self { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resident_memory_is_read_and_grows_with_touched_pages() {
        let before = resident_kb().expect("Linux reports it");
        assert!(before > 0);
        let block = vec![1u8; 64 << 20];
        std::hint::black_box(&block);
        let after = resident_kb().unwrap();
        assert!(after >= before + 32 * 1024, "{before} -> {after} kB with 64 MB touched");
        drop(block);
    }

    #[test]
    fn a_directory_is_locked_once_and_freed_when_dropped() {
        let dir = std::env::temp_dir().join(format!("toast-lock-{}", std::process::id()));
        let a = DirLock::acquire(&dir).unwrap();
        // flock locks are per open file description: a second acquire conflicts.
        let e = DirLock::acquire(&dir).unwrap_err();
        assert!(e.contains("is in use by process"), "{e}");
        drop(a);
        assert!(DirLock::acquire(&dir).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
