//! Recordings of the AODS bus (docs/bus-contract.md "Recordings"): every sample of a run with
//! its header, in an [MCAP](https://mcap.dev) file, which Foxglove and the other robotics tools
//! open (they list the topics, times and sizes; the payload bytes are ours).
//!
//! - One MCAP channel per topic, named as the iceoryx2 service (`aods/v1/raw/magnetometer`),
//!   message encoding [`MESSAGE_ENCODING`]: the sample's [`SampleHeader`] and payload, field by
//!   field, little-endian ([`ipc_types::record`]); log time = the header's valid time, publish
//!   time = its publication stamp (TAI ns since J2000.0, or `CLOCK_MONOTONIC` in real time).
//! - The first message, on [`INFO_TOPIC`], is the run's [`RunInfo`] as JSON (also written as MCAP
//!   metadata `aods.run` for the tools).
//! - Each step is closed by [`RecordingWriter::end_step`], which ends the MCAP chunk (CRC
//!   included): a recording cut short (its writer killed, a full disk) or damaged is read up to
//!   the last whole chunk before the damage, and [`Recording::damage`] says where and why.
//!
//! No bus and no clock: the caller hands over what it received.

use ipc_types::record::{LeBytes, decode_sample, encode_sample};
use ipc_types::{
    RawGpsFix, RawMagnetometer, RawReading, RawStarTracker, RawSunSensors, SampleHeader,
    TopicPayload,
};
use std::collections::{BTreeMap, BTreeSet};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The MCAP message encoding of every sample channel: header then payload, little-endian,
/// field by field (`ipc_types::record`). Version 1.
pub const MESSAGE_ENCODING: &str = "aods-le-v1";
/// The channel of the run's description, the recording's first message.
pub const INFO_TOPIC: &str = "aods/recording/info";
/// Version of [`RunInfo`] and of the layout of a recording.
pub const FORMAT_VERSION: u32 = 1;

/// What was run, so that a replay runs the same.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunInfo {
    /// [`FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// The `--scenario` argument (a compiled-in name or a file).
    pub scenario: String,
    /// The scenario's text as the run read it (the compiled-in text of a name), so that a
    /// replay flies the recorded parameters even after the built-in scenario changed.
    pub scenario_toml: Option<String>,
    /// The version of `aods` that recorded.
    pub aods_version: String,
    /// The noise seed.
    pub seed: u64,
    /// The scenario's epoch, TAI ns since J2000.0.
    pub epoch_ns: i64,
    /// The run's length, s.
    pub duration_s: f64,
    /// Statistics start, s after the epoch.
    pub convergence_s: f64,
    /// `lockstep` or `realtime xN`.
    pub timing: String,
    /// Real time: the speed-up; `None` in lockstep.
    pub speed: Option<f64>,
}

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created, written or read.
    #[error("{path}: {source}")]
    Io {
        /// The recording.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// The recording.
        path: PathBuf,
        /// What the MCAP library said.
        source: mcap::McapError,
    },
    /// The file is no AODS recording: not MCAP, or its first message is not a [`RunInfo`].
    #[error("{path}: not an AODS recording: {reason}")]
    NotARecording {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// Writes a recording.
pub struct RecordingWriter {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<std::fs::File>>>,
    channels: BTreeMap<&'static str, u16>,
    sequence: u32,
}

impl std::fmt::Debug for RecordingWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingWriter")
            .field("path", &self.path)
            .field("channels", &self.channels)
            .field("sequence", &self.sequence)
            .finish_non_exhaustive()
    }
}

