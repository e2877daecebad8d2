//! The star trackers' serial frame (docs/devices.md "Star trackers"): both trackers share one
//! line, each solution one frame.
//!
//! ```text
//! offset size  field
//!  0     2     sync 0xEB 0x90
//!  2     1     payload length, 34
//!  3     1     tracker index (0 frame, 1 boom)
//!  4     1     valid (1 a solution, 0 none)
//!  5     32    q_body_from_eci [w, x, y, z], 4 x f64 little-endian
//! 37     2     CRC-16/CCITT-FALSE of bytes 2..37 (length and payload), little-endian
//! ```
//!
//! Binary `f64`s round-trip bit for bit. [`TrackerStream`] finds frames in a byte stream
//! across reads and resynchronises after garbage or a bad frame, one byte at a time.

use ipc_types::RawStarTracker;

/// The two sync bytes that start a frame.
pub const SYNC: [u8; 2] = [0xEB, 0x90];
/// The payload length byte: index, valid, four `f64`.
pub const PAYLOAD_LEN: u8 = 34;
/// A whole frame: sync, length, payload, CRC.
pub const FRAME_LEN: usize = 2 + 1 + PAYLOAD_LEN as usize + 2;
/// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR; the `crc`
/// catalogue's `CRC_16_IBM_3740`), check value 0x29B1.
pub const CRC16: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

/// Why bytes or a frame were refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// Bytes outside any frame; one per run.
    #[error("garbage between frames")]
    Garbage,
    /// Sync found, but the length byte is not [`PAYLOAD_LEN`].
    #[error("frame length {0}, expected {PAYLOAD_LEN}")]
    Length(u8),
    /// The CRC does not match (a corrupted or truncated frame).
    #[error("CRC {found:04X}, computed {computed:04X}")]
    Crc {
        /// The frame's CRC.
        found: u16,
        /// The CRC of its bytes.
        computed: u16,
    },
    /// The CRC matches but a field is invalid (valid not 0 or 1, a non-finite number).
    #[error("field {0}")]
    Field(&'static str),
}

/// The frame of one tracker solution.
pub fn encode(st: &RawStarTracker) -> [u8; FRAME_LEN] {
    let mut frame = [0u8; FRAME_LEN];
    frame[..2].copy_from_slice(&SYNC);
    frame[2] = PAYLOAD_LEN;
    frame[3] = st.tracker_index;
    frame[4] = st.valid;
    for (k, q) in st.q_body_from_eci_wxyz.iter().enumerate() {
        frame[5 + 8 * k..13 + 8 * k].copy_from_slice(&q.to_le_bytes());
    }
    let crc = CRC16.checksum(&frame[2..FRAME_LEN - 2]);
    frame[FRAME_LEN - 2..].copy_from_slice(&crc.to_le_bytes());
    frame
}

/// Decodes a whole frame (sync and length already found).
///
/// # Errors
/// [`FrameError::Length`], [`FrameError::Crc`] or [`FrameError::Field`].
pub fn decode(frame: &[u8; FRAME_LEN]) -> Result<RawStarTracker, FrameError> {
    if frame[2] != PAYLOAD_LEN {
        return Err(FrameError::Length(frame[2]));
    }
    let found = u16::from_le_bytes([frame[FRAME_LEN - 2], frame[FRAME_LEN - 1]]);
    let computed = CRC16.checksum(&frame[2..FRAME_LEN - 2]);
    if found != computed {
        return Err(FrameError::Crc { found, computed });
    }
    let valid = frame[4];
    if valid > 1 {
        return Err(FrameError::Field("valid"));
    }
    let mut q = [0.0; 4];
    for (k, c) in q.iter_mut().enumerate() {
        let mut bytes = [0u8; 8];
        bytes.copy_from_slice(&frame[5 + 8 * k..13 + 8 * k]);
        *c = f64::from_le_bytes(bytes);
    }
    if !q.iter().all(|c| c.is_finite()) {
        return Err(FrameError::Field("quaternion"));
    }
    Ok(RawStarTracker {
        tracker_index: frame[3],
        valid,
        q_body_from_eci_wxyz: q,
    })
}

