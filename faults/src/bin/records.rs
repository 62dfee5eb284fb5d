//! `toast-records`: what the fault suite verifies in a run's `records.jsonl`.
//!
//! - `check DIR [--cycles N] [--misses-within A-B] [--misses-at-least K]`: every line
//!   whole (the file ends with a newline, every line parses), the cycles numbered 1, 2,
//!   ... without a gap (so the records hold every finished cycle), and where asked: their
//!   count, that every missed cycle (no trajectory, or one that ran out of time without
//!   a feasible iterate to follow) lies in the cycles A..=B, that at least K cycles
//!   missed, that at most K misses are unexplained (`--unexplained-at-most K`: a miss is
//!   explained when its solve ran out of its time budget, or its trajectory came after
//!   the deadline, counted `late` in the next cycle; an unexplained one got no answer at
//!   all). Prints the counts, and how many cycles a feasible iterate answered.
//! - `same A B`: the two runs' records agree cycle by cycle on what the plant did and
//!   what IPOPT did (status, iterations, warm start and its source, what was applied, the
//!   plan's cost, the plant's distance after the step, events, clamps, faults, the lane);
//!   prints the first differences.
//!
//! Exits 0 when every check holds, 1 otherwise, 2 on bad usage.

use serde_json::Value;
use std::path::Path;

/// The fields two runs of the same scenarios must agree on (timings excluded).
const SAME: [&str; 20] = [
    "phase",
    "scenario",
    "step",
    "seq",
    "answered",
    "status",
    "solved",
    "iterate",
    "iterations",
    "warm",
    "warm_source",
    "predictor",
    "applied",
    "cost",
    "distance",
    "goal_distance",
    "reached",
    "event",
    "clamped",
    "fault",
];

fn read(dir: &Path) -> Result<(Vec<Value>, bool), String> {
    let path = dir.join("records.jsonl");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let whole = text.is_empty() || text.ends_with('\n');
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        out.push(
            serde_json::from_str(line).map_err(|e| format!("{}:{}: not a whole record: {e}", path.display(), i + 1))?,
        );
    }
    Ok((out, whole))
}

/// No answer, or one out of time that the plant did not follow (a feasible iterate at
/// the budget is a new plan: `applied` is `iterate`).
fn missed(r: &Value) -> bool {
    (r["answered"] != Value::Bool(true) || r["timed_out"] == Value::Bool(true)) && r["applied"] != "iterate"
}

fn check(args: &[String]) -> Result<bool, String> {
    let dir = Path::new(args.first().ok_or("check needs DIR")?);
    let (recs, whole) = read(dir)?;
    let mut ok = true;
    let mut say = |good: bool, what: String| {
        println!("    {} {what}", if good { "PASS:" } else { "FAIL:" });
        ok &= good;
    };
    say(whole, format!("{} records, every line whole (the file ends with a newline)", recs.len()));
    let seqs: Vec<u64> = recs.iter().map(|r| r["seq"].as_u64().unwrap_or(0)).collect();
    let gapless = seqs.iter().enumerate().all(|(i, &s)| s == i as u64 + 1);
    say(gapless, "cycles numbered 1.. without a gap: every finished cycle is there".to_string());
    let misses: Vec<u64> = recs.iter().filter(|r| missed(r)).map(|r| r["seq"].as_u64().unwrap_or(0)).collect();
    let fallbacks = recs.iter().filter(|r| r["warm"].as_str().is_some_and(|w| w.starts_with("fallback"))).count();
    let iterates = recs.iter().filter(|r| r["applied"] == "iterate").count();
    let shown: Vec<u64> = misses.iter().copied().take(30).collect();
    println!(
        "    {} missed (no trajectory, or out of time without a feasible iterate): {shown:?}{}; {iterates} answered \
         by a feasible iterate at the budget; {fallbacks} solved from the solver's own cold start",
        misses.len(),
        if misses.len() > shown.len() { " ..." } else { "" }
    );
    let mut it = args[1..].iter();
    while let Some(flag) = it.next() {
        let v = it.next().ok_or(format!("{flag} needs a value"))?;
        match flag.as_str() {
            "--cycles" => {
                let n: usize = v.parse().map_err(|_| format!("--cycles {v}"))?;
                say(recs.len() == n, format!("{} cycles recorded, {n} expected", recs.len()));
            }
            "--misses-within" => {
                let (a, b) = v.split_once('-').ok_or(format!("--misses-within {v}: A-B"))?;
                let (a, b): (u64, u64) = (a.parse().map_err(|_| v.clone())?, b.parse().map_err(|_| v.clone())?);
                let outside: Vec<u64> = misses.iter().copied().filter(|s| *s < a || *s > b).collect();
                say(outside.is_empty(), format!("every miss within cycles {a}-{b} (outside: {outside:?})"));
            }
            "--misses-at-least" => {
                let k: usize = v.parse().map_err(|_| format!("--misses-at-least {v}"))?;
                say(misses.len() >= k, format!("at least {k} missed cycles (the fault did something)"));
            }
            "--unexplained-at-most" => {
                let k: usize = v.parse().map_err(|_| format!("--unexplained-at-most {v}"))?;
                let (mut out, mut late, mut events, mut unexplained) = (0, 0, 0, Vec::new());
                for (i, r) in recs.iter().enumerate().filter(|(_, r)| missed(r)) {
                    let next_late = recs.get(i + 1).and_then(|n| n["late"].as_u64()).unwrap_or(0) > 0;
                    if r["event"].is_string() {
                        events += 1;
                    }
                    if r["timed_out"] == Value::Bool(true) {
                        out += 1;
                    } else if next_late {
                        late += 1;
                    } else {
                        unexplained.push(r["seq"].as_u64().unwrap_or(0));
                    }
                }
                println!(
                    "    misses: {out} solves out of their time budget, {late} answers after the deadline ({events} of the misses at a scenario event), {} unexplained {unexplained:?}",
                    unexplained.len()
                );
                say(unexplained.len() <= k, format!("at most {k} unexplained misses (no answer at all)"));
            }
            "--answered-after" => {
                let a: u64 = v.parse().map_err(|_| format!("--answered-after {v}"))?;
                let after = recs.iter().filter(|r| r["seq"].as_u64().unwrap_or(0) > a).count();
                let answered = recs.iter().filter(|r| r["seq"].as_u64().unwrap_or(0) > a && !missed(r)).count();
                say(
                    after > 0 && answered * 2 > after,
                    format!("{answered} of the {after} cycles after cycle {a} answered: the loop recovered"),
                );
            }
            _ => return Err(format!("unknown option {flag}")),
        }
    }
    Ok(ok)
}