impl RecordingWriter {
    /// Creates `path` (replacing a file there) and writes `info` first.
    pub fn create(path: &Path, info: &RunInfo) -> Result<RecordingWriter, RecordingError> {
        let io = |source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("aods")
            .library(concat!("aods recording ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|source| RecordingError::Mcap {
                path: path.to_path_buf(),
                source,
            })?;
        let mut recording = RecordingWriter {
            path: path.to_path_buf(),
            writer: Some(writer),
            channels: BTreeMap::new(),
            sequence: 0,
        };
        let text = serde_json::to_string(info).map_err(|e| RecordingError::NotARecording {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let metadata: BTreeMap<String, String> = serde_json::from_str(&text)
            .ok()
            .map(|v: BTreeMap<String, serde_json::Value>| {
                v.into_iter().map(|(k, v)| (k, v.to_string())).collect()
            })
            .unwrap_or_default();
        recording.mcap(|w| {
            w.write_metadata(&mcap::records::Metadata {
                name: "aods.run".to_string(),
                metadata,
            })
        })?;
        recording.put(INFO_TOPIC, "json", 0, 0, text.as_bytes())?;
        Ok(recording)
    }

    fn mcap<T>(
        &mut self,
        f: impl FnOnce(&mut mcap::Writer<BufWriter<std::fs::File>>) -> mcap::McapResult<T>,
    ) -> Result<T, RecordingError> {
        let writer = self.writer.as_mut().ok_or_else(|| RecordingError::Mcap {
            path: self.path.clone(),
            source: mcap::McapError::UnexpectedEof,
        })?;
        f(writer).map_err(|source| RecordingError::Mcap {
            path: self.path.clone(),
            source,
        })
    }

    fn put(
        &mut self,
        topic: &'static str,
        encoding: &str,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), RecordingError> {
        let channel_id = match self.channels.get(topic) {
            Some(id) => *id,
            None => {
                let id = self.mcap(|w| w.add_channel(0, topic, encoding, &BTreeMap::new()))?;
                self.channels.insert(topic, id);
                id
            }
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.mcap(|w| w.write_to_known_channel(&header, data))
    }

    /// Appends one sample of `T`'s topic.
    pub fn write<T: TopicPayload + LeBytes>(
        &mut self,
        header: &SampleHeader,
        payload: &T,
    ) -> Result<(), RecordingError> {
        let bytes = encode_sample(header, payload);
        // MCAP times are unsigned: a valid time before J2000.0 is clamped to 0.
        let log_time = u64::try_from(header.t_valid_ns).unwrap_or(0);
        let publish_time = u64::try_from(header.t_published_ns).unwrap_or(0);
        self.put(
            T::TOPIC.name,
            MESSAGE_ENCODING,
            log_time,
            publish_time,
            &bytes,
        )
    }

    /// Ends the step: closes the MCAP chunk and hands it to the file, so that a recording cut
    /// short afterwards still holds this step whole.
    pub fn end_step(&mut self) -> Result<(), RecordingError> {
        self.mcap(|w| w.flush())
    }

    /// Writes the MCAP summary and footer and closes the file.
    pub fn finish(mut self) -> Result<(), RecordingError> {
        self.mcap(|w| w.finish().map(|_| ()))?;
        if let Some(writer) = self.writer.take() {
            let file = writer
                .into_inner()
                .into_inner()
                .map_err(|e| RecordingError::Io {
                    path: self.path.clone(),
                    source: e.into_error(),
                })?;
            file.sync_all().map_err(|source| RecordingError::Io {
                path: self.path.clone(),
                source,
            })?;
        }
        Ok(())
    }
}

/// One recorded message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recorded {
    /// Its channel's topic.
    pub topic: String,
    /// Its bytes ([`MESSAGE_ENCODING`]).
    pub data: Vec<u8>,
}

/// A recording read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// What was run.
    pub info: RunInfo,
    /// Every message after the [`RunInfo`], in file order, up to any damage.
    pub messages: Vec<Recorded>,
    /// Where and why reading stopped early: a cut-short or corrupted file (`None` for a whole
    /// one).
    pub damage: Option<String>,
}

impl Recording {
    /// Reads `path`: every message up to the end, or up to the damage (then named in
    /// [`Recording::damage`]). Refuses a file that is not an AODS recording.
    ///
    /// Each chunk's CRC is checked before any of its messages is taken (mcap's sans-io reader,
    /// `prevalidate_chunk_crcs`), so a corrupted chunk gives no sample at all; and the MCAP
    /// parser runs under `catch_unwind`, so a crafted file (a chunk without a CRC and a record
    /// length past its end) is damage, not a crash.
    pub fn read(path: &Path) -> Result<Recording, RecordingError> {
        let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let read = std::panic::catch_unwind(|| read_messages(&bytes));
        let (messages, damage) = read.unwrap_or_else(|_| {
            (
                Vec::new(),
                Some("the MCAP reader failed on malformed records".to_string()),
            )
        });
        let not_a_recording = |reason: String| RecordingError::NotARecording {
            path: path.to_path_buf(),
            reason,
        };
        let mut messages = messages.into_iter();
        let info: RunInfo = match messages.next() {
            Some(m) if m.topic == INFO_TOPIC => serde_json::from_slice(&m.data)
                .map_err(|e| not_a_recording(format!("its run description: {e}")))?,
            Some(m) => {
                return Err(not_a_recording(format!(
                    "its first message is on {}, not {INFO_TOPIC}",
                    m.topic
                )));
            }
            None => return Err(not_a_recording(damage.unwrap_or("no message".to_string()))),
        };
        if info.format_version != FORMAT_VERSION {
            return Err(not_a_recording(format!(
                "format version {}, this reader knows {FORMAT_VERSION}",
                info.format_version
            )));
        }
        let messages: Vec<Recorded> = messages.collect();
        let damage = damage.map(|d| {
            format!(
                "{}: read up to message {}, then: {d}",
                path.display(),
                messages.len() + 1
            )
        });
        Ok(Recording {
            info,
            messages,
            damage,
        })
    }
    /// The samples of `T`'s topic, in recorded order; a message that does not decode as one
    /// (a wrong length) is left out and counted in the second value.
    pub fn samples<T: TopicPayload + LeBytes>(&self) -> (Vec<(SampleHeader, T)>, usize) {
        let mut undecodable = 0;
        let samples = self
            .messages
            .iter()
            .filter(|m| m.topic == T::TOPIC.name)
            .filter_map(|m| {
                let sample = decode_sample::<T>(&m.data);
                undecodable += usize::from(sample.is_none());
                sample
            })
            .collect();
        (samples, undecodable)
    }

