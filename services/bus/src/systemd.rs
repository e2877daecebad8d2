//! The systemd service protocol (`sd_notify(3)`), without libsystemd: a service started with
//! `Type=notify` reports `READY=1` once its ports are open and its run loop is about to start,
//! `WATCHDOG=1` at every health report of a healthy run loop (every
//! [`crate::stage::HEALTH_PERIOD`]; a hung or stopped loop stops petting, and systemd's
//! `WatchdogSec=` restarts the service), and `STOPPING=1` when it leaves the loop. Each is one
//! datagram to the socket named by `NOTIFY_SOCKET` (a path, or an abstract name written with a
//! leading `@`); without that variable (not under systemd) nothing is sent.

use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};

/// Sends `state` (e.g. `READY=1`) to systemd if the service runs under it; returns whether a
/// datagram was sent. Failures are logged, never fatal: the service runs on without systemd.
pub fn notify(state: &str) -> bool {
    let Some(path) = std::env::var_os("NOTIFY_SOCKET") else {
        return false;
    };
    let address = match path.to_str().and_then(|p| p.strip_prefix('@')) {
        Some(abstract_name) => SocketAddr::from_abstract_name(abstract_name.as_bytes()),
        None => SocketAddr::from_pathname(&path),
    };
    let sent = address.and_then(|address| {
        let socket = UnixDatagram::unbound()?;
        socket.send_to_addr(state.as_bytes(), &address)
    });
    match sent {
        Ok(_) => true,
        Err(e) => {
            tracing::warn!(%e, state, "sd_notify failed");
            false
        }
    }
}

/// `READY=1`: start-up is complete.
pub fn ready() -> bool {
    notify("READY=1")
}

/// `WATCHDOG=1`: the run loop is alive.
pub fn watchdog() -> bool {
    notify("WATCHDOG=1")
}

/// `STOPPING=1`: the service is shutting down.
pub fn stopping() -> bool {
    notify("STOPPING=1")
}
