//! The iceoryx2 node of one process, its domain, and the typed ports.

use crate::BusError;
use crate::error::Transient;
use crate::guard::{InputGuard, Rejection, Source};
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use ipc_types::{SampleHeader, Topic, TopicPayload};
use std::hash::{BuildHasher, Hasher};
use std::marker::PhantomData;
use std::path::{Path as StdPath, PathBuf};
use std::time::Duration;

/// Attempts for node creation and for every service open-or-create: `open_or_create` can race
/// with a concurrent clean-up of a dead node's resources (docs/reference.md section 7).
const OPEN_ATTEMPTS: u32 = 10;
/// Pause between two attempts.
const OPEN_RETRY_PAUSE: Duration = Duration::from_millis(20);
/// Event id of a data notification ("a sample was sent").
const DATA_EVENT: EventId = EventId::new(0);
/// Event id iceoryx2 emits when a notifier's process died (reported by the dead-node clean-up).
const NOTIFIER_DEAD_EVENT: EventId = EventId::new(1);

/// An isolated iceoryx2 domain: every file iceoryx2 creates starts with its prefix
/// (`aods_<name>_`), so processes in different domains never see each other.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Domain {
    name: String,
}

impl Domain {
    /// A domain named `name`: 1 to 32 characters of `[A-Za-z0-9_-]`.
    pub fn new(name: &str) -> Result<Domain, BusError> {
        let ok = !name.is_empty()
            && name.len() <= 32
            && name
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
        if !ok {
            return Err(BusError::InvalidArgument {
                argument: "--domain".to_string(),
                reason: format!("{name:?} must be 1-32 characters of [A-Za-z0-9_-]"),
            });
        }
        Ok(Domain {
            name: name.to_string(),
        })
    }

    /// The domain's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The iceoryx2 file prefix of the domain.
    pub fn prefix(&self) -> String {
        format!("aods_{}_", self.name)
    }

    /// The iceoryx2 configuration of the domain: the file named by `AODS_ICEORYX2_CONFIG` if
    /// set (e.g. `deploy/iceoryx2.toml`), else iceoryx2's defaults, with the domain's prefix.
    pub fn config(&self) -> Result<Config, BusError> {
        let mut config = match std::env::var("AODS_ICEORYX2_CONFIG") {
            Ok(path) if !path.is_empty() => {
                let file =
                    FilePath::new(path.as_bytes()).map_err(|source| BusError::ConfigPath {
                        path: path.clone(),
                        source,
                    })?;
                Config::from_file(&file).map_err(|source| BusError::ConfigFile {
                    path: path.clone(),
                    source,
                })?
            }
            _ => Config::default(),
        };
        config.global.prefix =
            FileName::new(self.prefix().as_bytes()).map_err(|source| BusError::Prefix {
                prefix: self.prefix(),
                source,
            })?;
        Ok(config)
    }

    /// Files of this domain left in `/dev/shm` and under iceoryx2's root directory (empty
    /// after a clean shutdown of every process of the domain).
    pub fn leftover_files(&self) -> Result<Vec<PathBuf>, BusError> {
        let config = self.config()?;
        let root = String::from_utf8_lossy(config.global.root_path().as_bytes()).to_string();
        let prefix = self.prefix();
        let mut found = Vec::new();
        collect_with_prefix(StdPath::new("/dev/shm"), &prefix, &mut found);
        collect_with_prefix(StdPath::new(&root), &prefix, &mut found);
        Ok(found)
    }
}

