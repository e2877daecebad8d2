//! The GPS receiver's serial output, NMEA 0183 (docs/devices.md "GPS receiver").
//!
//! A sentence is `$<address>,<fields>*hh<CR><LF>`, `hh` the XOR of every byte between `$` and
//! `*` in two hex digits. The receiver sends per fix, in this order:
//!
//! - `GGA` (fix data) and `RMC` (recommended minimum), decoded by the `nmea` crate after our
//!   own framing and checksum check; they carry no ECEF velocity, so they only report the
//!   receiver's state ([`GgaStatus`], [`RmcStatus`]);
//! - `$PAOD,PV`, our proprietary position-velocity sentence (manufacturer code `AOD`, as
//!   u-blox's `$PUBX` or NovAtel's `BESTXYZA`): status, GPS time, ECEF position and velocity,
//!   the [`RawGpsFix`] itself.
//!
//! Other well-formed sentences (`GSV`, `GSA`, ...) are [`Sentence::Other`]: accepted, unused.
//! [`NmeaStream`] cuts a byte stream into sentences across reads and reports every refusal
//! (garbage, a truncated or overlong sentence, a checksum or field error) once.

use astro::frames::ecef_to_geodetic;
use astro::time::Epoch;
use ipc_types::RawGpsFix;
use nalgebra::Vector3;
use std::fmt::Write as _;

/// Longest sentence accepted, `$` to the checksum, in bytes. NMEA 0183 allows 82 with the
/// line end; proprietary sentences are longer (u-blox `$PUBX,00` about 110), our `$PAOD,PV`
/// at most 110 (docs/devices.md).
pub const SENTENCE_MAX: usize = 128;

/// The address field of our position-velocity sentence.
pub const PV_ADDRESS: &str = "PAOD";
/// The message id that follows [`PV_ADDRESS`].
pub const PV_MESSAGE: &str = "PV";

/// Why a sentence (or stretch of bytes) was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum NmeaError {
    /// Bytes outside any sentence (line noise, a receiver's binary output); one per run.
    #[error("garbage between sentences")]
    Garbage,
    /// A sentence cut short: a new `$` arrived before its line end.
    #[error("sentence cut short")]
    Truncated,
    /// Longer than [`SENTENCE_MAX`] without a line end.
    #[error("sentence longer than {SENTENCE_MAX} bytes")]
    TooLong,
    /// Not printable ASCII, or not `$...*hh`.
    #[error("not a sentence ($...*hh)")]
    Malformed,
    /// The checksum does not match.
    #[error("checksum {found:02X}, computed {computed:02X}")]
    Checksum {
        /// The sentence's `hh`.
        found: u8,
        /// The XOR of its bytes.
        computed: u8,
    },
    /// A field is missing or not what its sentence defines; names the field.
    #[error("field {0}")]
    Field(&'static str),
}

/// What a GGA sentence says of the receiver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GgaStatus {
    /// Fix quality 1..5 (GPS, DGPS, PPS, RTK, float RTK); 0, 6, 7, 8 are no usable fix.
    pub fix_valid: bool,
    /// Satellites in use, when given.
    pub satellites: Option<u32>,
    /// Geodetic latitude, deg (north positive), when given.
    pub latitude_deg: Option<f64>,
    /// Longitude, deg (east positive), when given.
    pub longitude_deg: Option<f64>,
}

/// What an RMC sentence says of the receiver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RmcStatus {
    /// Status `A` (or `D`): a valid fix; `V`: warning.
    pub fix_valid: bool,
    /// Geodetic latitude, deg (north positive), when given.
    pub latitude_deg: Option<f64>,
    /// Longitude, deg (east positive), when given.
    pub longitude_deg: Option<f64>,
}

/// One decoded sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sentence {
    /// `--GGA`.
    Gga(GgaStatus),
    /// `--RMC`.
    Rmc(RmcStatus),
    /// `$PAOD,PV`: the fix.
    Pv(RawGpsFix),
    /// Any other well-formed, checksummed sentence.
    Other,
}

/// The NMEA checksum of `body`, the bytes between `$` and `*`: their XOR.
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0, |c, b| c ^ b)
}

