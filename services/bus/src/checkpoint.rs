//! The checkpoint store of a filter service (docs/design.md "Warm restart").
//!
//! After every step a filter service hands its stage's checkpoint to [`Checkpoints::save`],
//! which publishes it on the stage's checkpoint topic (iceoryx2 history 1: a late-joining
//! observer gets the newest) and writes it to the store, one file per stage and domain:
//! `<dir>/aods_<domain>_<binary>.checkpoint`. A restarted service reads the file back with
//! [`Checkpoints::load`]; it cannot read the topic, because iceoryx2 keeps a publisher's
//! history in that publisher's own data segment, which dies with the process (it is the
//! restarted process's predecessor that published it).
//!
//! The file is written whole to a temporary name and renamed over the old one (atomic on
//! POSIX), so a crash mid-write leaves the previous checkpoint. Its layout: the magic
//! `AODSCKP1`, the topic name (u32 length + bytes), the payload size (u32), the
//! [`SampleHeader`] and the payload as their `#[repr(C)]` bytes (no padding, `bytemuck::Pod`),
//! and the CRC-32 of all that (little-endian). It is not fsynced: it survives the process, not
//! the machine (on the OBC the store is in `/run/aods`, a tmpfs, like cFS's critical data
//! store across a processor reset; 1 Hz of fsync would wear the flash).
//!
//! Where the store is: `--state-dir DIR`, else `AODS_STATE_DIR`, else systemd's
//! `RUNTIME_DIRECTORY` (the units' `RuntimeDirectory=aods`), else `/dev/shm`, beside the
//! domain's iceoryx2 segments, where the files carry the domain's prefix and go with the
//! domain when it is retired ([`crate::Domain::retire`]). Every store should be a tmpfs: a
//! save is a file creation and a rename, 0.9 ms on a disk file system against microseconds on
//! a tmpfs (measured, `cargo bench -p bus --bench checkpoint`).

use crate::{Bus, BusError, Domain, Publisher};
use ipc_types::{SampleHeader, Stage, StartKind, TopicPayload};
use std::io::Write as _;
use std::os::unix::fs::OpenOptionsExt as _;
use std::path::{Path, PathBuf};

/// First bytes of a checkpoint file (its layout's version).
const MAGIC: &[u8; 8] = b"AODSCKP1";
/// File name suffix of a checkpoint.
const SUFFIX: &str = ".checkpoint";

/// Why a stored checkpoint could not be read (the service then starts cold and says so).
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The file exists but cannot be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a checkpoint of this layout, of this topic and size, or is damaged
    /// (short, long, checksum).
    #[error("{}: {reason}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// A checkpoint read back from the store.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stored<T> {
    /// The header it was published with (its producer instance, its valid time).
    pub header: SampleHeader,
    /// The checkpoint.
    pub payload: T,
}

/// The directory of the checkpoint store for `state_dir` (the service's `--state-dir`, if
/// any) in `domain` (see the module documentation).
///
/// # Errors
/// [`BusError`] if the domain's iceoryx2 configuration cannot be read.
pub fn store_dir(state_dir: Option<&Path>, domain: &Domain) -> Result<PathBuf, BusError> {
    if let Some(dir) = state_dir {
        return Ok(dir.to_path_buf());
    }
    for name in ["AODS_STATE_DIR", "RUNTIME_DIRECTORY"] {
        if let Some(dir) = std::env::var_os(name).filter(|d| !d.is_empty()) {
            return Ok(PathBuf::from(dir));
        }
    }
    let _ = domain;
    Ok(PathBuf::from(DEFAULT_STORE))
}

/// The default store: the shared-memory tmpfs itself, where a checkpoint costs what a small
/// file on a tmpfs costs (a save measured 0.9 ms on the disk under `/tmp` against tens of
/// microseconds here; `cargo bench -p bus --bench checkpoint`), and where the domain's files
/// already live.
const DEFAULT_STORE: &str = "/dev/shm";