impl Domain {
    /// Retires a per-run domain after its last process ended: removes the one file iceoryx2
    /// keeps per domain by design (the persistent node-id counter, `*.global_mgmt`), so a run
    /// leaves nothing in `/dev/shm`, the domain's checkpoints in its default store
    /// ([`crate::checkpoint`]), and any file of a node that died before it was registered (a
    /// kill during iceoryx2's node creation). Refuses (and removes nothing) while any node of the
    /// domain, alive or dead, is still registered. Returns whether the node counter existed.
    #[allow(unsafe_code)]
    pub fn retire(&self) -> Result<bool, BusError> {
        let census = crate::process::node_census(self)?;
        if census != crate::process::NodeCensus::default() {
            return Err(BusError::Config(format!(
                "domain {} still has nodes ({census:?}); not retiring it",
                self.name
            )));
        }
        crate::checkpoint::remove_default_store(self);
        let config = self.config()?;
        // SAFETY: the precondition of iceoryx2's removal is that no process uses the domain;
        // the census above found no node, and every AODS process opens a node before it
        // touches any other resource of the domain.
        let existed =
            unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) }
                .map_err(|e| BusError::Config(format!("removing the node counter: {e:?}")))?;
        self.remove_remains()?;
        Ok(existed)
    }

    /// Removes the files of the domain that no node owns any more: a process SIGKILLed while
    /// iceoryx2 was creating its node leaves that node's `node.details` under
    /// `<root>/nodes/<id>/` before the node is registered, so neither a peer's dead-node
    /// clean-up nor the census sees it (found by `aods chaos`: start-up kills of
    /// `aods-orbit-ukf`, `aods-sim` and `aods-attitude-ukf` 0.1-1 ms after their spawn).
    /// Called by [`Domain::retire`] only, once the census found no node at all.
    fn remove_remains(&self) -> Result<(), BusError> {
        for path in self.leftover_files()? {
            match std::fs::remove_file(&path) {
                Ok(()) => {
                    tracing::info!(path = %path.display(), "removed a remain of the domain");
                    // The node's own directory (`nodes/<id>/`), if that was its last file.
                    if let Some(dir) = path
                        .parent()
                        .filter(|d| d.parent().is_some_and(|n| n.ends_with("nodes")))
                    {
                        let _ = std::fs::remove_dir(dir);
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    return Err(BusError::Config(format!(
                        "removing {}: {e}",
                        path.display()
                    )));
                }
            }
        }
        Ok(())
    }
}

impl Domain {
    /// iceoryx2 0.10 creates the domain's node counter (`*.global_mgmt` in `/dev/shm`) with
    /// world read and write access, unconditionally (`enable_global_access(true)` in
    /// `node/global_management_segment.rs`; no configuration changes it). Every AODS process
    /// of a domain runs as one user, so each one, once its node exists, takes group and other
    /// access away (mode 0600), like every other segment of the domain. What remains: the
    /// moments between the first node's creation of the file and this call.
    fn restrict_global_mgmt(&self) {
        use std::os::unix::fs::PermissionsExt;
        let prefix = self.prefix();
        let Ok(entries) = std::fs::read_dir("/dev/shm") else {
            return;
        };
        for entry in entries.flatten() {
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if !(name.starts_with(&prefix) && name.ends_with(".global_mgmt")) {
                continue;
            }
            let Ok(meta) = entry.metadata() else { continue };
            if meta.permissions().mode() & 0o077 != 0 {
                let path = entry.path();
                match std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)) {
                    Ok(()) => {
                        tracing::debug!(path = %path.display(), "node counter made owner-only")
                    }
                    // Another user's file (not ours to change) or gone meanwhile.
                    Err(e) => {
                        tracing::warn!(path = %path.display(), %e, "node counter left as it is")
                    }
                }
            }
        }
    }
}

fn collect_with_prefix(dir: &StdPath, prefix: &str, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect_with_prefix(&path, prefix, found);
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            found.push(path);
        }
    }
}

/// The bus connection of one process: its iceoryx2 node in its domain and its instance id.
#[derive(Debug)]
pub struct Bus {
    node: Node<ipc::Service>,
    domain: Domain,
    instance_id: u64,
    recording: SharedRecording,
}

/// Calls `attempt` until it succeeds, its error is not transient ([`Transient`]: a race with a
/// peer that a short wait resolves), or [`OPEN_ATTEMPTS`] attempts failed; returns the last
/// error, typed.
fn retry<T, E: Transient + core::fmt::Debug>(
    mut attempt: impl FnMut() -> Result<T, E>,
) -> Result<T, E> {
    let mut n = 1;
    loop {
        match attempt() {
            Ok(v) => return Ok(v),
            Err(e) if e.is_transient() && n < OPEN_ATTEMPTS => {
                tracing::debug!(attempt = n, error = ?e, "transient, retrying");
                std::thread::sleep(OPEN_RETRY_PAUSE);
                n += 1;
            }
            Err(e) => return Err(e),
        }
    }
}