/// Finds frames in a serial byte stream across any number of reads, with a fixed buffer (no
/// allocation). A byte that cannot start a frame is dropped; a frame whose length or CRC is
/// bad is reported and only its first byte dropped, so a good frame inside it is still found.
/// Each refusal is reported once: a bad frame, or a run of dropped bytes outside any reported
/// frame (the bytes of a bad frame are not reported again as garbage).
#[derive(Debug, Clone)]
pub struct TrackerStream {
    buf: [u8; FRAME_LEN],
    len: usize,
    /// Inside a run of garbage already reported.
    in_garbage: bool,
    /// Bytes still to drop silently: the rest of a bad frame already reported.
    quiet: usize,
    dropped_bytes: u64,
}

impl Default for TrackerStream {
    fn default() -> Self {
        Self::new()
    }
}

impl TrackerStream {
    /// An empty stream.
    pub fn new() -> TrackerStream {
        TrackerStream {
            buf: [0; FRAME_LEN],
            len: 0,
            in_garbage: false,
            quiet: 0,
            dropped_bytes: 0,
        }
    }

    /// Forgets a partial frame (the line ended); `true` if there was one, which the caller
    /// counts as refused.
    pub fn reset(&mut self) -> bool {
        let partial = self.len > 0;
        self.len = 0;
        self.in_garbage = false;
        self.quiet = 0;
        partial
    }

    /// Bytes dropped since start (garbage and the bytes of bad frames).
    pub fn dropped_bytes(&self) -> u64 {
        self.dropped_bytes
    }

    /// Feeds `bytes`; `on_frame` gets each decoded solution or refusal, in stream order.
    pub fn push(
        &mut self,
        bytes: &[u8],
        mut on_frame: impl FnMut(Result<RawStarTracker, FrameError>),
    ) {
        for &b in bytes {
            self.buf[self.len] = b;
            self.len += 1;
            self.scan(&mut on_frame);
        }
    }

    /// Consumes what the buffer holds: frames, refusals, dropped bytes.
    fn scan(&mut self, on: &mut impl FnMut(Result<RawStarTracker, FrameError>)) {
        while self.len > 0 {
            let sync_ok = self.buf[0] == SYNC[0] && (self.len < 2 || self.buf[1] == SYNC[1]);
            if !sync_ok {
                self.drop_garbage(on);
                continue;
            }
            if self.len >= 3 && self.buf[2] != PAYLOAD_LEN {
                self.refuse(Err(FrameError::Length(self.buf[2])), FRAME_LEN, on);
                continue;
            }
            if self.len < FRAME_LEN {
                return;
            }
            match decode(&self.buf) {
                Ok(st) => {
                    self.len = 0;
                    self.in_garbage = false;
                    self.quiet = 0;
                    on(Ok(st));
                }
                Err(e) => self.refuse(Err(e), FRAME_LEN, on),
            }
        }
    }

    /// Drops the first byte as garbage, reporting the start of a new run.
    fn drop_garbage(&mut self, on: &mut impl FnMut(Result<RawStarTracker, FrameError>)) {
        if self.quiet > 0 {
            self.quiet -= 1;
        } else if !self.in_garbage {
            self.in_garbage = true;
            on(Err(FrameError::Garbage));
        }
        self.shift();
    }

    /// Reports a bad frame of `span` bytes and drops its first byte; the next `span - 1`
    /// dropped bytes are part of it and not reported again (a bad length byte is taken as a
    /// corrupted frame of the one length there is).
    fn refuse(
        &mut self,
        error: Result<RawStarTracker, FrameError>,
        span: usize,
        on: &mut impl FnMut(Result<RawStarTracker, FrameError>),
    ) {
        on(error);
        self.in_garbage = false;
        self.quiet = span - 1;
        self.shift();
    }

