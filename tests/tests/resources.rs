//! Resource faults (issue 13 item 6): what the system does when the machine runs short.

use aods_system_tests::{assert_domain_clean, bin_dir, serial, unique_domain};
use std::process::Command;

/// Runs `script` in a private mount namespace (`unshare -m`, and `-r` to map a user to root
/// when not root), so the file systems it mounts are seen by nothing else; returns the exit
/// code, stdout and stderr.
fn in_private_mounts(script: &str) -> (Option<i32>, String, String) {
    let as_root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| o.stdout.starts_with(b"0\n"));
    let mut unshare = Command::new("unshare");
    if !as_root {
        unshare.arg("-r");
    }
    let out = unshare
        .args(["-m", "sh", "-c", script])
        .output()
        .expect("unshare (util-linux) runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `--out` on a read-only file system: refused before anything starts, naming the directory
/// and the reason.
#[test]
fn out_on_a_read_only_file_system_is_refused_before_anything_starts() {
    let _serial = serial();
    let domain = unique_domain("outro");
    let dir = std::env::temp_dir().join(&domain);
    std::fs::create_dir_all(&dir).expect("mount point");
    let script = format!(
        "mount -t tmpfs -o ro tmpfs {dir} && exec {aods} run --duration-orbits 0.01 --domain \
         {domain} --out {dir}",
        dir = dir.display(),
        aods = bin_dir().join("aods").display()
    );
    let (code, stdout, stderr) = in_private_mounts(&script);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("not writable"), "{stderr}");
    assert!(stderr.contains("Read-only file system"), "{stderr}");
    assert!(
        !stderr.contains(" started "),
        "a service was started: {stderr}"
    );
    assert!(stdout.is_empty());
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// `--out` on a file system that fills during the run: the run fails naming the file and the
/// reason, its services are stopped and its domain cleaned, and it leaves no result in the
/// directory (no `timeseries.csv`, no `summary.json`, no partial file).
#[test]
fn out_on_a_full_file_system_fails_the_run_and_leaves_no_half_written_result() {
    let _serial = serial();
    let domain = unique_domain("outfull");
    let dir = std::env::temp_dir().join(&domain);
    std::fs::create_dir_all(&dir).expect("mount point");
    // 16 KiB: the header and about a dozen rows of the time series (1.1 kB each).
    let script = format!(
        "mount -t tmpfs -o size=16k tmpfs {dir} && {aods} run --duration-orbits 0.05 --domain \
         {domain} --out {dir}; code=$?; echo \"left: [$(ls -A {dir})]\" >&2; exit $code",
        dir = dir.display(),
        aods = bin_dir().join("aods").display()
    );
    let (code, _stdout, stderr) = in_private_mounts(&script);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("timeseries.csv.partial") && stderr.contains("No space left on device"),
        "{stderr}"
    );
    assert!(stderr.contains("left: []"), "files left in --out: {stderr}");
    assert_domain_clean(&domain);
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// `/dev/shm` full at start: without a check, iceoryx2's first touch of a segment that the
/// tmpfs cannot back kills the process with SIGBUS ("Bus error", exit 135, seen before the
/// check existed). With it every process refuses to start with a message naming the file
/// system and the figures. The test mounts a 64 KiB tmpfs over `/dev/shm` in a private mount
/// namespace (`unshare -m`, as root; `-r` maps a user to root otherwise), so nothing of the
/// machine's own `/dev/shm` is touched.
#[test]
fn a_full_dev_shm_is_refused_with_a_clear_error_before_anything_starts() {
    let _serial = serial();
    let domain = unique_domain("shmfull");
    let aods = bin_dir().join("aods");
    let script = format!(
        "mount -t tmpfs -o size=64k tmpfs /dev/shm && exec {} run --duration-orbits 0.01 \
         --domain {domain}",
        aods.display()
    );
    let (code, stdout, stderr) = in_private_mounts(&script);
    assert_eq!(code, Some(1), "exit status; stderr: {stderr}");
    assert!(
        stderr.contains("/dev/shm: 65536 bytes free, a service needs 8388608"),
        "{stderr}"
    );
    assert!(
        stdout.is_empty(),
        "no summary from a run that never started"
    );
}