/// Free space of `/dev/shm` below which a process refuses to open its node: a whole run's
/// domain holds 2.6 MB in 144 files (measured, six processes, `du -b`); 8 MiB leaves three
/// times that for restarts (a restarted process's segments exist beside its dead
/// predecessor's until the clean-up) and for another domain.
pub const SHM_NEEDED_BYTES: u64 = 8 << 20;

/// Bytes of `/dev/shm` available to this user (`statvfs`), `None` if it cannot be asked.
#[allow(unsafe_code)]
// `fsblkcnt_t` and `c_ulong` are 32-bit on 32-bit targets (an armhf OBC): not the same type
// everywhere.
#[allow(clippy::useless_conversion)]
fn shm_available_bytes() -> Option<u64> {
    let path = c"/dev/shm";
    let mut stat = core::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: `path` is a NUL-terminated string and `stat` points to writable memory of the
    // size statvfs writes; it is read only after statvfs reported success.
    let stat = unsafe {
        if libc::statvfs(path.as_ptr(), stat.as_mut_ptr()) != 0 {
            return None;
        }
        stat.assume_init()
    };
    Some(u64::from(stat.f_bavail).saturating_mul(u64::from(stat.f_frsize)))
}

/// Refuses to start when `/dev/shm` is nearly full ([`BusError::SharedMemoryFull`]).
fn check_shared_memory_space() -> Result<(), BusError> {
    match shm_available_bytes() {
        Some(available_bytes) if available_bytes < SHM_NEEDED_BYTES => {
            Err(BusError::SharedMemoryFull {
                path: "/dev/shm",
                available_bytes,
                needed_bytes: SHM_NEEDED_BYTES,
            })
        }
        _ => Ok(()),
    }
}

impl Bus {
    /// Creates the process's node `name` in `domain` (bounded retry) and removes the resources
    /// of dead nodes of the domain (a SIGKILLed predecessor). Refuses to start when
    /// `/dev/shm` has less than [`SHM_NEEDED_BYTES`] free.
    pub fn open(name: &str, domain: &Domain) -> Result<Bus, BusError> {
        check_shared_memory_space()?;
        let config = domain.config()?;
        let node_name = NodeName::new(name).map_err(|source| BusError::NodeName {
            name: name.to_string(),
            source,
        })?;
        let node = retry(|| {
            NodeBuilder::new()
                .name(&node_name)
                .config(&config)
                .create::<ipc::Service>()
        })
        .map_err(BusError::NodeCreation)?;
        domain.restrict_global_mgmt();
        let cleanup = node.try_cleanup_dead_nodes();
        if cleanup.cleanups > 0 || cleanup.failed_cleanups > 0 {
            tracing::info!(
                cleaned = cleanup.cleanups,
                failed = cleanup.failed_cleanups,
                "removed the resources of dead nodes"
            );
        }
        let instance_id = new_instance_id();
        tracing::info!(node = name, domain = domain.name(), instance_id, "bus open");
        Ok(Bus {
            node,
            domain: domain.clone(),
            instance_id,
            recording: SharedRecording::default(),
        })
    }

    /// Records, from now on, every sample any publisher of this node sends into `writer`.
    pub fn record_into(&self, writer: recording::RecordingWriter) {
        *self.recording.borrow_mut() = Some(writer);
    }

    /// Ends the recorded step (an MCAP chunk), if this process records.
    pub fn end_recorded_step(&self) {
        let mut slot = self.recording.borrow_mut();
        if let Some(writer) = slot.as_mut()
            && let Err(e) = writer.end_step()
        {
            tracing::warn!(error = %e, "--record: the recording failed and stops here");
            *slot = None;
        }
    }

    /// Ends the recording (its MCAP summary written), if this process records.
    pub fn finish_recording(&self) {
        if let Some(writer) = self.recording.borrow_mut().take()
            && let Err(e) = writer.finish()
        {
            tracing::warn!(error = %e, "--record: the recording could not be finished");
        }
    }