    /// The recorded raw device readings (the simulator's `raw/*` topics), each once, valid at
    /// its sample's `t_valid_ns`: the sun sensors', then the magnetometer's, the star trackers'
    /// and the GPS receiver's, each in recorded order. A reading recorded twice (a restarted
    /// simulator published its step again: same device, same time) is kept once. The second
    /// value counts messages of those topics that do not decode.
    pub fn raw_readings(&self) -> (Vec<RawReading>, usize) {
        let mut seen: BTreeSet<(u8, i64, u8)> = BTreeSet::new();
        let mut out = Vec::new();
        let mut keep = |kind: u8, sub: u8, reading: RawReading| {
            if seen.insert((kind, reading.t_valid_ns(), sub)) {
                out.push(reading);
            }
        };
        let (sun, bad_sun) = self.samples::<RawSunSensors>();
        for (h, p) in sun {
            keep(0, 0, RawReading::Sun(h.t_valid_ns, p));
        }
        let (mag, bad_mag) = self.samples::<RawMagnetometer>();
        for (h, p) in mag {
            keep(1, 0, RawReading::Mag(h.t_valid_ns, p));
        }
        let (trackers, bad_trackers) = self.samples::<RawStarTracker>();
        for (h, p) in trackers {
            keep(2, p.tracker_index, RawReading::StarTracker(h.t_valid_ns, p));
        }
        let (gps, bad_gps) = self.samples::<RawGpsFix>();
        for (h, p) in gps {
            keep(3, 0, RawReading::Gps(h.t_valid_ns, p));
        }
        (out, bad_sun + bad_mag + bad_trackers + bad_gps)
    }
}

/// Every message of `bytes` in file order, and why the reading stopped early, if it did.
fn read_messages(bytes: &[u8]) -> (Vec<Recorded>, Option<String>) {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let options = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(bytes.len());
    let mut reader = LinearReader::new_with_options(options);
    let mut channels: BTreeMap<u16, String> = BTreeMap::new();
    let mut messages = Vec::new();
    let mut rest = bytes;
    // The messages of the chunk being read: kept only once the chunk ended well.
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let n = n.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                match mcap::parse_record(opcode, data) {
                    Ok(mcap::records::Record::Channel(c)) => {
                        channels.insert(c.id, c.topic);
                    }
                    Ok(mcap::records::Record::Message { header, data }) => {
                        let Some(topic) = channels.get(&header.channel_id) else {
                            return (
                                messages,
                                Some(format!(
                                    "a message on unknown channel {}",
                                    header.channel_id
                                )),
                            );
                        };
                        messages.push(Recorded {
                            topic: topic.clone(),
                            data: data.into_owned(),
                        });
                    }
                    Ok(_) => {}
                    Err(e) => return (messages, Some(e.to_string())),
                }
            }
            Err(e) => return (messages, Some(e.to_string())),
        }
    }
    (messages, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{MagVector, Truth};

    fn info() -> RunInfo {
        RunInfo {
            format_version: FORMAT_VERSION,
            scenario: "seam".to_string(),
            scenario_toml: None,
            seed: 7,
            epoch_ns: 830_000_000_000_000_000,
            duration_s: 3.0,
            convergence_s: 0.0,
            timing: "lockstep".to_string(),
            speed: None,
            aods_version: "test".to_string(),
        }
    }

    fn header(k: u64) -> SampleHeader {
        let t = 830_000_000_000_000_000 + k as i64 * 1_000_000_000;
        SampleHeader {
            sequence: k,
            t_valid_ns: t,
            t_published_ns: t,
            producer_instance_id: 9,
        }
    }

    /// Writes 50 steps of a magnetometer sample and a truth each; returns the file's bytes.
    fn fifty_steps(path: &Path) -> Vec<u8> {
        let mut w = RecordingWriter::create(path, &info()).expect("create");
        for k in 0..50 {
            let field = MagVector {
                b_body_nT: [k as f64, f64::from_bits(k + 1), -0.0],
            };
            w.write(&header(k), &field).expect("write");
            w.write(&header(k), &Truth::default()).expect("write");
            w.end_step().expect("end step");
        }
        w.finish().expect("finish");
        std::fs::read(path).expect("read back")
    }

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir().join(format!("aods-recording-{}-{name}.mcap", std::process::id()))
    }

    #[test]
    fn a_recording_reads_back_every_sample_bit_for_bit() {
        let path = temp("whole");
        fifty_steps(&path);
        let recording = Recording::read(&path).expect("read");
        assert_eq!(recording.info, info());
        assert_eq!(recording.damage, None);
        let (fields, bad) = recording.samples::<MagVector>();
        assert_eq!(bad, 0);
        assert_eq!(fields.len(), 50);
        for (k, (h, f)) in fields.iter().enumerate() {
            assert_eq!(*h, header(k as u64));
            assert_eq!(f.b_body_nT[1].to_bits(), k as u64 + 1);
            assert!(f.b_body_nT[2].is_sign_negative());
        }
        assert_eq!(recording.samples::<Truth>().0.len(), 50);
        std::fs::remove_file(&path).expect("clean up");
    }

    #[test]
    fn a_cut_short_or_corrupted_recording_is_read_up_to_the_damage() {
        let path = temp("damaged");
        let whole = fifty_steps(&path);
        // Cut in the middle (a writer killed mid-run: no summary, no footer).
        std::fs::write(&path, &whole[..whole.len() / 2]).expect("cut");
        let cut = Recording::read(&path).expect("a cut recording is read");
        let (fields, _) = cut.samples::<MagVector>();
        assert!(
            (10..50).contains(&fields.len()),
            "{} steps of 50 before the cut",
            fields.len()
        );
        assert!(
            cut.damage
                .as_deref()
                .is_some_and(|d| d.contains("read up to message"))
        );
        // Every sample read is one that was written, in order.
        for (k, (h, _)) in fields.iter().enumerate() {
            assert_eq!(*h, header(k as u64));
        }
        // One byte flipped in the middle of the data: the chunk's CRC refuses it.
        let mut flipped = whole.clone();
        let at = whole.len() / 3;
        flipped[at] ^= 0x40;
        std::fs::write(&path, &flipped).expect("flip");
        let corrupt = Recording::read(&path).expect("a corrupted recording is read");
        let (fields, _) = corrupt.samples::<MagVector>();
        assert!(
            fields.len() < 50,
            "the damaged chunk and what follows are left out"
        );
        let damage = corrupt.damage.expect("the damage is named");
        assert!(
            damage.contains("CRC") || damage.contains("parse"),
            "{damage}"
        );
        // Not a recording at all.
        std::fs::write(&path, b"timeseries").expect("garbage");
        let refused = Recording::read(&path).expect_err("refused");
        assert!(
            refused.to_string().contains("not an AODS recording"),
            "{refused}"
        );
        std::fs::remove_file(&path).expect("clean up");
    }
}
