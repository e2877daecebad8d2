//! A service started by a supervisor (`aods run`) dies with it: the supervisor passes its pid
//! (`--supervisor-pid`), and the run loop ends as soon as the process's parent is no longer
//! that pid (a dead parent's children are re-parented to init or a subreaper), within one
//! [`crate::runloop::SWEEP_PERIOD`]. The service then leaves its loop like on SIGTERM: its
//! ports and node are dropped and iceoryx2 removes their shared memory, so a SIGKILLed
//! supervisor leaves no orphan and no file behind. A service started by systemd has no
//! supervisor pid and is never stopped this way.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use crate::{Bus, Domain};

/// The supervisor's pid, 0 when unsupervised.
static SUPERVISOR_PID: AtomicU32 = AtomicU32::new(0);
/// The domain this process joined, for the clean-up after its supervisor died.
static DOMAIN: OnceLock<Domain> = OnceLock::new();
/// Attempts of the last process out to retire the domain (its peers leave at the same time).
const RETIRE_ATTEMPTS: u32 = 25;
/// Pause between two attempts (25 x 20 ms: every peer notices within one sweep period).
const RETIRE_PAUSE: Duration = Duration::from_millis(20);

/// Watches `pid` as this process's supervisor from now on (`None`: unsupervised), in
/// `domain`.
/// The supervisor itself (its pid is its own) is unsupervised.
pub fn watch(pid: Option<u32>, domain: &Domain) {
    let pid = pid.filter(|&p| p != std::process::id());
    SUPERVISOR_PID.store(pid.unwrap_or(0), Ordering::Relaxed);
    // A process joins one domain; a second call keeps the first.
    let _ = DOMAIN.set(domain.clone());
}

/// `true` if a supervisor was named and is no longer this process's parent.
pub fn supervisor_gone() -> bool {
    let pid = SUPERVISOR_PID.load(Ordering::Relaxed);
    pid != 0 && std::os::unix::process::parent_id() != pid
}

/// After this process left its run loop because its supervisor died, and dropped its ports
/// and node: removes what the dead supervisor left in the domain (its node, via iceoryx2's
/// dead-node clean-up) and, once no node of the domain is left, the domain's node counter
/// (`Domain::retire`), so that the last service out leaves `/dev/shm` as it found it. Peers
/// leave at the same moment, so an attempt that still sees one of them is repeated; returns
/// whether the domain was retired by this process (`false` also when a peer did it).
pub fn clean_up_after_supervisor() -> bool {
    let Some(domain) = DOMAIN.get() else {
        return false;
    };
    if !supervisor_gone() {
        return false;
    }
    for _ in 0..RETIRE_ATTEMPTS {
        match Bus::open("aods-orphan-cleanup", domain) {
            Ok(bus) => {
                bus.cleanup_dead_nodes();
            }
            // The domain's last file went with a peer's retirement: nothing left to do.
            Err(_) => return false,
        }
        match domain.retire() {
            Ok(retired) => return retired,
            Err(e) => tracing::debug!(%e, "domain not retired yet"),
        }
        std::thread::sleep(RETIRE_PAUSE);
    }
    tracing::warn!(domain = domain.name(), "domain not retired: nodes remain");
    false
}
