//! `--rt`: what a service asks of the kernel for bounded latency, through iceoryx2's POSIX
//! wrappers: every page mapped at the end of start-up locked in memory (`mlockall(MCL_CURRENT)`;
//! a step allocates nothing, so the working set is mapped by then) and the `SCHED_FIFO` policy
//! at the highest priority the policy allows. Each request that the machine refuses (no
//! `CAP_IPC_LOCK` / `RLIMIT_MEMLOCK`, no `CAP_SYS_NICE` / `RLIMIT_RTPRIO`, a container) is
//! reported with a clear message; the service runs on without it.

use iceoryx2_bb_posix::memory_lock::{LockMode, MemoryLock};
use iceoryx2_bb_posix::process::Process;
use iceoryx2_bb_posix::scheduler::Scheduler;

/// What the machine granted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RealtimeGrant {
    /// The process's pages are locked in memory.
    pub memory_locked: bool,
    /// The process runs under `SCHED_FIFO`.
    pub fifo: bool,
}

/// Applies the `--rt` requests and logs, for each, whether it was granted.
pub fn apply() -> RealtimeGrant {
    let memory_locked = match MemoryLock::lock_all(LockMode::LockAllPagesCurrentlyMapped) {
        Ok(()) => {
            tracing::info!("--rt: memory locked (mlockall MCL_CURRENT)");
            true
        }
        Err(e) => {
            tracing::warn!(
                error = ?e,
                "--rt: memory not locked (needs CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK, \
                 e.g. LimitMEMLOCK=infinity in the unit)"
            );
            false
        }
    };
    let mut process = Process::from_self();
    let fifo = match process.set_scheduler(Scheduler::Fifo) {
        Ok(_) => {
            // 255 is the highest priority of the policy (iceoryx2 maps 0..=255 onto it).
            if let Err(e) = process.set_priority(255) {
                tracing::warn!(error = ?e, "--rt: SCHED_FIFO at its default priority only");
            }
            tracing::info!("--rt: SCHED_FIFO");
            true
        }
        Err(e) => {
            tracing::warn!(
                error = ?e,
                "--rt: SCHED_FIFO not permitted (needs CAP_SYS_NICE or RLIMIT_RTPRIO, e.g. \
                 CPUSchedulingPolicy=fifo in the unit); running under the default policy"
            );
            false
        }
    };
    RealtimeGrant {
        memory_locked,
        fifo,
    }
}