/// Removes the domain's checkpoints (and the simulator's rail journal) from the default store
/// (`/dev/shm`), as the domain is retired; returns how many were removed. An explicit store (`--state-dir`,
/// `AODS_STATE_DIR`, systemd's runtime directory) is the operator's and is left alone.
pub(crate) fn remove_default_store(domain: &Domain) -> usize {
    let prefix = domain.prefix();
    let Ok(entries) = std::fs::read_dir(DEFAULT_STORE) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        // A save killed between its write and its rename leaves its temporary file.
        let ours = [SUFFIX, ".checkpoint.tmp", ".journal"];
        if name.starts_with(&prefix) && ours.iter().any(|s| name.ends_with(s)) {
            removed += usize::from(std::fs::remove_file(entry.path()).is_ok());
        }
    }
    removed
}

/// What a service with state reports on its health topic about its start and checkpoints.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StateReport {
    /// How it started (`None` until its first step decided, or for a service without state).
    pub start: Option<StartKind>,
    /// Checkpoints stored since start.
    pub checkpoints_saved: u64,
    /// Checkpoints that could not be stored.
    pub checkpoint_failures: u64,
}

/// A filter service's checkpoints: its publisher on the checkpoint topic and its file.
#[derive(Debug)]
pub struct Checkpoints<T: TopicPayload + bytemuck::Pod> {
    publisher: Publisher<T>,
    path: PathBuf,
    buffer: Vec<u8>,
    saved: u64,
    failures: u64,
    failing: bool,
    start: Option<StartKind>,
}

impl<T: TopicPayload + bytemuck::Pod> Checkpoints<T> {
    /// The checkpoints of `stage` in `bus`'s domain, stored in `dir` (see [`store_dir`]); the
    /// directory is created (owner-only) if missing.
    ///
    /// # Errors
    /// [`BusError`] if the publisher cannot be opened. A store that cannot be created is not
    /// an error: the service runs on, without warm restarts, and counts the failures.
    pub fn open(bus: &Bus, stage: Stage, dir: &Path) -> Result<Self, BusError> {
        use std::os::unix::fs::DirBuilderExt as _;
        if let Err(e) = std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(dir)
        {
            tracing::warn!(dir = %dir.display(), %e, "checkpoint store not created");
        }
        let name = format!("{}{}{SUFFIX}", bus.domain().prefix(), stage.binary_name());
        Ok(Self {
            publisher: bus.publisher()?,
            path: dir.join(name),
            buffer: Vec::with_capacity(file_len::<T>()),
            saved: 0,
            failures: 0,
            failing: false,
            start: None,
        })
    }

    /// Decides, once, at the service's first step at `t_ns`, how it starts: reads the stored
    /// checkpoint and hands it to `resume` (the stage's own checks and resume, returning the
    /// checkpoint's age in s, or why it refused). Logs the outcome (a warm start and a refusal
    /// as warnings, a first start without a checkpoint as information) and returns the start
    /// kind; later calls return it and do nothing.
    pub fn start<E: core::fmt::Display>(
        &mut self,
        t_ns: i64,
        resume: impl FnOnce(&T) -> Result<f64, E>,
    ) -> StartKind {
        if let Some(kind) = self.start {
            return kind;
        }
        let path = self.path.display().to_string();
        let kind = match self.load() {
            Ok(None) => {
                tracing::info!(t_ns, path, "cold start: no checkpoint");
                StartKind::ColdNoCheckpoint
            }
            Ok(Some(stored)) => match resume(&stored.payload) {
                // At the warning's level: a warm start follows a fault, which the default
                // log shows.
                Ok(age_s) => {
                    tracing::warn!(
                        t_ns,
                        checkpoint_t_ns = stored.header.t_valid_ns,
                        age_s,
                        producer = format!("{:016x}", stored.header.producer_instance_id),
                        "warm start from the checkpoint"
                    );
                    StartKind::Warm
                }
                Err(reason) => {
                    tracing::warn!(
                        t_ns,
                        checkpoint_t_ns = stored.header.t_valid_ns,
                        %reason,
                        "cold start: checkpoint refused"
                    );
                    StartKind::ColdCheckpointRefused
                }
            },
            Err(reason) => {
                tracing::warn!(t_ns, %reason, "cold start: checkpoint refused");
                StartKind::ColdCheckpointRefused
            }
        };
        self.start = Some(kind);
        kind
    }

