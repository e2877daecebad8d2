//! The bus crate's one error enum.

use core::fmt;

/// Everything that can go wrong in the bus plumbing. Each variant names the operation and the
/// iceoryx2 service or argument concerned; `detail` carries iceoryx2's own error text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BusError {
    /// A command-line argument or environment variable is invalid.
    InvalidArgument {
        /// The flag or variable, e.g. `--speed` or `AODS_DOMAIN`.
        argument: String,
        /// Why it was refused.
        reason: String,
    },
    /// The iceoryx2 configuration could not be built or loaded.
    Config(String),
    /// The iceoryx2 node could not be created within the retry budget.
    NodeCreation(String),
    /// A service could not be opened or created within the retry budget.
    ServiceOpen {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    PortCreation {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// Loaning or sending a sample failed.
    Send {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// Receiving a sample failed.
    Receive {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// The WaitSet could not be created, attached to, or waited on.
    WaitSet(String),
    /// Sending a signal to a process failed.
    Signal(String),
}

impl fmt::Display for BusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BusError::InvalidArgument { argument, reason } => {
                write!(f, "invalid argument {argument}: {reason}")
            }
            BusError::Config(d) => write!(f, "iceoryx2 configuration: {d}"),
            BusError::NodeCreation(d) => write!(f, "iceoryx2 node creation failed: {d}"),
            BusError::ServiceOpen { service, detail } => {
                write!(f, "opening service {service} failed: {detail}")
            }
            BusError::PortCreation { service, detail } => {
                write!(f, "creating a port on {service} failed: {detail}")
            }
            BusError::Send { service, detail } => {
                write!(f, "sending on {service} failed: {detail}")
            }
            BusError::Receive { service, detail } => {
                write!(f, "receiving on {service} failed: {detail}")
            }
            BusError::WaitSet(d) => write!(f, "waitset: {d}"),
            BusError::Signal(d) => write!(f, "signal: {d}"),
        }
    }
}

impl std::error::Error for BusError {}
