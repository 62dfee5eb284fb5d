//! Command-line pieces every binary shares.

/// The settings of a command's problem: `--set NAME=VALUE`, repeatable (parsed and
/// checked against the problem's declared settings by `toast_planner::ProblemSettings`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SetArgs {
    /// A setting of the problem, NAME=VALUE (repeatable), e.g. --set r_dist=0.1 for the
    /// rover's obstacle clearance radius. `toast-solver problems` lists every problem's
    /// settings and defaults.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
}

/// How a pipeline process waits for its messages (`crate::ipc::Wait`).
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct WaitArgs {
    /// Poll shared memory instead of blocking on events: lowest latency, costs a core.
    #[arg(long, conflicts_with = "spin_us")]
    pub spin: bool,
    /// Poll shared memory for at most US microseconds before blocking on the event: a
    /// message within that time is taken without a wake-up, and no wait burns a core
    /// for longer (0: block at once, the default).
    #[arg(long, value_name = "US", value_parser = parse_spin_us)]
    pub spin_us: Option<f64>,
}

impl WaitArgs {
    /// The waiting these flags ask for.
    pub fn wait(&self) -> crate::ipc::Wait {
        use crate::ipc::Wait;
        match (self.spin, self.spin_us) {
            (true, _) => Wait::Spin,
            (false, Some(us)) if us > 0.0 => Wait::SpinThenBlock(std::time::Duration::from_secs_f64(us * 1e-6)),
            _ => Wait::Block,
        }
    }
}

/// Parses `--spin-us`: finite, in `[0, 1e6]` (a second of polling is a busy loop, not a
/// wait).
fn parse_spin_us(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("{s} is not a number of microseconds"))?;
    if v.is_finite() && (0.0..=1e6).contains(&v) { Ok(v) } else { Err(format!("{s} is not in [0, 1000000]")) }
}

/// The longest duration a flag takes, ms: a day. Longer ones are refused at the command
/// line (a longer deadline is no deadline; `Duration` would overflow at 1e300).
pub const MAX_MS: f64 = 86_400_000.0;

/// Parses a duration flag in milliseconds: a finite number in `[0, MAX_MS]`.
pub fn parse_ms(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number of milliseconds"))?;
    if v.is_finite() && (0.0..=MAX_MS).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{s} ms is not a duration between 0 and {MAX_MS} ms (a day)"))
    }
}

/// Parses a positive duration flag in milliseconds: as [`parse_ms`], above 0.
pub fn parse_positive_ms(s: &str) -> Result<f64, String> {
    match parse_ms(s)? {
        v if v > 0.0 => Ok(v),
        _ => Err(format!("{s} ms: the duration must be above 0")),
    }
}

/// Parses a rate in Hz: finite, at least one cycle a day (1.16e-5 Hz) and at most 1e6 Hz.
pub fn parse_rate(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a rate in Hz"))?;
    if v.is_finite() && (1e3 / MAX_MS..=1e6).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{s} Hz is not a rate between one cycle a day and 1e6 Hz"))
    }
}

/// Parses a fraction-like factor: finite, in `[0, max]`.
pub fn parse_unit(s: &str, max: f64) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() && (0.0..=max).contains(&v) { Ok(v) } else { Err(format!("{s} is not between 0 and {max}")) }
}

/// Parses the command line of `program` like `C::parse()`, but a bad flag or value ends
/// the process as every other bad input does: one line on stderr,
/// `PROGRAM: error: ...` (clap's own message, its usage and hint lines left out), and
/// exit 2. `--help` and `--version` print as usual and exit 0.
pub fn parse_or_exit<C: clap::Parser>(program: &str) -> C {
    match C::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion)
                || e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            {
                // Clap's own `exit` drops a write error: a help that did not reach a
                // refused stdout is exit 2, as every refused output.
                if let Err(err) = e.print() {
                    eprintln!("{program}: error: stdout: {err}");
                    std::process::exit(2);
                }
                std::process::exit(e.exit_code());
            }
            eprintln!("{program}: error: {}", one_line(&e.render().to_string()));
            std::process::exit(2);
        }
    }
}

/// Clap's message on one line: its error text and the names it lists, without the usage
/// line, the hint to try `--help`, or blank lines.
fn one_line(rendered: &str) -> String {
    let kept: Vec<&str> = rendered
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty()
                && !l.starts_with("Usage:")
                && !l.starts_with("For more information")
                && !l.starts_with("tip:")
        })
        .collect();
    let text = kept.join(" ");
    text.strip_prefix("error: ").unwrap_or(&text).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wait_flags_choose_blocking_a_bounded_spin_or_polling() {
        use crate::ipc::Wait;
        use clap::Parser;
        #[derive(clap::Parser, Debug)]
        struct T {
            #[command(flatten)]
            wait: WaitArgs,
        }
        let wait =
            |args: &[&str]| T::try_parse_from(std::iter::once("t").chain(args.iter().copied())).map(|t| t.wait.wait());
        assert_eq!(wait(&[]).unwrap(), Wait::Block);
        assert_eq!(wait(&["--spin-us", "0"]).unwrap(), Wait::Block);
        assert_eq!(wait(&["--spin-us", "50"]).unwrap(), Wait::SpinThenBlock(std::time::Duration::from_micros(50)));
        assert_eq!(wait(&["--spin"]).unwrap(), Wait::Spin);
        for bad in
            [&["--spin", "--spin-us", "5"][..], &["--spin-us", "-1"], &["--spin-us", "nan"], &["--spin-us", "2e6"]]
        {
            assert!(wait(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn clap_errors_become_one_line() {
        #[derive(clap::Parser, Debug)]
        struct T {
            #[arg(long, value_parser = parse_rate)]
            rate: f64,
            #[arg(long)]
            needed: u32,
        }
        use clap::Parser;
        let e = T::try_parse_from(["t", "--rate", "1e300", "--needed", "1"]).unwrap_err();
        let line = one_line(&e.render().to_string());
        assert!(!line.contains('\n') && line.starts_with("invalid value '1e300' for '--rate <RATE>'"), "{line}");
        let e = T::try_parse_from(["t", "--rate", "1"]).unwrap_err();
        let line = one_line(&e.render().to_string());
        assert!(!line.contains('\n') && line.contains("--needed <NEEDED>"), "{line}");
    }
}