/// Splits `$body*hh` into `body` after checking the framing and the checksum.
fn checked_body(line: &[u8]) -> Result<&str, NmeaError> {
    if !line.iter().all(|b| (0x20..0x7f).contains(b)) {
        return Err(NmeaError::Malformed);
    }
    let text = std::str::from_utf8(line).map_err(|_| NmeaError::Malformed)?;
    let rest = text.strip_prefix('$').ok_or(NmeaError::Malformed)?;
    let (body, hex) = rest.rsplit_once('*').ok_or(NmeaError::Malformed)?;
    if hex.len() != 2 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(NmeaError::Malformed);
    }
    let found = u8::from_str_radix(hex, 16).map_err(|_| NmeaError::Malformed)?;
    let computed = checksum(body.as_bytes());
    if found != computed {
        return Err(NmeaError::Checksum { found, computed });
    }
    Ok(body)
}

/// Decodes one sentence, `$` to the checksum, without its line end.
///
/// # Errors
/// [`NmeaError::Malformed`], [`NmeaError::Checksum`] or [`NmeaError::Field`].
pub fn decode(line: &[u8]) -> Result<Sentence, NmeaError> {
    let body = checked_body(line)?;
    let address = body.split(',').next().unwrap_or("");
    if address == PV_ADDRESS {
        return decode_pv(body).map(Sentence::Pv);
    }
    let kind = address.get(2..).filter(|_| address.len() == 5);
    match kind {
        Some("GGA") | Some("RMC") => decode_standard(line),
        _ => Ok(Sentence::Other),
    }
}

/// GGA and RMC through the `nmea` crate (which checks the checksum again).
fn decode_standard(line: &[u8]) -> Result<Sentence, NmeaError> {
    let text = std::str::from_utf8(line).map_err(|_| NmeaError::Malformed)?;
    match ::nmea::parse_str(text) {
        Ok(::nmea::ParseResult::GGA(g)) => Ok(Sentence::Gga(GgaStatus {
            fix_valid: g.fix_type.is_some_and(|f| f.is_valid()),
            satellites: g.fix_satellites,
            latitude_deg: g.latitude,
            longitude_deg: g.longitude,
        })),
        Ok(::nmea::ParseResult::RMC(r)) => Ok(Sentence::Rmc(RmcStatus {
            fix_valid: r.status_of_fix != ::nmea::sentences::rmc::RmcStatusOfFix::Invalid,
            latitude_deg: r.lat,
            longitude_deg: r.lon,
        })),
        Ok(_) => Ok(Sentence::Other),
        Err(_) => Err(NmeaError::Field("GGA/RMC fields")),
    }
}

/// `PAOD,PV,<A|V>,<gps_time_s>,<x_m>,<y_m>,<z_m>,<vx_m_s>,<vy_m_s>,<vz_m_s>` (docs/devices.md).
fn decode_pv(body: &str) -> Result<RawGpsFix, NmeaError> {
    let mut fields = body.split(',');
    let _address = fields.next();
    if fields.next() != Some(PV_MESSAGE) {
        return Err(NmeaError::Field("PV message id"));
    }
    let valid = match fields.next() {
        Some("A") => true,
        Some("V") => false,
        _ => return Err(NmeaError::Field("PV status")),
    };
    let mut numbers = [0.0; 7];
    const NAMES: [&str; 7] = [
        "PV gps_time_s",
        "PV x_m",
        "PV y_m",
        "PV z_m",
        "PV vx_m_s",
        "PV vy_m_s",
        "PV vz_m_s",
    ];
    for (value, name) in numbers.iter_mut().zip(NAMES) {
        let field = fields.next().ok_or(NmeaError::Field(name))?;
        *value = match (crate::decimal(field), valid) {
            (Some(v), _) => v,
            // Without a fix a receiver leaves the numbers empty.
            (None, false) if field.is_empty() => 0.0,
            (None, _) => return Err(NmeaError::Field(name)),
        };
    }
    if fields.next().is_some() {
        return Err(NmeaError::Field("PV field count"));
    }
    let [t, x, y, z, vx, vy, vz] = numbers;
    Ok(RawGpsFix {
        valid: u8::from(valid),
        r_ecef_m: [x, y, z],
        v_ecef_m_s: [vx, vy, vz],
        gps_time_s: t,
    })
}

/// Appends `$body*hh\r\n` to `out`.
pub fn frame_sentence(body: &str, out: &mut String) {
    let _ = write!(out, "${body}*{:02X}\r\n", checksum(body.as_bytes()));
}