    /// The health report of the store: the start kind and the counts.
    pub fn report(&self) -> StateReport {
        StateReport {
            start: self.start,
            checkpoints_saved: self.saved,
            checkpoint_failures: self.failures,
        }
    }

    /// The store's file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The stored checkpoint, `None` if there is none.
    ///
    /// # Errors
    /// [`StoreError`] for a file that cannot be read or is not a sound checkpoint of `T`.
    pub fn load(&self) -> Result<Option<Stored<T>>, StoreError> {
        match std::fs::read(&self.path) {
            Ok(bytes) => decode(&bytes)
                .map(Some)
                .map_err(|reason| StoreError::Corrupt {
                    path: self.path.clone(),
                    reason,
                }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(StoreError::Io {
                path: self.path.clone(),
                source,
            }),
        }
    }

    /// Publishes `payload` (valid at `t_valid_ns`) on the checkpoint topic and stores it. A
    /// store that fails (full or read-only file system) is counted and logged once per run of
    /// failures; the service goes on.
    ///
    /// # Errors
    /// [`BusError`] if the publication fails.
    pub fn save(
        &mut self,
        t_valid_ns: i64,
        t_published_ns: i64,
        payload: &T,
    ) -> Result<(), BusError> {
        let header = self.publisher.send(t_valid_ns, t_published_ns, payload)?;
        encode(&header, payload, &mut self.buffer);
        match write_atomically(&self.path, &self.buffer) {
            Ok(()) => {
                self.saved += 1;
                if self.failing {
                    self.failing = false;
                    tracing::info!(path = %self.path.display(), "checkpoints stored again");
                }
            }
            Err(e) => {
                self.failures += 1;
                if !self.failing {
                    self.failing = true;
                    tracing::warn!(path = %self.path.display(), %e, "checkpoint not stored");
                }
            }
        }
        Ok(())
    }
}

fn file_len<T: TopicPayload>() -> usize {
    MAGIC.len() + 4 + T::TOPIC.name.len() + 4 + size_of::<SampleHeader>() + size_of::<T>() + 4
}

fn encode<T: TopicPayload + bytemuck::Pod>(header: &SampleHeader, payload: &T, out: &mut Vec<u8>) {
    let topic = T::TOPIC.name.as_bytes();
    out.clear();
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(topic.len() as u32).to_le_bytes());
    out.extend_from_slice(topic);
    out.extend_from_slice(&(size_of::<T>() as u32).to_le_bytes());
    out.extend_from_slice(bytemuck::bytes_of(header));
    out.extend_from_slice(bytemuck::bytes_of(payload));
    let crc = crc32fast::hash(out);
    out.extend_from_slice(&crc.to_le_bytes());
}