    /// The producer instance id stamped into every sample this process sends.
    pub fn instance_id(&self) -> u64 {
        self.instance_id
    }

    /// The process's domain.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// Whether a node named `name` of this domain belongs to a live process (iceoryx2's
    /// `Node::list`: a SIGKILLed process is seen as dead within milliseconds).
    pub fn node_alive(&self, name: &str) -> bool {
        let mut alive = false;
        let listed = Node::<ipc::Service>::list(self.node.config(), |state| {
            if let iceoryx2::node::NodeState::Alive(view) = &state
                && view
                    .details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str() == name)
            {
                alive = true;
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        // A failed listing says nothing about the stage: assume it lives (keep waiting).
        alive || listed.is_err()
    }

    /// Removes the resources of dead nodes of the domain; returns how many were cleaned.
    pub fn cleanup_dead_nodes(&self) -> u64 {
        self.node.try_cleanup_dead_nodes().cleanups
    }

    fn event_service(
        &self,
        topic: &Topic,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, BusError> {
        let name = ServiceName::new(topic.event_name).map_err(|source| BusError::ServiceName {
            name: topic.event_name,
            source,
        })?;
        // No iceoryx2 deadline on the service: the run loop watches each input's silence
        // itself (`runloop::run`).
        retry(|| {
            self.node
                .service_builder(&name)
                .event()
                .max_nodes(topic.qos.max_nodes)
                .max_notifiers(topic.qos.max_publishers)
                .max_listeners(topic.qos.max_subscribers)
                .notifier_dead_event(NOTIFIER_DEAD_EVENT)
                .open_or_create()
        })
        .map_err(|source| BusError::EventService {
            service: topic.event_name,
            source,
        })
    }

    fn data_service<T: TopicPayload>(
        &self,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<
            ipc::Service,
            T,
            SampleHeader,
        >,
        BusError,
    > {
        let topic = T::TOPIC;
        let name = ServiceName::new(topic.name).map_err(|source| BusError::ServiceName {
            name: topic.name,
            source,
        })?;
        retry(|| {
            self.node
                .service_builder(&name)
                .publish_subscribe::<T>()
                .user_header::<SampleHeader>()
                .enable_safe_overflow(topic.qos.safe_overflow)
                .history_size(topic.qos.history_size)
                .subscriber_max_buffer_size(topic.qos.subscriber_max_buffer_size)
                .max_publishers(topic.qos.max_publishers)
                .max_subscribers(topic.qos.max_subscribers)
                .max_nodes(topic.qos.max_nodes)
                .open_or_create()
        })
        .map_err(|source| BusError::DataService {
            service: topic.name,
            source,
        })
    }

    /// A publisher of `T` on its topic (the topic's event service is notified on each send).
    pub fn publisher<T: TopicPayload>(&self) -> Result<Publisher<T>, BusError> {
        let topic = T::TOPIC;
        let data = self.data_service::<T>()?;
        let port = data
            .publisher_builder()
            .create()
            .map_err(|source| BusError::Publisher {
                service: topic.name,
                source,
            })?;
        let notifier = self
            .event_service(&topic)?
            .notifier_builder()
            .default_event_id(DATA_EVENT)
            .create()
            .map_err(|source| BusError::Notifier {
                service: topic.event_name,
                source,
            })?;
        if let Err(e) = port.update_connections() {
            tracing::warn!(service = topic.name, error = ?e, "update_connections failed");
        }
        Ok(Publisher {
            port,
            notifier,
            instance_id: self.instance_id,
            sequence: 0,
            recording: self.recording.clone(),
        })
    }

    /// A subscriber of `T` on its topic, with the listener that wakes the event loop.
    pub fn subscriber<T: TopicPayload>(&self) -> Result<Subscriber<T>, BusError> {
        let topic = T::TOPIC;
        let data = self.data_service::<T>()?;
        let port = data
            .subscriber_builder()
            .buffer_size(topic.qos.subscriber_max_buffer_size)
            .create()
            .map_err(|source| BusError::Subscriber {
                service: topic.name,
                source,
            })?;
        let listener = self
            .event_service(&topic)?
            .listener_builder()
            .create()
            .map_err(|source| BusError::Listener {
                service: topic.event_name,
                source,
            })?;
        Ok(Subscriber {
            port,
            listener,
            config: self.node.config().clone(),
            _payload: PhantomData,
        })
    }
}

/// A random 64-bit id per process start (std's randomly keyed hasher over the pid and the
/// clock), so a restarted process is distinguishable from its predecessor.
fn new_instance_id() -> u64 {
    let mut hasher = std::collections::hash_map::RandomState::new().build_hasher();
    hasher.write_u32(std::process::id());
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or_default();
    hasher.write_u128(now);
    hasher.finish()
}

/// A typed publisher: stamps the [`SampleHeader`], sends zero-copy, wakes the subscribers,
/// and, when its process records (`--record`), appends what it sent to the recording.
#[derive(Debug)]
pub struct Publisher<T: TopicPayload> {
    port: IoxPublisher<ipc::Service, T, SampleHeader>,
    notifier: Notifier<ipc::Service>,
    instance_id: u64,
    sequence: u64,
    recording: SharedRecording,
}

/// The process's own recording, shared by its node and every publisher of it: `None` unless
/// it records. Single-threaded, as a service is.
pub(crate) type SharedRecording =
    std::rc::Rc<std::cell::RefCell<Option<recording::RecordingWriter>>>;

/// Appends a sent sample to the recording; a failed write ends the recording (logged), never
/// the service.
fn record_sent<T: TopicPayload>(recording: &SharedRecording, header: &SampleHeader, payload: &T) {
    let mut slot = recording.borrow_mut();
    if let Some(writer) = slot.as_mut()
        && let Err(e) = writer.write(header, payload)
    {
        tracing::warn!(error = %e, "--record: the recording failed and stops here");
        *slot = None;
    }
}

impl<T: TopicPayload> Publisher<T> {
    /// Sends `payload`, valid at `t_valid_ns`, published at `t_published_ns` (both TAI ns
    /// since J2000.0), with the next sequence number; returns the header sent.
    pub fn send(
        &mut self,
        t_valid_ns: i64,
        t_published_ns: i64,
        payload: &T,
    ) -> Result<SampleHeader, BusError> {
        let header = SampleHeader {
            sequence: self.sequence,
            t_valid_ns,
            t_published_ns,
            producer_instance_id: self.instance_id,
        };
        self.send_with_header(header, payload)?;
        self.sequence += 1;
        Ok(header)
    }

    /// Sends `payload` with an explicit header. Flight code uses [`Publisher::send`]; this is
    /// for fault injection (a duplicate sequence number, time going backwards).
    pub fn send_with_header(&mut self, header: SampleHeader, payload: &T) -> Result<(), BusError> {
        let service = T::TOPIC.name;
        let mut sample = self
            .port
            .loan_uninit()
            .map_err(|source| BusError::Loan { service, source })?;
        *sample.user_header_mut() = header;
        sample
            .write_payload(*payload)
            .send()
            .map_err(|source| BusError::Send { service, source })?;
        record_sent(&self.recording, &header, payload);
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|source| BusError::Notify {
                service: T::TOPIC.event_name,
                source,
            })
    }

    /// Connects subscribers that appeared since the last send and delivers their history
    /// (iceoryx2 connects lazily, at a send): called periodically so a restarted consumer
    /// gets the history of a publisher that is waiting, not sending.
    pub fn update_connections(&self) -> Result<(), BusError> {
        self.port
            .update_connections()
            .map_err(|source| BusError::UpdateConnections {
                service: T::TOPIC.name,
                source,
            })
    }
}

/// One received sample, copied out of shared memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received<T> {
    /// The sample's header.
    pub header: SampleHeader,
    /// The payload.
    pub payload: T,
    /// The node that sent it, from iceoryx2's own header of the sample.
    pub source: Source,
}

/// A typed subscriber with the listener that wakes the event loop.
#[derive(Debug)]
pub struct Subscriber<T: TopicPayload> {
    port: IoxSubscriber<ipc::Service, T, SampleHeader>,
    listener: Listener<ipc::Service>,
    /// The domain's configuration, to ask whether a producer's node lives.
    config: iceoryx2::config::Config,
    _payload: PhantomData<T>,
}

/// Whether the node whose `UniqueNodeId::value` is `node` belongs to a live process of the
/// domain of `config` (iceoryx2's `Node::list`; a SIGKILLed process is seen as dead at once,
/// since its lock dies with it). A failed listing counts as dead: a restarted producer is then
/// let in rather than refused while the listing fails (availability over the rare stray
/// producer; docs/design.md "One producer per topic").
fn node_alive(config: &iceoryx2::config::Config, node: u128) -> bool {
    let mut alive = false;
    let listed = Node::<ipc::Service>::list(config, |state| {
        if let iceoryx2::node::NodeState::Alive(view) = &state
            && view.id().value() == node
        {
            alive = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        tracing::warn!(error = ?e, "node listing failed: the input's owner is taken as dead");
    }
    alive
}

impl<T: TopicPayload> Subscriber<T> {
    /// The next queued sample, if any.
    pub fn try_receive(&self) -> Result<Option<Received<T>>, BusError> {
        match self.port.receive() {
            Ok(Some(sample)) => Ok(Some(Received {
                header: *sample.user_header(),
                payload: *sample.payload(),
                source: Source {
                    node: sample.header().node_id().value(),
                },
            })),
            Ok(None) => Ok(None),
            Err(source) => Err(BusError::Receive {
                service: T::TOPIC.name,
                source,
            }),
        }
    }

    /// Calls `f` for every queued sample, oldest first; returns how many.
    pub fn drain(&self, mut f: impl FnMut(Received<T>)) -> Result<usize, BusError> {
        let mut n = 0;
        while let Some(r) = self.try_receive()? {
            f(r);
            n += 1;
        }
        Ok(n)
    }

    /// [`Subscriber::drain`] through `guard` at the receiver's time `now_ns`, with every rule
    /// of [`InputGuard::check_from`] (a second live producer included): calls `f` with each
    /// sample and the guard's verdict on it; returns how many samples there were.
    pub fn drain_checked(
        &self,
        guard: &mut InputGuard,
        now_ns: i64,
        mut f: impl FnMut(Received<T>, Result<(), Rejection>),
    ) -> Result<usize, BusError> {
        let config = &self.config;
        self.drain(|r| {
            let verdict = guard.check_from(&r.header, &r.payload, r.source, now_ns, |node| {
                node_alive(config, node)
            });
            f(r, verdict);
        })
    }
}

/// Something the event loop can wait on: a subscriber's wake-up listener.
pub trait WakeSource {
    /// The listener that fires when a sample was sent.
    fn listener(&self) -> &Listener<ipc::Service>;
    /// The topic, for deadlines and log messages.
    fn topic(&self) -> Topic;
}

impl<T: TopicPayload> WakeSource for Subscriber<T> {
    fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }
    fn topic(&self) -> Topic {
        T::TOPIC
    }
}

/// Whether an event id read from a listener reports a dead producer.
pub(crate) fn is_notifier_dead(id: EventId) -> bool {
    id == NOTIFIER_DEAD_EVENT
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node killed while iceoryx2 created it leaves `nodes/<id>/<prefix>node.details`, which
    /// no census sees: retiring the (empty) domain removes it and its directory.
    #[test]
    fn retiring_an_empty_domain_removes_the_remains_of_a_node_killed_in_its_creation() {
        let domain = Domain::new(&format!("remains{}", std::process::id())).expect("domain");
        let config = domain.config().expect("config");
        let root = PathBuf::from(
            String::from_utf8_lossy(config.global.root_path().as_bytes()).to_string(),
        );
        let node_dir = root
            .join("nodes")
            .join(format!("0test{}", std::process::id()));
        std::fs::create_dir_all(&node_dir).expect("node directory");
        let details = node_dir.join(format!("{}node.details", domain.prefix()));
        std::fs::write(&details, b"name = \"killed in its creation\"").expect("details");
        assert_eq!(
            domain.leftover_files().expect("files"),
            vec![details.clone()]
        );
        domain.retire().expect("an empty domain retires");
        assert!(!details.exists(), "the node's details file is removed");
        assert!(!node_dir.exists(), "and its directory");
        assert!(domain.leftover_files().expect("files").is_empty());
    }
}