fn same(args: &[String]) -> Result<bool, String> {
    let [a, b] = args else { return Err("same needs two run folders".into()) };
    let (ra, _) = read(Path::new(a))?;
    let (rb, _) = read(Path::new(b))?;
    let mut diffs = Vec::new();
    if ra.len() != rb.len() {
        diffs.push(format!("{} cycles against {}", ra.len(), rb.len()));
    }
    for (x, y) in ra.iter().zip(&rb) {
        for f in SAME {
            let (u, v) = (x.get(f).unwrap_or(&Value::Null), y.get(f).unwrap_or(&Value::Null));
            if u != v {
                diffs.push(format!("cycle {}: {f} {u} against {v}", x["seq"]));
            }
        }
    }
    let iterations = |r: &[Value]| r.iter().map(|x| x["iterations"].as_u64().unwrap_or(0)).sum::<u64>();
    if diffs.is_empty() {
        println!(
            "    PASS: the same {} cycles: iterations ({} in all), statuses, warm starts, plans' costs and the plant's path",
            ra.len(),
            iterations(&ra)
        );
        Ok(true)
    } else {
        println!("    FAIL: {} differences (iterations {} against {}):", diffs.len(), iterations(&ra), iterations(&rb));
        for d in diffs.iter().take(10) {
            println!("          {d}");
        }
        Ok(false)
    }
}

const USAGE: &str = "usage: toast-records check DIR [--cycles N] [--misses-within A-B] [--misses-at-least K] [--unexplained-at-most K] [--answered-after K] | same DIR_A DIR_B";

const HELP: &str = "Check what a pipeline run's records.jsonl says: every cycle recorded, the misses where
and as many as expected (check), or two runs doing the same cycle by cycle (same).
Exits 0 when every check holds, 1 otherwise, 2 on bad usage.";

const EXAMPLE: &str = "Example (as the fault suite runs it):
  toast-records check out/run --cycles 40 --unexplained-at-most 0
  toast-records same out/run-a out/run-b";

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("check") => check(&args[1..]),
        Some("same") => same(&args[1..]),
        Some("-h" | "--help") => {
            use std::io::Write;
            // Not println!: a closed pipe or a full disk is an error, not a panic.
            return match writeln!(std::io::stdout(), "{HELP}\n\n{USAGE}\n\n{EXAMPLE}") {
                Ok(()) => std::process::ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("toast-records: error: stdout: {e}");
                    std::process::ExitCode::from(2)
                }
            };
        }
        _ => Err(format!("{USAGE} (see --help)")),
    };
    match result {
        Ok(true) => std::process::ExitCode::SUCCESS,
        Ok(false) => std::process::ExitCode::from(1),
        Err(e) => {
            eprintln!("toast-records: error: {e}");
            std::process::ExitCode::from(2)
        }
    }
}
