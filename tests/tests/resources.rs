//! Resource faults (issue 13 item 6): what the system does when the machine runs short.

use aods_system_tests::{bin_dir, serial, unique_domain};
use std::process::Command;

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
    let as_root = std::env::var("USER").is_ok_and(|u| u == "root")
        || Command::new("id")
            .arg("-u")
            .output()
            .is_ok_and(|o| o.stdout.starts_with(b"0"));
    let mut unshare = Command::new("unshare");
    if !as_root {
        unshare.arg("-r");
    }
    let out = unshare
        .args(["-m", "sh", "-c", &script])
        .output()
        .expect("unshare (util-linux) runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "exit status; stderr: {stderr}");
    assert!(
        stderr.contains("/dev/shm: 65536 bytes free, a service needs 8388608"),
        "{stderr}"
    );
    assert!(
        out.stdout.is_empty(),
        "no summary from a run that never started"
    );
}
