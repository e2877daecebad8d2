//! A supervisor whose death leaves nothing: `aods run` passes `--supervisor-pid` to its
//! services, which leave their run loop once it is no longer their parent (`bus::supervision`),
//! drop their ports and node, and the last one out retires the domain. And one domain, one
//! run: a second `aods run` on a live domain is refused.

use aods_system_tests::{
    AodsRun, assert_domain_clean, processes_mentioning, serial, unique_domain,
};
use std::time::{Duration, Instant};

/// Start-up of the five services on a loaded 2-core machine: generous.
const START_TIMEOUT: Duration = Duration::from_secs(60);
/// The bound: every service of the run gone within 1 s of the supervisor's SIGKILL
/// (each notices within one 20 ms sweep of its run loop; measured: see the eprintln).
const ORPHAN_BOUND: Duration = Duration::from_secs(1);

/// The services of a run: the processes whose command line names its domain and its
/// supervisor's pid.
fn services_of(domain: &str, supervisor: u32) -> Vec<u32> {
    let named = processes_mentioning(&format!("--domain\0{domain}\0"));
    let supervised = processes_mentioning(&format!("--supervisor-pid\0{supervisor}"));
    named
        .into_iter()
        .filter(|p| supervised.contains(p))
        .collect()
}

#[test]
fn a_sigkilled_supervisor_leaves_no_process_and_no_file() {
    let _serial = serial();
    let domain = unique_domain("orphans");
    // Long enough that the run is mid-flight when killed.
    let mut run = AodsRun::start(&["--domain", &domain, "--duration-orbits", "15"]);
    run.wait_for_line("aods run: domain", START_TIMEOUT)
        .expect("the run started");
    run.wait_for_line("%", START_TIMEOUT)
        .expect("the run made progress");
    let supervisor = run.pid();
    let services = services_of(&domain, supervisor);
    assert_eq!(services.len(), 5, "five services running: {services:?}");

    bus::process::send_kill(supervisor).expect("SIGKILL the supervisor");
    let killed = Instant::now();
    while !services_of(&domain, supervisor).is_empty() && killed.elapsed() < 5 * ORPHAN_BOUND {
        std::thread::sleep(Duration::from_millis(10));
    }
    let gone_after = killed.elapsed();
    eprintln!(
        "services gone {} ms after the supervisor's SIGKILL",
        gone_after.as_millis()
    );
    let orphans = services_of(&domain, supervisor);
    assert!(orphans.is_empty(), "orphans left: {orphans:?}");
    assert!(
        gone_after < ORPHAN_BOUND,
        "services took {gone_after:?} to leave"
    );
    // The last service out retired the domain; give its clean-up the same bound.
    let clean_by = Instant::now() + ORPHAN_BOUND;
    while bus::Domain::new(&domain)
        .and_then(|d| d.leftover_files())
        .is_ok_and(|files| !files.is_empty())
        && Instant::now() < clean_by
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_domain_clean(&domain);
}

#[test]
fn a_second_run_on_a_live_domain_is_refused() {
    let _serial = serial();
    let domain = unique_domain("twice");
    let mut first = AodsRun::start(&["--domain", &domain, "--duration-orbits", "15"]);
    first
        .wait_for_line("aods run: domain", START_TIMEOUT)
        .expect("the first run started");
    first
        .wait_for_line("%", START_TIMEOUT)
        .expect("the first run made progress");
    let second = AodsRun::start(&["--domain", &domain, "--duration-orbits", "1"]);
    let (status, stdout, lines) = second.finish(START_TIMEOUT);
    assert_eq!(status.code(), Some(1), "refused: {lines:?}");
    assert!(stdout.is_empty(), "nothing on stdout: {stdout}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains("in use by") && l.contains(&domain)),
        "the refusal names the domain: {lines:?}"
    );
    // The first run is not disturbed: it is still there, then stopped cleanly.
    assert_eq!(services_of(&domain, first.pid()).len(), 5);
    first.terminate(START_TIMEOUT);
    assert_domain_clean(&domain);
}