/// Appends the `$PAOD,PV` sentence of `fix`: GPS time to the millisecond, position to the
/// millimetre, velocity to 0.1 mm/s (docs/devices.md). Decimal text with these resolutions is
/// not bit-exact: [`decode`] gives the nearest `f64` of the printed value.
pub fn encode_pv(fix: &RawGpsFix, out: &mut String) {
    let status = if fix.valid == 1 { 'A' } else { 'V' };
    let [x, y, z] = fix.r_ecef_m;
    let [vx, vy, vz] = fix.v_ecef_m_s;
    let body = format!(
        "{PV_ADDRESS},{PV_MESSAGE},{status},{:.3},{x:.3},{y:.3},{z:.3},{vx:.4},{vy:.4},{vz:.4}",
        fix.gps_time_s
    );
    frame_sentence(&body, out);
}

/// Geodetic latitude and longitude (rad), height (m) and the UTC reading of a fix.
struct FixGeometry {
    lat: f64,
    lon: f64,
    height_m: f64,
    utc: astro::time::UtcCalendar,
}

fn geometry(fix: &RawGpsFix) -> FixGeometry {
    let (lat, lon, height_m) = ecef_to_geodetic(&Vector3::from(fix.r_ecef_m));
    FixGeometry {
        lat,
        lon,
        height_m,
        utc: Epoch::from_gps_seconds(fix.gps_time_s).to_utc_calendar(),
    }
}

/// `ddmm.mmmmm,N` or `dddmm.mmmmm,E` of an angle in radians.
fn degrees_minutes(angle_rad: f64, degree_digits: usize, hemispheres: [char; 2]) -> String {
    let deg = angle_rad.to_degrees();
    let hemisphere = if deg < 0.0 {
        hemispheres[1]
    } else {
        hemispheres[0]
    };
    let abs = deg.abs();
    let whole = abs.trunc();
    let minutes = (abs - whole) * 60.0;
    // Rounded minutes of 60.00000 carry into the degrees.
    let (whole, minutes) = if format!("{minutes:.5}").starts_with("60") {
        (whole + 1.0, 0.0)
    } else {
        (whole, minutes)
    };
    format!(
        "{:0width$}{minutes:08.5},{hemisphere}",
        whole as u32,
        width = degree_digits
    )
}

fn utc_hms(utc: &astro::time::UtcCalendar) -> String {
    let centis = utc.nanosecond / 10_000_000;
    format!(
        "{:02}{:02}{:02}.{centis:02}",
        utc.hour, utc.minute, utc.second
    )
}

/// Appends the GGA sentence of `fix` (talker `GP`; 8 satellites, HDOP 1.0, WGS-84 height,
/// geoid separation 0: the emulated receiver's constant status).
pub fn encode_gga(fix: &RawGpsFix, out: &mut String) {
    let g = geometry(fix);
    let quality = if fix.valid == 1 { 1 } else { 0 };
    let body = format!(
        "GPGGA,{},{},{},{quality},08,1.0,{:.1},M,0.0,M,,",
        utc_hms(&g.utc),
        degrees_minutes(g.lat, 2, ['N', 'S']),
        degrees_minutes(g.lon, 3, ['E', 'W']),
        g.height_m
    );
    frame_sentence(&body, out);
}

/// Appends the RMC sentence of `fix`: speed over ground (knots) and track (deg true) from the
/// ECEF velocity's local horizontal part.
pub fn encode_rmc(fix: &RawGpsFix, out: &mut String) {
    let g = geometry(fix);
    let (slat, clat) = g.lat.sin_cos();
    let (slon, clon) = g.lon.sin_cos();
    let v = Vector3::from(fix.v_ecef_m_s);
    let east = Vector3::new(-slon, clon, 0.0).dot(&v);
    let north = Vector3::new(-slat * clon, -slat * slon, clat).dot(&v);
    let knots = east.hypot(north) * 3600.0 / 1852.0;
    let track = east.atan2(north).to_degrees().rem_euclid(360.0);
    let status = if fix.valid == 1 { 'A' } else { 'V' };
    let body = format!(
        "GPRMC,{},{status},{},{},{knots:.1},{track:.1},{:02}{:02}{:02},,,A",
        utc_hms(&g.utc),
        degrees_minutes(g.lat, 2, ['N', 'S']),
        degrees_minutes(g.lon, 3, ['E', 'W']),
        g.utc.day,
        g.utc.month,
        g.utc.year.rem_euclid(100)
    );
    frame_sentence(&body, out);
}

