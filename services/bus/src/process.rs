//! Process plumbing for the orchestrator (`aods run`) and the system tests: signalling
//! children, finding sibling binaries, listing the nodes of a domain.

use crate::{BusError, Domain};
use iceoryx2::node::NodeState;
use iceoryx2::prelude::*;
use iceoryx2_bb_posix::process::{Process, ProcessId as PosixPid};
use iceoryx2_bb_posix::signal::Signal;
use std::path::PathBuf;

fn send(pid: u32, signal: Signal, name: &str) -> Result<(), BusError> {
    let raw =
        i32::try_from(pid).map_err(|_| BusError::Signal(format!("pid {pid} out of range")))?;
    Process::from_pid(PosixPid::new(raw))
        .send_signal(signal)
        .map_err(|e| BusError::Signal(format!("{name} to {pid}: {e:?}")))
}

/// Sends SIGTERM to process `pid` (a clean-shutdown request).
pub fn send_terminate(pid: u32) -> Result<(), BusError> {
    send(pid, Signal::Terminate, "SIGTERM")
}

/// Sends SIGKILL to process `pid` (fault injection in the system tests: a crash).
pub fn send_kill(pid: u32) -> Result<(), BusError> {
    send(pid, Signal::Kill, "SIGKILL")
}

/// Sends SIGSTOP to process `pid` (fault injection: a hung process, alive but silent).
pub fn send_stop(pid: u32) -> Result<(), BusError> {
    send(pid, Signal::StopExecution, "SIGSTOP")
}

/// Sends SIGCONT to process `pid` (the hung process resumes).
pub fn send_continue(pid: u32) -> Result<(), BusError> {
    send(pid, Signal::Continue, "SIGCONT")
}

/// The executable `name` in the directory of the running executable (where cargo puts all
/// binaries of a workspace, and where an installation puts the AODS services).
pub fn sibling_binary(name: &str) -> Result<PathBuf, BusError> {
    let exe = std::env::current_exe().map_err(|e| BusError::InvalidArgument {
        argument: "current executable".to_string(),
        reason: e.to_string(),
    })?;
    let dir = exe.parent().ok_or_else(|| BusError::InvalidArgument {
        argument: "current executable".to_string(),
        reason: format!("{} has no parent directory", exe.display()),
    })?;
    let path = dir.join(name);
    if path.is_file() {
        Ok(path)
    } else {
        Err(BusError::InvalidArgument {
            argument: name.to_string(),
            reason: format!(
                "binary not found at {} (build it with `cargo build --bins`)",
                path.display()
            ),
        })
    }
}

/// Nodes registered in a domain, by state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NodeCensus {
    /// Nodes whose process is alive.
    pub alive: usize,
    /// Nodes whose process died without cleaning up.
    pub dead: usize,
    /// Nodes that could not be inspected (permissions) or are inconsistent.
    pub other: usize,
}

/// Counts the nodes of `domain` (iceoryx2's `Node::list`).
pub fn node_census(domain: &Domain) -> Result<NodeCensus, BusError> {
    let config = domain.config()?;
    let mut census = NodeCensus::default();
    Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => census.alive += 1,
            NodeState::Dead(_) => census.dead += 1,
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => census.other += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(BusError::NodeList)?;
    Ok(census)
}
