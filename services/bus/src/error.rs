//! The bus crate's one error enum, and which of iceoryx2's errors can clear by themselves.

use iceoryx2::config::ConfigCreationError;
use iceoryx2::node::{NodeCreationFailure, NodeListFailure};
use iceoryx2::port::LoanError;
use iceoryx2::port::ReceiveError;
use iceoryx2::port::SendError;
use iceoryx2::port::listener::ListenerCreateError;
use iceoryx2::port::notifier::{NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::update_connections::ConnectionFailure;
use iceoryx2::prelude::SemanticStringError;
use iceoryx2::service::builder::event::{EventCreateError, EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::service_name::ServiceNameError;
use iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};

/// Everything that can go wrong in the bus plumbing. Each variant names the operation and the
/// iceoryx2 service or argument concerned, and keeps iceoryx2's own error typed (as its
/// `source`), so a caller can tell a full queue from a dead peer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BusError {
    /// The flight schedule's timer could not be created or armed.
    #[error("cycle timer: {0}")]
    Clock(String),
    /// The service's own recording (`--record FILE`) could not be created.
    #[error("--record: {0}")]
    Recording(String),
    /// A command-line argument or environment variable is invalid.
    #[error("invalid argument {argument}: {reason}")]
    InvalidArgument {
        /// The flag or variable, e.g. `--speed` or `AODS_DOMAIN`.
        argument: String,
        /// Why it was refused.
        reason: String,
    },
    /// Too little free space in the shared-memory file system to start: iceoryx2 maps its
    /// segments from a tmpfs that allocates on first touch, so running out later would kill
    /// the process with SIGBUS rather than fail a call.
    #[error(
        "{path}: {available_bytes} bytes free, a service needs {needed_bytes} (free some, or \
         enlarge the tmpfs)"
    )]
    SharedMemoryFull {
        /// The file system, `/dev/shm`.
        path: &'static str,
        /// Bytes available to this user.
        available_bytes: u64,
        /// Bytes a service refuses to start without ([`crate::SHM_NEEDED_BYTES`]).
        needed_bytes: u64,
    },
    /// The domain's files could not be managed (a retirement refused while nodes remain, or
    /// iceoryx2's removal of the node counter failed).
    #[error("iceoryx2 domain: {0}")]
    Config(String),
    /// The iceoryx2 configuration file (`AODS_ICEORYX2_CONFIG`) is not a valid path.
    #[error("iceoryx2 configuration path {path:?}: {source:?}")]
    ConfigPath {
        /// The path.
        path: String,
        /// iceoryx2's error.
        source: SemanticStringError,
    },
    /// The iceoryx2 configuration file could not be read or parsed.
    #[error("iceoryx2 configuration {path}: {source:?}")]
    ConfigFile {
        /// The path.
        path: String,
        /// iceoryx2's error.
        source: ConfigCreationError,
    },
    /// The domain's file prefix is not a valid iceoryx2 file name.
    #[error("iceoryx2 file prefix {prefix:?}: {source:?}")]
    Prefix {
        /// The prefix.
        prefix: String,
        /// iceoryx2's error.
        source: SemanticStringError,
    },
    /// A node name was refused by iceoryx2.
    #[error("iceoryx2 node name {name:?}: {source:?}")]
    NodeName {
        /// The name.
        name: String,
        /// iceoryx2's error.
        source: SemanticStringError,
    },
    /// A service name was refused by iceoryx2.
    #[error("iceoryx2 service name {name:?}: {source:?}")]
    ServiceName {
        /// The name.
        name: &'static str,
        /// iceoryx2's error.
        source: ServiceNameError,
    },
    /// The iceoryx2 node could not be created (after the retries, if the error was transient).
    #[error("iceoryx2 node creation failed: {0:?}")]
    NodeCreation(#[source] NodeCreationFailure),
    /// The nodes of the domain could not be listed.
    #[error("listing the domain's nodes failed: {0:?}")]
    NodeList(#[source] NodeListFailure),
    /// A publish-subscribe service could not be opened or created.
    #[error("opening service {service} failed: {source:?}")]
    DataService {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: PublishSubscribeOpenOrCreateError,
    },
    /// An event service could not be opened or created.
    #[error("opening event service {service} failed: {source:?}")]
    EventService {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: EventOpenOrCreateError,
    },
    /// A publisher could not be created.
    #[error("creating a publisher on {service} failed: {source:?}")]
    Publisher {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: PublisherCreateError,
    },
    /// A subscriber could not be created.
    #[error("creating a subscriber on {service} failed: {source:?}")]
    Subscriber {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: SubscriberCreateError,
    },
    /// A notifier could not be created.
    #[error("creating a notifier on {service} failed: {source:?}")]
    Notifier {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: NotifierCreateError,
    },
    /// A listener could not be created.
    #[error("creating a listener on {service} failed: {source:?}")]
    Listener {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: ListenerCreateError,
    },
    /// No sample could be loaned.
    #[error("loaning a sample on {service} failed: {source:?}")]
    Loan {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: LoanError,
    },
    /// A sample could not be sent.
    #[error("sending on {service} failed: {source:?}")]
    Send {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: SendError,
    },
    /// A notification could not be sent.
    #[error("notifying on {service} failed: {source:?}")]
    Notify {
        /// iceoryx2 event service name.
        service: &'static str,
        /// iceoryx2's error.
        source: NotifierNotifyError,
    },
    /// A publisher could not update its connections.
    #[error("updating the connections on {service} failed: {source:?}")]
    UpdateConnections {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: ConnectionFailure,
    },
    /// Receiving a sample failed.
    #[error("receiving on {service} failed: {source:?}")]
    Receive {
        /// iceoryx2 service name.
        service: &'static str,
        /// iceoryx2's error.
        source: ReceiveError,
    },
    /// The WaitSet could not be created.
    #[error("creating the waitset failed: {0:?}")]
    WaitSetCreate(#[source] WaitSetCreateError),
    /// An input or an interval could not be attached to the WaitSet.
    #[error("attaching {what} to the waitset failed: {source:?}")]
    WaitSetAttach {
        /// The service name, or `interval`.
        what: &'static str,
        /// iceoryx2's error.
        source: WaitSetAttachmentError,
    },
    /// Waiting on the WaitSet failed.
    #[error("waiting on the waitset failed: {0:?}")]
    WaitSetRun(#[source] WaitSetRunError),
    /// Sending a signal to a process failed.
    #[error("signal: {0}")]
    Signal(String),
}

/// Whether an iceoryx2 error can clear if the call is repeated shortly (a race with another
/// process creating, opening or cleaning up the same resource), and so deserves a retry. Every
/// other error (permissions, incompatible QoS or types, a full node table) is returned at once.
pub(crate) trait Transient {
    /// `true` if a retry can succeed.
    fn is_transient(&self) -> bool;
}

impl Transient for NodeCreationFailure {
    fn is_transient(&self) -> bool {
        // Another process removed a resource the node needed while it was being created (the
        // dead-node clean-up of a starting peer).
        matches!(self, NodeCreationFailure::SystemCorrupted)
    }
}

impl Transient for PublishSubscribeOpenOrCreateError {
    fn is_transient(&self) -> bool {
        use PublishSubscribeCreateError as C;
        use PublishSubscribeOpenError as O;
        match self {
            Self::SystemInFlux => true,
            // Opened while its creator was still writing it, or while the last user's
            // clean-up was removing it (iceoryx2: "should be recreatable" after a delay).
            // `InternalFailure` too: iceoryx2 0.10 reports it when the static details file
            // cannot be opened while a peer is creating it (seen with six processes opening
            // the same services at once under libfaketime, whose slower clock reads widen the
            // window: tests/tests/clock.rs); a lasting one still fails after the retries.
            Self::PublishSubscribeOpenError(e) => matches!(
                e,
                O::Interrupt
                    | O::DoesNotExist
                    | O::IsMarkedForDestruction
                    | O::HangsInCreation
                    | O::ServiceInCorruptedState
                    | O::InternalFailure
            ),
            // Created concurrently by a peer: the next attempt opens it.
            Self::PublishSubscribeCreateError(e) => matches!(
                e,
                C::Interrupt
                    | C::AlreadyExists
                    | C::IsBeingCreatedByAnotherInstance
                    | C::HangsInCreation
                    | C::ServiceInCorruptedState
            ),
        }
    }
}

impl Transient for EventOpenOrCreateError {
    fn is_transient(&self) -> bool {
        use EventCreateError as C;
        use EventOpenError as O;
        match self {
            Self::SystemInFlux => true,
            // As for publish-subscribe services, `InternalFailure` included.
            Self::EventOpenError(e) => matches!(
                e,
                O::Interrupt
                    | O::DoesNotExist
                    | O::IsMarkedForDestruction
                    | O::HangsInCreation
                    | O::ServiceInCorruptedState
                    | O::InternalFailure
            ),
            Self::EventCreateError(e) => matches!(
                e,
                C::Interrupt
                    | C::AlreadyExists
                    | C::IsBeingCreatedByAnotherInstance
                    | C::ServiceInCorruptedState
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_races_are_retried() {
        use PublishSubscribeOpenOrCreateError as E;
        assert!(E::SystemInFlux.is_transient());
        assert!(
            E::PublishSubscribeCreateError(PublishSubscribeCreateError::AlreadyExists)
                .is_transient()
        );
        assert!(
            E::PublishSubscribeOpenError(PublishSubscribeOpenError::IsMarkedForDestruction)
                .is_transient()
        );
        // A wrong type or QoS, or missing permissions, never clears by waiting.
        assert!(
            !E::PublishSubscribeOpenError(PublishSubscribeOpenError::IncompatibleTypes)
                .is_transient()
        );
        assert!(
            !E::PublishSubscribeOpenError(PublishSubscribeOpenError::InsufficientPermissions)
                .is_transient()
        );
        assert!(
            !E::PublishSubscribeOpenError(PublishSubscribeOpenError::ExceedsMaxNumberOfNodes)
                .is_transient()
        );
        assert!(!NodeCreationFailure::InsufficientPermissions.is_transient());
        assert!(NodeCreationFailure::SystemCorrupted.is_transient());
        assert!(
            !EventOpenOrCreateError::EventOpenError(EventOpenError::IncompatibleAttributes)
                .is_transient()
        );
    }
}