/// Appends what the receiver sends for one fix: GGA, RMC, then `$PAOD,PV`.
pub fn encode_fix(fix: &RawGpsFix, out: &mut String) {
    encode_gga(fix, out);
    encode_rmc(fix, out);
    encode_pv(fix, out);
}

/// Where [`NmeaStream`] is between bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// Between sentences.
    Idle,
    /// Between sentences, inside a run of garbage already reported.
    Garbage,
    /// Inside a sentence.
    Sentence,
    /// Skipping the rest of an overlong sentence, already reported.
    Skipping,
}

/// Cuts a serial byte stream into sentences, across any number of reads (a sentence may
/// arrive in pieces), with a fixed buffer (no allocation). Every complete sentence is decoded
/// and handed on; every refusal is handed on once: a run of garbage between sentences, a
/// sentence cut short by the next `$`, an overlong one, a bad checksum or field.
#[derive(Debug, Clone)]
pub struct NmeaStream {
    buf: [u8; SENTENCE_MAX],
    len: usize,
    state: State,
    dropped_bytes: u64,
}

impl Default for NmeaStream {
    fn default() -> Self {
        Self::new()
    }
}

impl NmeaStream {
    /// An empty stream, between sentences.
    pub fn new() -> NmeaStream {
        NmeaStream {
            buf: [0; SENTENCE_MAX],
            len: 0,
            state: State::Idle,
            dropped_bytes: 0,
        }
    }

    /// Forgets a partial sentence (the line ended); `true` if there was one, which the caller
    /// counts as truncated.
    pub fn reset(&mut self) -> bool {
        let partial = self.state == State::Sentence;
        self.len = 0;
        self.state = State::Idle;
        partial
    }

    /// Bytes dropped outside sentences since start (garbage and overlong remainders).
    pub fn dropped_bytes(&self) -> u64 {
        self.dropped_bytes
    }

    /// Feeds `bytes`; `on_sentence` gets each decoded sentence or refusal, in stream order.
    pub fn push(&mut self, bytes: &[u8], mut on_sentence: impl FnMut(Result<Sentence, NmeaError>)) {
        for &b in bytes {
            self.byte(b, &mut on_sentence);
        }
    }

    fn byte(&mut self, b: u8, on: &mut impl FnMut(Result<Sentence, NmeaError>)) {
        let line_end = b == b'\r' || b == b'\n';
        match (self.state, b) {
            (State::Sentence, b'$') => {
                on(Err(NmeaError::Truncated));
                self.start();
            }
            (_, b'$') => self.start(),
            (State::Sentence, _) if line_end => {
                self.state = State::Idle;
                on(decode(&self.buf[..self.len]));
            }
            (State::Sentence, _) if self.len == SENTENCE_MAX => {
                self.state = State::Skipping;
                self.dropped_bytes += 1;
                on(Err(NmeaError::TooLong));
            }
            (State::Sentence, _) => {
                self.buf[self.len] = b;
                self.len += 1;
            }
            (_, _) if line_end => {
                if self.state == State::Skipping {
                    self.state = State::Idle;
                }
            }
            (State::Idle, _) => {
                self.state = State::Garbage;
                self.dropped_bytes += 1;
                on(Err(NmeaError::Garbage));
            }
            (State::Garbage | State::Skipping, _) => self.dropped_bytes += 1,
        }
    }