fn decode<T: TopicPayload + bytemuck::Pod>(bytes: &[u8]) -> Result<Stored<T>, String> {
    let expected = file_len::<T>();
    if bytes.len() != expected {
        return Err(format!(
            "{} bytes, a checkpoint has {expected}",
            bytes.len()
        ));
    }
    let (body, crc) = bytes.split_at(expected - 4);
    let crc = u32::from_le_bytes(crc.try_into().map_err(|_| "short checksum")?);
    if crc32fast::hash(body) != crc {
        return Err("checksum mismatch".to_string());
    }
    let (magic, rest) = body.split_at(MAGIC.len());
    if magic != MAGIC {
        return Err("not a checkpoint file (magic)".to_string());
    }
    let topic = T::TOPIC.name.as_bytes();
    let (len, rest) = rest.split_at(4);
    let (name, rest) = rest.split_at(topic.len());
    if len != (topic.len() as u32).to_le_bytes() || name != topic {
        return Err(format!(
            "a checkpoint of another topic, not {}",
            T::TOPIC.name
        ));
    }
    let (size, rest) = rest.split_at(4);
    if size != (size_of::<T>() as u32).to_le_bytes() {
        return Err("a payload of another size".to_string());
    }
    let (header, payload) = rest.split_at(size_of::<SampleHeader>());
    Ok(Stored {
        header: bytemuck::pod_read_unaligned(header),
        payload: bytemuck::pod_read_unaligned(payload),
    })
}

/// Writes `bytes` to `path` by a temporary file in the same directory (owner-only) renamed
/// over it.
fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(0o600)
        .open(&tmp)?;
    file.write_all(bytes)?;
    drop(file);
    std::fs::rename(&tmp, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::AttitudeCheckpoint;

    fn sample() -> (SampleHeader, AttitudeCheckpoint) {
        let header = SampleHeader {
            sequence: 7,
            t_valid_ns: 123_456_789,
            t_published_ns: 123_456_999,
            producer_instance_id: 0xfeed_beef,
        };
        let mut payload = AttitudeCheckpoint {
            format_version: ipc_types::CHECKPOINT_FORMAT_VERSION,
            t_ns: 123_456_789,
            ..AttitudeCheckpoint::default()
        };
        payload.covariance[40] = 1.5e-7;
        payload.q_ref_wxyz = [0.5, -0.5, 0.5, -0.5];
        (header, payload)
    }

    #[test]
    fn a_checkpoint_reads_back_as_written() {
        let (header, payload) = sample();
        let mut bytes = Vec::new();
        encode(&header, &payload, &mut bytes);
        assert_eq!(bytes.len(), file_len::<AttitudeCheckpoint>());
        let back: Stored<AttitudeCheckpoint> = decode(&bytes).expect("sound");
        assert_eq!(back, Stored { header, payload });
    }

    /// Every truncation, every single-bit flip and a checkpoint of the other filter are
    /// refused with a reason, never read as a checkpoint.
    #[test]
    fn damaged_or_foreign_files_are_refused() {
        let (header, payload) = sample();
        let mut bytes = Vec::new();
        encode(&header, &payload, &mut bytes);
        for len in 0..bytes.len() {
            assert!(
                decode::<AttitudeCheckpoint>(&bytes[..len]).is_err(),
                "{len}"
            );
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode::<AttitudeCheckpoint>(&longer).is_err());
        for bit in 0..bytes.len() * 8 {
            let mut flipped = bytes.clone();
            flipped[bit / 8] ^= 1 << (bit % 8);
            assert!(decode::<AttitudeCheckpoint>(&flipped).is_err(), "bit {bit}");
        }
        let orbit = ipc_types::OrbitCheckpoint::default();
        let mut other = Vec::new();
        encode(&header, &orbit, &mut other);
        let refused = decode::<AttitudeCheckpoint>(&other).expect_err("another topic");
        assert!(
            refused.contains("bytes") || refused.contains("topic"),
            "{refused}"
        );
    }

    #[test]
    fn atomic_writes_replace_the_file_and_leave_it_owner_only() {
        use std::os::unix::fs::PermissionsExt as _;
        let dir = std::env::temp_dir().join(format!("aods-ckpt-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("x.checkpoint");
        write_atomically(&path, b"first").expect("write");
        write_atomically(&path, b"second").expect("write");
        assert_eq!(std::fs::read(&path).expect("read"), b"second");
        let mode = std::fs::metadata(&path).expect("stat").permissions().mode();
        assert_eq!(mode & 0o077, 0, "mode {mode:o}");
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