    fn shift(&mut self) {
        self.buf.copy_within(1..self.len, 0);
        self.len -= 1;
        self.dropped_bytes += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solution(index: u8) -> RawStarTracker {
        RawStarTracker {
            tracker_index: index,
            valid: 1,
            q_body_from_eci_wxyz: [0.8, 0.4, -0.2, 0.4 + f64::EPSILON],
        }
    }

    fn collect(
        stream: &mut TrackerStream,
        bytes: &[u8],
    ) -> Vec<Result<RawStarTracker, FrameError>> {
        let mut out = Vec::new();
        stream.push(bytes, |r| out.push(r));
        out
    }

    /// The check value of the CRC catalogue (Greg Cook's "Catalogue of parametrised CRC
    /// algorithms", CRC-16/IBM-3740 alias CRC-16/CCITT-FALSE): "123456789" -> 0x29B1.
    #[test]
    fn crc_is_ccitt_false() {
        assert_eq!(CRC16.checksum(b"123456789"), 0x29B1);
    }

    #[test]
    fn a_frame_round_trips_bit_for_bit() {
        let frame = encode(&solution(1));
        assert_eq!(frame.len(), 39);
        assert_eq!(&frame[..3], &[0xEB, 0x90, 34]);
        let back = decode(&frame).expect("a good frame");
        assert_eq!(back, solution(1));
        assert_eq!(
            back.q_body_from_eci_wxyz.map(f64::to_bits),
            solution(1).q_body_from_eci_wxyz.map(f64::to_bits)
        );
    }

    #[test]
    fn bad_fields_are_refused_behind_a_good_crc() {
        let mut st = solution(0);
        st.valid = 2;
        assert_eq!(decode(&encode(&st)), Err(FrameError::Field("valid")));
        st.valid = 1;
        st.q_body_from_eci_wxyz[2] = f64::NAN;
        assert_eq!(decode(&encode(&st)), Err(FrameError::Field("quaternion")));
    }

    #[test]
    fn the_stream_resynchronises_and_reports_each_fault_once() {
        let good = encode(&solution(0));
        let mut corrupted = encode(&solution(1));
        corrupted[FRAME_LEN - 1] ^= 0x01;
        let mut bad_length = encode(&solution(1));
        bad_length[2] = 33;
        let mut bytes = Vec::new();
        bytes.extend_from_slice(b"noise"); // garbage
        bytes.extend_from_slice(&good);
        bytes.extend_from_slice(&corrupted); // CRC
        bytes.extend_from_slice(&good[..20]); // truncated: CRC over the next frame's bytes
        bytes.extend_from_slice(&good);
        bytes.extend_from_slice(&bad_length); // length
        bytes.extend_from_slice(&[0xEB, 0xEB, 0x00]); // garbage, with a false sync start
        bytes.extend_from_slice(&good);
        let mut stream = TrackerStream::new();
        // In ragged reads of 7 bytes.
        let mut out = Vec::new();
        for chunk in bytes.chunks(7) {
            stream.push(chunk, |r| out.push(r));
        }
        let good_frames = out.iter().filter(|r| r.is_ok()).count();
        let errors: Vec<FrameError> = out.iter().filter_map(|r| r.err()).collect();
        assert_eq!(good_frames, 3, "{out:?}");
        assert_eq!(errors.len(), 5, "{errors:?}");
        assert_eq!(errors[0], FrameError::Garbage);
        assert!(matches!(errors[1], FrameError::Crc { .. }));
        assert!(matches!(errors[2], FrameError::Crc { .. }));
        assert_eq!(errors[3], FrameError::Length(33));
        assert_eq!(errors[4], FrameError::Garbage);
        let expected_dropped = 5 + FRAME_LEN + 20 + FRAME_LEN + 3;
        assert_eq!(stream.dropped_bytes(), expected_dropped as u64);
    }

    #[test]
    fn a_reset_forgets_a_partial_frame() {
        let good = encode(&solution(0));
        let mut stream = TrackerStream::new();
        assert!(collect(&mut stream, &good[..10]).is_empty());
        assert!(stream.reset());
        assert!(!stream.reset());
        let out = collect(&mut stream, &good);
        assert_eq!(out, vec![Ok(solution(0))]);
    }
}
