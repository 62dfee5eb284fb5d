//! How every toast-rt binary fails: one line on stderr and an exit status that tells bad
//! input (2) from anything else (1), so scripts can tell a user's mistake from a bug. An
//! output the system refuses (an `--out` under a file or in a folder without write
//! permission, a full disk, `> /dev/full`, a closed pipe) is the user's to fix like a bad
//! input: exit 2 ([`Failure::output`]); what a command prints goes through [`out`]
//! (the [`outln!`](crate::outln) and [`out!`](crate::out) macros), never `println!`,
//! which panics on such a stdout.

use std::fmt::Display;
use std::io::Write;
use std::process::ExitCode;

/// Why a command failed, and its exit status.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// 2 for bad input, 1 otherwise.
    pub code: u8,
    /// What went wrong (printed on one line).
    pub message: String,
}

impl Failure {
    /// Bad input (a flag, a file, a message): exit 2.
    pub fn input(message: impl Display) -> Self {
        Self { code: 2, message: message.to_string() }
    }

    /// Anything else: exit 1.
    pub fn internal(message: impl Display) -> Self {
        Self { code: 1, message: message.to_string() }
    }

    /// An output the system refused (a file or folder that cannot be created or written,
    /// a full disk, a closed or full stdout): exit 2, as for a bad input, since the user
    /// fixes it (another path, space). `message` names the output and the system's reason.
    pub fn output(message: impl Display) -> Self {
        Self { code: 2, message: message.to_string() }
    }
}

/// Whether the system refused a path or an output for a reason its user fixes: the path
/// is missing or not a folder where one is needed (or one where a file is), not
/// permitted, on a read-only or full file system, over a quota or a size limit, a name
/// the system refuses, already taken, or a pipe closed at its other end. What a command
/// hits of these on a file it reads or writes is exit 2; other I/O errors are the
/// system's (exit 1).
pub fn refused(e: &std::io::Error) -> bool {
    use std::io::ErrorKind::*;
    matches!(
        e.kind(),
        NotFound
            | PermissionDenied
            | NotADirectory
            | IsADirectory
            | ReadOnlyFilesystem
            | StorageFull
            | QuotaExceeded
            | FileTooLarge
            | InvalidFilename
            | AlreadyExists
            | BrokenPipe
            | WriteZero
    )
}

/// Writes `args` to stdout and flushes it; an error (`> /dev/full`, a closed pipe) is a
/// [`Failure::output`] instead of `println!`'s panic.
pub fn out(args: std::fmt::Arguments<'_>) -> Outcome {
    let mut stdout = std::io::stdout().lock();
    stdout.write_fmt(args).and_then(|()| stdout.flush()).map_err(|e| Failure::output(format!("stdout: {e}")))
}

/// `print!` that returns an [`Outcome`] ([`out`]): `toast_shared::out!("{x}")?`.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::exit::out(format_args!($($arg)*))
    };
}

/// `println!` that returns an [`Outcome`] ([`out`]): `toast_shared::outln!("{x}")?`.
#[macro_export]
macro_rules! outln {
    () => {
        $crate::exit::out(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::exit::out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// Result of a command.
pub type Outcome = Result<(), Failure>;

/// Ends `program`: success, or its failure as `PROGRAM: error: MESSAGE` on one line (a
/// failure with an empty message, whose command has said why already, prints nothing).
pub fn finish(program: &str, outcome: Outcome) -> ExitCode {
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            if !failure.message.is_empty() {
                eprintln!("{program}: error: {}", failure.message.replace('\n', "; "));
            }
            ExitCode::from(failure.code)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_output_is_exit_2_and_bad_input_too() {
        assert_eq!(Failure::output("x: No space left on device").code, 2);
        assert_eq!(Failure::input("--count 0").code, 2);
        assert_eq!(Failure::internal("a bug").code, 1);
        // A path under a file, a full device: refused; an interrupted call is not.
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, "x").unwrap();
        let under = std::fs::create_dir_all(file.join("out")).unwrap_err();
        assert!(refused(&under), "{under:?}");
        let full = std::fs::write("/dev/full", "x").unwrap_err();
        assert!(refused(&full), "{full:?}");
        assert!(!refused(&std::io::Error::from(std::io::ErrorKind::Interrupted)));
    }
}
