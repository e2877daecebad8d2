//! The command lines of `aods sim` and `aods run` from the outside: without `--json` a short
//! human summary on stdout, and a bad flag refused with one line naming it before anything
//! runs.

use std::process::{Command, Output};

fn aods(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aods"))
        .args(args)
        .output()
        .expect("aods runs")
}

/// Lines of the human summary: a handful, not a JSON dump.
const MAX_SUMMARY_LINES: usize = 15;

#[test]
fn sim_without_json_prints_a_short_human_summary() {
    let out = aods(&["sim", "--duration-orbits", "0.05", "--convergence-s", "60"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert!(
        (5..=MAX_SUMMARY_LINES).contains(&lines.len()),
        "{} lines: {stdout}",
        lines.len()
    );
    assert!(lines[0].starts_with("aods sim: scenario "), "{stdout}");
    assert!(!stdout.contains('{'), "JSON on stdout: {stdout}");
    for label in [
        "attitude error",
        "position error",
        "GPS duty",
        "mean NEES attitude",
        "mean NEES orbit",
        "steps",
        "wall time",
    ] {
        assert!(
            lines.iter().any(|l| l.starts_with(label)),
            "no {label:?} line in {stdout}"
        );
    }
    // Statistics after 60 s of a 0.05-orbit run (about 290 s): the attitude line has numbers.
    let attitude = lines
        .iter()
        .find(|l| l.starts_with("attitude error"))
        .expect("attitude line");
    assert!(
        attitude.contains(" deg") && !attitude.contains("rms -"),
        "{attitude}"
    );
}

/// Bad values of the flags `sim` and `run` share (and of `run`'s own) are refused by the
/// parser: exit 1, nothing on stdout, one line on stderr naming the flag. `aods run` refuses
/// before it starts any process.
#[test]
fn bad_run_flags_are_refused_naming_the_flag() {
    let cases: [(&[&str], &str); 8] = [
        (&["sim", "--duration-orbits", "-1"], "--duration-orbits"),
        (&["sim", "--duration-orbits", "0"], "--duration-orbits"),
        (&["sim", "--duration-orbits", "NaN"], "--duration-orbits"),
        (&["sim", "--convergence-s", "-5"], "--convergence-s"),
        (&["sim", "--sensors", "sun,gyro"], "--sensors"),
        (&["run", "--duration-orbits", "-1"], "--duration-orbits"),
        (&["run", "--realtime", "--speed", "0"], "--speed"),
        (&["sim", "--scenario", "no-such-scenario"], "--scenario"),
    ];
    for (args, flag) in cases {
        let out = aods(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            out.stdout.is_empty(),
            "{args:?} printed {}",
            String::from_utf8_lossy(&out.stdout)
        );
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("aods: ") && stderr.contains(flag),
            "{args:?}: {stderr}"
        );
    }
    let refused = aods(&["sim", "--duration-orbits", "-1"]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("must be a positive number"), "{stderr}");
}