    fn start(&mut self) {
        self.buf[0] = b'$';
        self.len = 1;
        self.state = State::Sentence;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The classic GGA and RMC examples of the NMEA 0183 literature (D. DePriest, "NMEA data",
    /// gpsinformation.org, quoted by most receiver manuals): 12:35:19 UTC, 48 deg 07.038' N,
    /// 11 deg 31.000' E, fix quality 1, 8 satellites.
    const GGA_DEPRIEST: &str = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
    const RMC_DEPRIEST: &str =
        "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A";
    /// u-blox's proprietary position sentence, from its receiver protocol specification's
    /// `PUBX,00` example: a proprietary sentence is checksummed as any other.
    const PUBX_00_UBLOX: &str = "$PUBX,00,081350.00,4717.113210,N,00833.915187,E,546.589,G3,2.1,2.0,0.007,77.52,0.007,,0.92,1.19,0.77,9,0,0*5F";

    fn fix() -> RawGpsFix {
        RawGpsFix {
            valid: 1,
            r_ecef_m: [-2_715_913.123, 4_012_345.678, -5_470_001.001],
            v_ecef_m_s: [5_123.456_7, 2_345.678_9, -4_321.012_3],
            gps_time_s: 1_458_000_018.0,
        }
    }

    fn collect(stream: &mut NmeaStream, bytes: &[u8]) -> Vec<Result<Sentence, NmeaError>> {
        let mut out = Vec::new();
        stream.push(bytes, |s| out.push(s));
        out
    }

    #[test]
    fn published_sentences_pass_the_checksum_and_decode() {
        match decode(GGA_DEPRIEST.as_bytes()) {
            Ok(Sentence::Gga(g)) => {
                assert!(g.fix_valid);
                assert_eq!(g.satellites, Some(8));
                let lat = g.latitude_deg.expect("latitude");
                assert!((lat - (48.0 + 7.038 / 60.0)).abs() < 1e-9, "{lat}");
            }
            other => panic!("{other:?}"),
        }
        match decode(RMC_DEPRIEST.as_bytes()) {
            Ok(Sentence::Rmc(r)) => {
                assert!(r.fix_valid);
                let lon = r.longitude_deg.expect("longitude");
                assert!((lon - (11.0 + 31.0 / 60.0)).abs() < 1e-9, "{lon}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(decode(PUBX_00_UBLOX.as_bytes()), Ok(Sentence::Other));
    }

    #[test]
    fn one_changed_character_fails_the_checksum() {
        let garbled = GGA_DEPRIEST.replace("4807.038", "4807.039");
        assert_eq!(
            decode(garbled.as_bytes()),
            Err(NmeaError::Checksum {
                found: 0x47,
                computed: 0x46
            })
        );
        assert_eq!(
            decode(b"$GPGGA,123519*4"),
            Err(NmeaError::Malformed),
            "one hex digit"
        );
        assert_eq!(decode(b"GPGGA,1*47"), Err(NmeaError::Malformed));
        assert_eq!(decode(b"$GPGGA,\x01*01"), Err(NmeaError::Malformed));
    }

    #[test]
    fn the_pv_sentence_round_trips_to_its_printed_resolution() {
        let mut text = String::new();
        encode_pv(&fix(), &mut text);
        assert!(text.len() <= SENTENCE_MAX + 2, "{text}");
        assert!(
            text.starts_with("$PAOD,PV,A,1458000018.000,-2715913.123,"),
            "{text}"
        );
        let line = text.trim_end().as_bytes();
        let Ok(Sentence::Pv(back)) = decode(line) else {
            panic!("{text}")
        };
        // These values are already on the printed grid: the decimal text gives them back
        // bit for bit. Off-grid values come back to within half a quantum.
        assert_eq!(back, fix());
        let mut off_grid = fix();
        off_grid.r_ecef_m[0] += 1.23e-4;
        off_grid.v_ecef_m_s[2] += 4.4e-5;
        let mut text = String::new();
        encode_pv(&off_grid, &mut text);
        let Ok(Sentence::Pv(back)) = decode(text.trim_end().as_bytes()) else {
            panic!("{text}")
        };
        assert!((back.r_ecef_m[0] - off_grid.r_ecef_m[0]).abs() <= 0.5e-3);
        assert!((back.v_ecef_m_s[2] - off_grid.v_ecef_m_s[2]).abs() <= 0.5e-4);
        assert_ne!(back, off_grid);
    }

    #[test]
    fn pv_fields_are_checked() {
        let cases = [
            ("PAOD,PV,A,1,2,3,4,5,6", "PV vz_m_s"),
            ("PAOD,PV,A,1,2,3,4,5,6,7,8", "PV field count"),
            ("PAOD,PV,X,1,2,3,4,5,6,7", "PV status"),
            ("PAOD,XY,A,1,2,3,4,5,6,7", "PV message id"),
            ("PAOD,PV,A,1,nan,3,4,5,6,7", "PV x_m"),
            ("PAOD,PV,A,1,2,3,4,5,,7", "PV vy_m_s"),
        ];
        for (body, field) in cases {
            let mut text = String::new();
            frame_sentence(body, &mut text);
            assert_eq!(
                decode(text.trim_end().as_bytes()),
                Err(NmeaError::Field(field)),
                "{body}"
            );
        }
        // No fix: empty numbers are allowed and the fix is marked invalid.
        let mut text = String::new();
        frame_sentence("PAOD,PV,V,1458000018.000,,,,,,", &mut text);
        let Ok(Sentence::Pv(f)) = decode(text.trim_end().as_bytes()) else {
            panic!("{text}")
        };
        assert_eq!(
            (f.valid, f.gps_time_s, f.r_ecef_m),
            (0, 1_458_000_018.0, [0.0; 3])
        );
    }

    #[test]
    fn gga_and_rmc_of_a_fix_decode_with_the_nmea_crate() {
        let mut text = String::new();
        encode_fix(&fix(), &mut text);
        let mut stream = NmeaStream::new();
        let out = collect(&mut stream, text.as_bytes());
        assert_eq!(out.len(), 3, "{text}");
        let (lat, lon, _) = ecef_to_geodetic(&Vector3::from(fix().r_ecef_m));
        match out[0] {
            Ok(Sentence::Gga(g)) => {
                assert!(g.fix_valid);
                let got = g.latitude_deg.expect("latitude");
                assert!((got - lat.to_degrees()).abs() < 1e-6, "{got} {text}");
            }
            ref other => panic!("{other:?} {text}"),
        }
        match out[1] {
            Ok(Sentence::Rmc(r)) => {
                let got = r.longitude_deg.expect("longitude");
                assert!((got - lon.to_degrees()).abs() < 1e-6, "{got} {text}");
            }
            ref other => panic!("{other:?} {text}"),
        }
        assert_eq!(out[2], Ok(Sentence::Pv(fix())));
        for line in text.lines() {
            assert!(line.len() <= SENTENCE_MAX, "{line}");
        }
        assert!(text.lines().take(2).all(|l| l.len() + 2 <= 82), "{text}");
    }

    #[test]
    fn the_stream_reassembles_short_reads_and_reports_each_fault_once() {
        let mut text = String::new();
        encode_fix(&fix(), &mut text);
        let mut stream = NmeaStream::new();
        // One byte per read.
        let mut out = Vec::new();
        for b in text.as_bytes() {
            stream.push(std::slice::from_ref(b), |s| out.push(s));
        }
        assert_eq!(out.len(), 3);
        assert!(out.iter().all(Result::is_ok));

        // Garbage, a truncated sentence, a garbled one, an overlong one, then a good one.
        let mut bytes = b"\xff\xfe noise".to_vec();
        bytes.extend_from_slice(b"$GPGGA,1235");
        bytes.extend_from_slice(GGA_DEPRIEST.replace("545.4", "545.5").as_bytes());
        bytes.extend_from_slice(b"\r\n$");
        bytes.extend_from_slice(&[b'A'; 200]);
        bytes.extend_from_slice(b"\r\n");
        bytes.extend_from_slice(GGA_DEPRIEST.as_bytes());
        bytes.extend_from_slice(b"\r\n");
        let out = collect(&mut stream, &bytes);
        let errors: Vec<_> = out.iter().filter_map(|r| r.err()).collect();
        assert_eq!(errors.len(), 4, "{out:?}");
        assert_eq!(errors[0], NmeaError::Garbage);
        assert_eq!(errors[1], NmeaError::Truncated);
        assert!(matches!(errors[2], NmeaError::Checksum { .. }));
        assert_eq!(errors[3], NmeaError::TooLong);
        assert!(matches!(out.last(), Some(Ok(Sentence::Gga(_)))));
        assert_eq!(stream.dropped_bytes(), 8 + 200 - (SENTENCE_MAX - 1) as u64);
    }

    #[test]
    fn a_reset_forgets_a_partial_sentence_and_says_so() {
        let mut stream = NmeaStream::new();
        assert!(collect(&mut stream, b"$GPGGA,12").is_empty());
        assert!(stream.reset());
        assert!(!stream.reset());
        let out = collect(&mut stream, format!("{GGA_DEPRIEST}\r\n").as_bytes());
        assert_eq!(out.len(), 1);
        assert!(out[0].is_ok());
    }
}
