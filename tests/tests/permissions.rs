//! Shared-memory permissions: while a run is live, every file of its domain (the segments in
//! `/dev/shm` and iceoryx2's files under its root directory) is owner-only. iceoryx2 0.10
//! creates the domain's node counter (`*.global_mgmt`) world-writable; `bus::Bus::open` takes
//! that access away (`Domain::restrict_global_mgmt`).

use aods_system_tests::{AodsRun, assert_domain_clean, serial, unique_domain};
use std::os::unix::fs::PermissionsExt;
use std::time::Duration;

#[test]
fn every_file_of_a_live_domain_is_owner_only() {
    let _serial = serial();
    let domain = unique_domain("perm");
    let mut run = AodsRun::start(&["--domain", &domain, "--duration-orbits", "15"]);
    run.wait_for_line("%", Duration::from_secs(60))
        .expect("the run made progress");
    let files = bus::Domain::new(&domain)
        .expect("domain")
        .leftover_files()
        .expect("the domain's files");
    let mut open: Vec<String> = Vec::new();
    let mut global_mgmt = 0;
    for path in &files {
        let Ok(meta) = std::fs::symlink_metadata(path) else {
            continue; // removed meanwhile
        };
        global_mgmt += usize::from(path.to_string_lossy().ends_with(".global_mgmt"));
        let mode = meta.permissions().mode() & 0o777;
        if mode & 0o077 != 0 {
            open.push(format!("{mode:o} {}", path.display()));
        }
    }
    eprintln!("{} files of the live domain checked", files.len());
    assert!(
        files.len() > 100,
        "the run's files were found: {}",
        files.len()
    );
    assert_eq!(global_mgmt, 1, "the node counter is among them");
    assert!(open.is_empty(), "files accessible to others: {open:#?}");
    run.terminate(Duration::from_secs(60));
    assert_domain_clean(&domain);
}
