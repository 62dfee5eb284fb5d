//! `toast-lab check` as a user runs it on a new problem: a line per check, PASS on the
//! rover, exit 1 when a check fails, 2 on bad input.

mod common;

use common::{ok, run};

#[test]
fn the_rover_passes_every_check_and_a_failed_check_exits_1() {
    let out = run(&["check", "--problem", "rover", "--count", "4"]);
    ok(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    for name in toast_lab::check::CHECKS {
        assert!(
            stdout.lines().any(|l| l.starts_with("PASS") && l.split_whitespace().nth(1) == Some(name)),
            "{name}: {stdout}"
        );
    }
    assert!(stdout.contains("rover: nx 6, nu 2, N 61"), "{stdout}");
    assert!(stdout.ends_with("check: 5 of 5 checks passed\n"), "{stdout}");

    // No warm start from the optimum may take an iteration: the rover's take 0-1.
    let out = run(&["check", "--problem", "rover", "--count", "4", "--max-warm-iterations", "0"]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stdout));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.lines().any(|l| l.starts_with("FAIL warm ")), "{stdout}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.trim(), "toast-lab: error: 1 of 5 checks failed: warm", "{stderr}");
}

#[test]
fn bad_input_exits_2_in_one_line() {
    for args in [
        &["check", "--problem", "boat"][..],
        &["check", "--problem", "rover", "--set", "r_dist=-1"],
        &["check", "--problem", "rover", "--set", "nothing=1"],
        &["check", "--problem", "rover", "--min-cold-success", "2"],
    ] {
        let out = run(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: {stderr}");
    }
}
