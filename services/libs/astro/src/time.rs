//! Time scales: TAI, TT, TDB, GPS, UTC (with leap seconds) and UT1 (given UT1-UTC).
//!
//! [`Epoch`] stores one integer: TAI nanoseconds since J2000.0, where J2000.0 is
//! 2000-01-01T12:00:00 TT = 2000-01-01T11:59:27.816 TAI (IERS Conventions 2010, ch. 1;
//! TT = TAI + 32.184 s exactly). The `i64` covers about 1708-2292 with 1 ns resolution, and
//! arithmetic in TAI is exact (no leap seconds, no rounding drift).
//!
//! Relations used (IERS Conventions 2010 ch. 10; Vallado 2013 sec. 3.5; IS-GPS-200):
//! - TT  = TAI + 32.184 s
//! - GPS = TAI - 19 s (GPS time began 1980-01-06T00:00:00 UTC when TAI-UTC was 19 s)
//! - UTC = TAI - (TAI-UTC), with TAI-UTC from [`LEAP_SECONDS`]
//! - UT1 = UTC + (UT1-UTC), UT1-UTC supplied by the caller (IERS Bulletin A)
//! - TDB = TT + the seven leading periodic terms of Fairhead & Bretagnon (1990) as given in
//!   USNO Circular 179 eq. 2.6 (about 10 us; 1.7 ms amplitude), far below what any model in
//!   this crate can resolve.
//!
//! UTC before 1972-01-01 is a documented approximation: TAI-UTC is held at 10 s, its value on
//! 1972-01-01. The true 1961-1971 "rubber second" UTC differed from TAI by 1.4-10 s, so UTC
//! epochs before 1972 are wrong by up to about 8.6 s (1961), which only matters for sub-10 s
//! work in those years (IGRF secular variation over 10 s is below 1e-4 nT).

use crate::AstroError;

/// Nanoseconds per second.
const NS_PER_S: i64 = 1_000_000_000;
/// Nanoseconds per day of 86400 SI seconds.
const NS_PER_DAY: i64 = 86_400 * NS_PER_S;
/// TT - TAI in nanoseconds (exactly 32.184 s; IERS Conventions 2010 sec. 10.1).
const TT_MINUS_TAI_NS: i64 = 32_184_000_000;
/// TAI - GPS in seconds (IS-GPS-200, sec. 3.3.4).
const TAI_MINUS_GPS_S: i64 = 19;
/// Julian date of J2000.0 (2000-01-01T12:00:00 in the scale concerned).
pub const JD_J2000: f64 = 2_451_545.0;
/// Julian date of 2000-01-01T00:00:00 (in the scale concerned).
const JD_2000_MIDNIGHT: f64 = 2_451_544.5;
/// Days per Julian century.
pub const DAYS_PER_JULIAN_CENTURY: f64 = 36_525.0;
/// Seconds per day.
pub const SECONDS_PER_DAY: f64 = 86_400.0;
/// TAI nanoseconds from 2000-01-01T00:00:00 TAI to J2000.0 (11:59:27.816 TAI).
const TAI_MIDNIGHT_2000_TO_J2000_NS: i64 = 12 * 3_600 * NS_PER_S - TT_MINUS_TAI_NS;
/// The GPS epoch 1980-01-06T00:00:00 UTC (TAI-UTC = 19 s), as TAI ns since J2000.0.
/// 1980-01-06 is 7300 days before 2000-01-01.
const GPS_EPOCH_TAI_NS: i64 =
    -7_300 * NS_PER_DAY + TAI_MINUS_GPS_S * NS_PER_S - TAI_MIDNIGHT_2000_TO_J2000_NS;
/// TAI-UTC assumed before 1972-01-01 (documented approximation, see the module doc).
const TAI_MINUS_UTC_BEFORE_1972_S: i64 = 10;
/// Days from 1970-01-01 (the POSIX epoch) to 2000-01-01.
const UNIX_DAYS_AT_2000: i64 = 10_957;
/// Earliest and latest UTC year accepted by the calendar constructors (inside the i64 range).
const MIN_YEAR: i32 = 1800;
const MAX_YEAR: i32 = 2200;

/// Leap-second table: `(year, month, TAI-UTC in s)` valid from day 1 of that month 00:00 UTC.
///
/// Source: IERS Bulletin C / USNO `tai-utc.dat`; complete through IERS Bulletin C 70
/// (July 2025), which announced no leap second before 2026-06-30. **To extend it** when a
/// Bulletin C announces a leap second at the end of June or December, append one row
/// `(year, month_after_the_leap, new_TAI-UTC)`, e.g. `(2027, 1, 38)`; a negative leap second is
/// a row whose offset is one less. Rows must stay in date order (a unit test checks this).
pub const LEAP_SECONDS: [(i32, u32, i64); 28] = [
    (1972, 1, 10),
    (1972, 7, 11),
    (1973, 1, 12),
    (1974, 1, 13),
    (1975, 1, 14),
    (1976, 1, 15),
    (1977, 1, 16),
    (1978, 1, 17),
    (1979, 1, 18),
    (1980, 1, 19),
    (1981, 7, 20),
    (1982, 7, 21),
    (1983, 7, 22),
    (1985, 7, 23),
    (1988, 1, 24),
    (1990, 1, 25),
    (1991, 1, 26),
    (1992, 7, 27),
    (1993, 7, 28),
    (1994, 7, 29),
    (1996, 1, 30),
    (1997, 7, 31),
    (1999, 1, 32),
    (2006, 1, 33),
    (2009, 1, 34),
    (2012, 7, 35),
    (2015, 7, 36),
    (2017, 1, 37),
];

/// Days from 2000-01-01 to `year-month-day` in the proleptic Gregorian calendar
/// (H. Hinnant, "chrono-compatible low-level date algorithms", `days_from_civil`).
const fn days_from_civil(year: i32, month: u32, day: u32) -> i64 {
    let y = if month <= 2 {
        year as i64 - 1
    } else {
        year as i64
    };
    let era = if y >= 0 { y } else { y - 399 } / 400;
    let yoe = y - era * 400;
    let m = month as i64;
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + day as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    // 730_425 = days from 0000-03-01 to 2000-01-01.
    era * 146_097 + doe - 730_425
}

/// Inverse of [`days_from_civil`]: (year, month, day) of a day count from 2000-01-01.
const fn civil_from_days(days: i64) -> (i32, u32, u32) {
    let z = days + 730_425;
    let era = if z >= 0 { z } else { z - 146_096 } / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = (yoe + era * 400 + if month <= 2 { 1 } else { 0 }) as i32;
    (year, month, day)
}

/// Number of days in a Gregorian month.
const fn days_in_month(year: i32, month: u32) -> u32 {
    match month {
        2 => {
            if (year % 4 == 0 && year % 100 != 0) || year % 400 == 0 {
                29
            } else {
                28
            }
        }
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// TAI-UTC (s) in force during the UTC day `day` (days since 2000-01-01).
fn tai_minus_utc_for_utc_day(day: i64) -> i64 {
    let mut offset = TAI_MINUS_UTC_BEFORE_1972_S;
    for &(y, m, off) in LEAP_SECONDS.iter() {
        if days_from_civil(y, m, 1) <= day {
            offset = off;
        } else {
            break;
        }
    }
    offset
}

/// A UTC calendar reading with integer nanoseconds; `second` is 60 during a leap second.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UtcCalendar {
    /// Gregorian year.
    pub year: i32,
    /// Month 1..=12.
    pub month: u32,
    /// Day of month 1..=31.
    pub day: u32,
    /// Hour 0..=23.
    pub hour: u32,
    /// Minute 0..=59.
    pub minute: u32,
    /// Second 0..=60 (60 only inside a positive leap second).
    pub second: u32,
    /// Nanoseconds within the second, 0..1e9.
    pub nanosecond: u32,
}

/// An instant: TAI nanoseconds since J2000.0 = 2000-01-01T12:00:00 TT
/// (= 2000-01-01T11:59:27.816 TAI). See the module documentation for the scale relations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Epoch {
    tai_ns: i64,
}

impl Epoch {
    /// J2000.0 = 2000-01-01T12:00:00 TT.
    pub const J2000: Epoch = Epoch { tai_ns: 0 };

    /// From TAI nanoseconds since J2000.0 (TT).
    pub const fn from_tai_ns(tai_ns: i64) -> Self {
        Epoch { tai_ns }
    }

    /// TAI nanoseconds since J2000.0 (TT).
    pub const fn tai_ns(self) -> i64 {
        self.tai_ns
    }

    /// Parses an ISO-8601 UTC timestamp `YYYY-MM-DDTHH:MM:SS[.fffffffff][Z]` (a space may replace
    /// `T`; fractions up to 9 digits are exact, further digits are ignored, i.e. truncated to
    /// the nanosecond; `23:59:60` is accepted only on a day that ends with a leap second).
    ///
    /// # Errors
    /// [`AstroError::BadTimeString`] for any malformed string, and for a well-formed string
    /// naming an impossible date, time or leap second.
    pub fn from_utc_iso(s: &str) -> Result<Epoch, AstroError> {
        let bad = || AstroError::BadTimeString(s.to_string());
        let body = s.strip_suffix('Z').unwrap_or(s).as_bytes();
        if body.len() < 19 {
            return Err(bad());
        }
        let digits = |range: core::ops::Range<usize>| -> Result<i64, AstroError> {
            let mut v: i64 = 0;
            for &c in &body[range] {
                if !c.is_ascii_digit() {
                    return Err(bad());
                }
                v = v * 10 + i64::from(c - b'0');
            }
            Ok(v)
        };
        let sep_ok = body[4] == b'-'
            && body[7] == b'-'
            && (body[10] == b'T' || body[10] == b' ')
            && body[13] == b':'
            && body[16] == b':';
        if !sep_ok {
            return Err(bad());
        }
        let year = digits(0..4)?;
        let month = digits(5..7)?;
        let day = digits(8..10)?;
        let hour = digits(11..13)?;
        let minute = digits(14..16)?;
        let second = digits(17..19)?;
        let mut frac_ns: i64 = 0;
        if body.len() > 19 {
            if body[19] != b'.' || body.len() == 20 {
                return Err(bad());
            }
            let frac = &body[20..];
            let mut scale = NS_PER_S / 10;
            for (i, &c) in frac.iter().enumerate() {
                if !c.is_ascii_digit() {
                    return Err(bad());
                }
                if i < 9 {
                    frac_ns += i64::from(c - b'0') * scale;
                    scale /= 10;
                }
            }
        }
        Self::from_utc_parts(
            year as i32,
            month as u32,
            day as u32,
            hour as u32,
            minute as u32,
            second * NS_PER_S + frac_ns,
        )
        .map_err(|_| bad())
    }

    /// From UTC calendar fields; `second` may be fractional (rounded to the nanosecond) and may
    /// reach 60.999... only on a day that ends with a positive leap second.
    ///
    /// # Errors
    /// [`AstroError::NonFinite`] for a NaN/infinite second, [`AstroError::OutOfRange`] naming the
    /// first field outside its range (year 1800..=2200, a second >= 60 on a day without a leap
    /// second, or a second inside a negative leap second).
    pub fn from_utc_calendar(
        year: i32,
        month: u32,
        day: u32,
        hour: u32,
        minute: u32,
        second: f64,
    ) -> Result<Epoch, AstroError> {
        if !second.is_finite() {
            return Err(AstroError::NonFinite("second"));
        }
        if !(0.0..61.0).contains(&second) {
            return Err(AstroError::OutOfRange {
                what: "second",
                value: second,
                min: 0.0,
                max: 61.0,
            });
        }
        let second_ns = (second * 1e9).round() as i64;
        Self::from_utc_parts(year, month, day, hour, minute, second_ns)
    }

    /// Core UTC -> TAI conversion with the second in integer nanoseconds.
    fn from_utc_parts(
        year: i32,
        month: u32,
        day: u32,
        hour: u32,
        minute: u32,
        second_ns: i64,
    ) -> Result<Epoch, AstroError> {
        let range = |what, value: f64, min: f64, max: f64| AstroError::OutOfRange {
            what,
            value,
            min,
            max,
        };
        if !(MIN_YEAR..=MAX_YEAR).contains(&year) {
            return Err(range(
                "year",
                f64::from(year),
                f64::from(MIN_YEAR),
                f64::from(MAX_YEAR),
            ));
        }
        if !(1..=12).contains(&month) {
            return Err(range("month", f64::from(month), 1.0, 12.0));
        }
        let dim = days_in_month(year, month);
        if !(1..=dim).contains(&day) {
            return Err(range("day", f64::from(day), 1.0, f64::from(dim)));
        }
        if hour > 23 {
            return Err(range("hour", f64::from(hour), 0.0, 23.0));
        }
        if minute > 59 {
            return Err(range("minute", f64::from(minute), 0.0, 59.0));
        }
        let d = days_from_civil(year, month, day);
        let offset = tai_minus_utc_for_utc_day(d);
        let leap = tai_minus_utc_for_utc_day(d + 1) - offset; // +1, 0 or -1 s at the day's end
        // A minute lasts 60 s, except the day's last minute which lasts 60 + leap s.
        let last_minute = hour == 23 && minute == 59;
        let minute_len_ns = if last_minute {
            (60 + leap) * NS_PER_S
        } else {
            60 * NS_PER_S
        };
        if !(0..minute_len_ns).contains(&second_ns) {
            return Err(range(
                "second",
                second_ns as f64 * 1e-9,
                0.0,
                minute_len_ns as f64 * 1e-9,
            ));
        }
        let sod_ns = (i64::from(hour) * 3_600 + i64::from(minute) * 60) * NS_PER_S + second_ns;
        let tai_since_midnight_2000 = d * NS_PER_DAY + sod_ns + offset * NS_PER_S;
        Ok(Epoch {
            tai_ns: tai_since_midnight_2000 - TAI_MIDNIGHT_2000_TO_J2000_NS,
        })
    }

    /// TAI-UTC (s) at this instant (during a positive leap second: the value before it).
    pub fn tai_minus_utc_s(self) -> i64 {
        let tai = self.tai_ns + TAI_MIDNIGHT_2000_TO_J2000_NS;
        let mut offset = TAI_MINUS_UTC_BEFORE_1972_S;
        for &(y, m, off) in LEAP_SECONDS.iter() {
            if days_from_civil(y, m, 1) * NS_PER_DAY + off * NS_PER_S <= tai {
                offset = off;
            } else {
                break;
            }
        }
        offset
    }

    /// UTC nanoseconds since 2000-01-01T00:00:00 UTC on a "continuous" scale: during a positive
    /// leap second it runs on into the next day's first second (which then repeats), the
    /// convention under which UT1 = UTC + (UT1-UTC) stays continuous with the pre-leap UT1-UTC.
    fn utc_ns_since_midnight_2000(self) -> i64 {
        self.tai_ns + TAI_MIDNIGHT_2000_TO_J2000_NS - self.tai_minus_utc_s() * NS_PER_S
    }

    /// The UTC calendar reading of this instant (second = 60 inside a leap second).
    pub fn to_utc_calendar(self) -> UtcCalendar {
        let utc = self.utc_ns_since_midnight_2000();
        let mut day = utc.div_euclid(NS_PER_DAY);
        let mut sod = utc.rem_euclid(NS_PER_DAY);
        // Inside a positive leap second the continuous scale has already entered the next day
        // while TAI-UTC still has its old value: report it as 23:59:60 of the previous day.
        if sod < NS_PER_S && tai_minus_utc_for_utc_day(day) > self.tai_minus_utc_s() {
            day -= 1;
            sod += NS_PER_DAY;
        }
        let (year, month, dom) = civil_from_days(day);
        let secs = sod / NS_PER_S;
        let (hour, minute, second) = if secs >= 86_400 {
            (23, 59, 60 + (secs - 86_400))
        } else {
            (secs / 3_600, (secs % 3_600) / 60, secs % 60)
        };
        UtcCalendar {
            year,
            month,
            day: dom,
            hour: hour as u32,
            minute: minute as u32,
            second: second as u32,
            nanosecond: (sod % NS_PER_S) as u32,
        }
    }

    /// ISO-8601 UTC with milliseconds (rounded to nearest), e.g. `2026-03-20T00:00:00.000Z`.
    pub fn to_utc_iso(self) -> String {
        const NS_PER_MS: i64 = 1_000_000;
        // Round in TAI: TAI-UTC is a whole number of seconds, so this rounds UTC to the ms too
        // and a carry into the next second, minute, day or leap second is handled by the
        // calendar conversion.
        let rounded = Epoch {
            tai_ns: (self.tai_ns + NS_PER_MS / 2).div_euclid(NS_PER_MS) * NS_PER_MS,
        };
        let c = rounded.to_utc_calendar();
        format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
            c.year,
            c.month,
            c.day,
            c.hour,
            c.minute,
            c.second,
            c.nanosecond / 1_000_000
        )
    }

    /// This epoch shifted by `dt_s` seconds (SI, i.e. TAI), rounded to the nanosecond.
    /// An out-of-range or infinite shift saturates at the representable limits and NaN shifts
    /// by zero (Rust `as` casting); use [`Epoch::checked_plus_seconds`] to reject them.
    pub fn plus_seconds(self, dt_s: f64) -> Epoch {
        Epoch {
            tai_ns: self.tai_ns.saturating_add((dt_s * 1e9).round() as i64),
        }
    }

    /// This epoch shifted by `dt_s` seconds, rounded to the nanosecond.
    ///
    /// # Errors
    /// [`AstroError::NonFinite`] for NaN/Inf, [`AstroError::OutOfRange`] if the result leaves
    /// the representable span (about +/-292 years from 2000).
    pub fn checked_plus_seconds(self, dt_s: f64) -> Result<Epoch, AstroError> {
        if !dt_s.is_finite() {
            return Err(AstroError::NonFinite("dt_s"));
        }
        let limit = i64::MAX as f64 * 1e-9;
        let dt_ns = (dt_s * 1e9).round();
        if dt_ns.abs() >= i64::MAX as f64 {
            return Err(AstroError::OutOfRange {
                what: "dt_s",
                value: dt_s,
                min: -limit,
                max: limit,
            });
        }
        self.tai_ns
            .checked_add(dt_ns as i64)
            .map(|tai_ns| Epoch { tai_ns })
            .ok_or(AstroError::OutOfRange {
                what: "dt_s",
                value: dt_s,
                min: -limit,
                max: limit,
            })
    }

    /// Seconds (SI) from `earlier` to `self`; exact to the ns before conversion to f64 (for
    /// spans up to 292 years).
    pub fn seconds_since(self, earlier: Epoch) -> f64 {
        match self.tai_ns.checked_sub(earlier.tai_ns) {
            Some(dt) => (dt / NS_PER_S) as f64 + (dt % NS_PER_S) as f64 * 1e-9,
            // Only for spans beyond 292 years: f64 resolution is then ~1 us anyway.
            None => (self.tai_ns as f64 - earlier.tai_ns as f64) * 1e-9,
        }
    }

    /// From a POSIX time stamp: ns since 1970-01-01T00:00:00 UTC without leap seconds, as
    /// `SystemTime` and `CLOCK_REALTIME` count (POSIX time repeats a leap second; a stamp in
    /// it maps to the second after it). UTC to TAI by the leap-second table.
    pub fn from_unix_ns(unix_ns: i64) -> Epoch {
        let utc_since_midnight_2000 = unix_ns - UNIX_DAYS_AT_2000 * NS_PER_DAY;
        let mut offset = TAI_MINUS_UTC_BEFORE_1972_S;
        for &(y, m, off) in LEAP_SECONDS.iter() {
            if days_from_civil(y, m, 1) * NS_PER_DAY <= utc_since_midnight_2000 {
                offset = off;
            } else {
                break;
            }
        }
        Epoch {
            tai_ns: utc_since_midnight_2000 + offset * NS_PER_S - TAI_MIDNIGHT_2000_TO_J2000_NS,
        }
    }

    /// From GPS seconds since 1980-01-06T00:00:00 GPS (GPS = TAI - 19 s), rounded to the ns;
    /// non-finite input is treated like [`Epoch::plus_seconds`] treats it.
    pub fn from_gps_seconds(gps_s: f64) -> Epoch {
        Epoch::from_tai_ns(GPS_EPOCH_TAI_NS).plus_seconds(gps_s)
    }

    /// GPS seconds since 1980-01-06T00:00:00 GPS.
    pub fn gps_seconds(self) -> f64 {
        self.seconds_since(Epoch::from_tai_ns(GPS_EPOCH_TAI_NS))
    }

    /// Days (TT) since J2000.0, f64.
    pub fn days_tt_since_j2000(self) -> f64 {
        self.seconds_since(Epoch::J2000) / SECONDS_PER_DAY
    }

    /// Julian date in TT.
    pub fn jd_tt(self) -> f64 {
        JD_J2000 + self.days_tt_since_j2000()
    }

    /// Julian date in UTC (continuous through a leap second: see [`Epoch::to_utc_calendar`]
    /// for the calendar reading; during the leap second this repeats the next day's first
    /// second).
    pub fn jd_utc(self) -> f64 {
        JD_2000_MIDNIGHT + self.utc_days_since_midnight_2000()
    }

    /// Days since 2000-01-01T00:00:00 UTC on the continuous UTC scale, with the integer part
    /// split off before conversion to keep ns precision.
    fn utc_days_since_midnight_2000(self) -> f64 {
        let utc = self.utc_ns_since_midnight_2000();
        utc.div_euclid(NS_PER_DAY) as f64 + utc.rem_euclid(NS_PER_DAY) as f64 / NS_PER_DAY as f64
    }

    /// UT1 days since J2000.0 (JD_UT1 - 2451545.0), given UT1-UTC in seconds; the precise
    /// argument of the Earth rotation angle.
    pub fn ut1_days_since_j2000(self, ut1_utc_s: f64) -> f64 {
        (self.utc_days_since_midnight_2000() - 0.5) + ut1_utc_s / SECONDS_PER_DAY
    }

    /// Julian date in UT1, given UT1-UTC in seconds.
    pub fn jd_ut1(self, ut1_utc_s: f64) -> f64 {
        JD_J2000 + self.ut1_days_since_j2000(ut1_utc_s)
    }

    /// Julian centuries of TT since J2000.0.
    pub fn tt_centuries(self) -> f64 {
        self.days_tt_since_j2000() / DAYS_PER_JULIAN_CENTURY
    }

    /// TDB - TT in seconds: USNO Circular 179 (Kaplan 2005) eq. 2.6, the leading terms of
    /// Fairhead & Bretagnon (1990), good to about 10 us over 1600-2200.
    pub fn tdb_minus_tt_s(self) -> f64 {
        let t = self.tt_centuries();
        0.001_657 * (628.307_6 * t + 6.240_1).sin()
            + 0.000_022 * (575.338_5 * t + 4.297_0).sin()
            + 0.000_014 * (1_256.615_2 * t + 6.196_9).sin()
            + 0.000_005 * (606.977_7 * t + 4.021_2).sin()
            + 0.000_005 * (52.969_1 * t + 0.444_4).sin()
            + 0.000_002 * (21.329_9 * t + 5.543_1).sin()
            + 0.000_010 * t * (628.307_6 * t + 4.249_0).sin()
    }

    /// Julian centuries of TDB since J2000.0 (TDB).
    pub fn tdb_centuries(self) -> f64 {
        (self.days_tt_since_j2000() + self.tdb_minus_tt_s() / SECONDS_PER_DAY)
            / DAYS_PER_JULIAN_CENTURY
    }

    /// Decimal UTC year: year + (time since Jan 1 00:00 UTC) / (length of that year), the
    /// convention of IGRF's secular-variation interpolation.
    pub fn decimal_year_utc(self) -> f64 {
        let days = self.utc_days_since_midnight_2000();
        let (year, _, _) = civil_from_days(days.floor() as i64);
        let start = days_from_civil(year, 1, 1) as f64;
        let end = days_from_civil(year + 1, 1, 1) as f64;
        f64::from(year) + (days - start) / (end - start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn posix_time_stamps_convert_with_the_leap_seconds_in_force() {
        // J2000.0 = 2000-01-01T11:58:55.816 UTC (TAI-UTC = 32 s; IERS Conventions 2010,
        // section 1.2), 946 727 935.816 s of POSIX time.
        assert_eq!(Epoch::from_unix_ns(946_727_935_816_000_000).tai_ns(), 0);
        // After the leap second at the end of 2016 (TAI-UTC = 37 s), against the calendar
        // conversion; 1 483 228 800 s = 2017-01-01T00:00:00 UTC (17 167 days after 1970).
        let new_year_2017 = Epoch::from_utc_iso("2017-01-01T00:00:00Z").expect("valid");
        assert_eq!(
            Epoch::from_unix_ns(1_483_228_800 * 1_000_000_000),
            new_year_2017
        );
        let before = Epoch::from_utc_iso("2016-12-31T23:59:59Z").expect("valid");
        assert_eq!(
            Epoch::from_unix_ns(1_483_228_799 * 1_000_000_000),
            before,
            "one POSIX second before is two TAI seconds before (the leap second between)"
        );
        assert_eq!(new_year_2017.seconds_since(before), 2.0);
    }

    fn utc(s: &str) -> Epoch {
        match Epoch::from_utc_iso(s) {
            Ok(e) => e,
            Err(e) => panic!("{s}: {e}"),
        }
    }

    #[test]
    fn j2000_is_11_59_27_816_tai_and_11_58_55_816_utc() {
        // TAI-UTC = 32 s in 2000, TT-TAI = 32.184 s (IERS): J2000 TT = 11:58:55.816 UTC.
        assert_eq!(utc("2000-01-01T11:58:55.816Z"), Epoch::J2000);
        assert_eq!(Epoch::J2000.jd_tt(), 2_451_545.0);
        assert_eq!(Epoch::J2000.tai_minus_utc_s(), 32);
    }

    #[test]
    fn leap_second_2016_boundary() {
        // IERS Bulletin C 52: a positive leap second at the end of 2016-12-31; TAI-UTC 36 -> 37 s.
        let before = utc("2016-12-31T23:59:59Z");
        let leap = utc("2016-12-31T23:59:60Z");
        let after = utc("2017-01-01T00:00:00Z");
        assert_eq!(leap.seconds_since(before), 1.0);
        assert_eq!(after.seconds_since(leap), 1.0);
        assert_eq!(before.tai_minus_utc_s(), 36);
        assert_eq!(leap.tai_minus_utc_s(), 36);
        assert_eq!(after.tai_minus_utc_s(), 37);
        assert_eq!(
            leap.plus_seconds(0.5).to_utc_iso(),
            "2016-12-31T23:59:60.500Z"
        );
        assert_eq!(leap.to_utc_iso(), "2016-12-31T23:59:60.000Z");
        assert_eq!(after.to_utc_iso(), "2017-01-01T00:00:00.000Z");
        // No leap second at the end of 2017-12-31.
        assert!(Epoch::from_utc_iso("2017-12-31T23:59:60Z").is_err());
        assert!(Epoch::from_utc_calendar(2017, 12, 31, 23, 59, 60.0).is_err());
        // Rounding 23:59:59.9996 carries into the leap second, not into the next day.
        assert_eq!(
            utc("2016-12-31T23:59:59.9996Z").to_utc_iso(),
            "2016-12-31T23:59:60.000Z"
        );
        assert_eq!(
            utc("2016-12-31T23:59:60.9996Z").to_utc_iso(),
            "2017-01-01T00:00:00.000Z"
        );
    }

    #[test]
    fn tai_minus_utc_now_and_gps_minus_utc() {
        // IERS Bulletin C 70: TAI-UTC = 37 s since 2017-01-01; GPS-UTC = 37 - 19 = 18 s.
        let t = utc("2026-03-20T00:00:00Z");
        assert_eq!(t.tai_minus_utc_s(), 37);
        // GPS seconds of 2026-03-20T00:00:00 UTC = days since 1980-01-06 * 86400 + 18.
        let days = (days_from_civil(2026, 3, 20) - days_from_civil(1980, 1, 6)) as f64;
        assert_eq!(t.gps_seconds(), days * 86_400.0 + 18.0);
        assert_eq!(Epoch::from_gps_seconds(t.gps_seconds()), t);
        // The GPS epoch itself (TAI-UTC was 19 s, GPS-UTC 0).
        assert_eq!(utc("1980-01-06T00:00:00Z").gps_seconds(), 0.0);
        // J2000 TT in GPS seconds: 630763148.816 (7300 d + 11:59:08.816).
        assert!((Epoch::J2000.gps_seconds() - 630_763_148.816).abs() < 1e-6);
    }

    #[test]
    fn iso_round_trip_and_rejects() {
        for s in [
            "1972-01-01T00:00:00.000Z",
            "1999-12-31T23:59:59.999Z",
            "2000-02-29T12:34:56.789Z",
            "2024-02-29T00:00:00.001Z",
            "2035-12-31T23:59:59.000Z",
            "1965-06-15T06:07:08.090Z",
        ] {
            assert_eq!(utc(s).to_utc_iso(), s);
        }
        assert_eq!(
            utc("2026-03-20T00:00:00").to_utc_iso(),
            "2026-03-20T00:00:00.000Z"
        );
        // Digits past the nanosecond are truncated, never carried into the next minute.
        assert_eq!(
            utc("2026-03-20T00:00:59.9999999999Z")
                .to_utc_calendar()
                .nanosecond,
            999_999_999
        );
        assert_eq!(
            utc("2026-03-20 00:00:00.123456789Z").tai_ns() % 1_000_000_000,
            {
                let base = utc("2026-03-20T00:00:00Z").tai_ns();
                (base + 123_456_789) % 1_000_000_000
            }
        );
        for s in [
            "",
            "2026-03-20",
            "2026-13-01T00:00:00Z",
            "2026-02-29T00:00:00Z",
            "2026-03-20T24:00:00Z",
            "2026-03-20T00:60:00Z",
            "2026-03-20T00:00:00.Z",
            "2026-03-20T00:00:0xZ",
            "2026/03/20T00:00:00Z",
            "2026-03-20T00:00:00+01:00",
        ] {
            assert!(Epoch::from_utc_iso(s).is_err(), "{s} accepted");
        }
        assert_eq!(
            Epoch::from_utc_calendar(2026, 3, 20, 0, 0, f64::NAN),
            Err(AstroError::NonFinite("second"))
        );
    }

    #[test]
    fn calendar_matches_iso_and_civil_inverse() {
        let a = Epoch::from_utc_calendar(2026, 3, 20, 1, 2, 3.25);
        assert_eq!(a, Ok(utc("2026-03-20T01:02:03.25Z")));
        for d in (-80_000..80_000).step_by(97) {
            let (y, m, dd) = civil_from_days(d);
            assert_eq!(days_from_civil(y, m, dd), d);
        }
    }

    #[test]
    fn leap_table_is_ordered_by_date_with_unit_steps() {
        for w in LEAP_SECONDS.windows(2) {
            assert!(days_from_civil(w[0].0, w[0].1, 1) < days_from_civil(w[1].0, w[1].1, 1));
            assert_eq!((w[1].2 - w[0].2).abs(), 1);
        }
    }

    #[test]
    fn julian_dates_and_centuries() {
        // Vallado (2013) Example 3-5: 2004-04-06 07:51:28.386009 UTC, TAI-UTC 32 s:
        // JD_TT = 2453101.828154745, T_TT = 0.0426236319.
        let t = Epoch::from_utc_calendar(2004, 4, 6, 7, 51, 28.386_009).expect("valid");
        assert!((t.jd_tt() - 2_453_101.828_154_745).abs() < 1e-8);
        assert!((t.tt_centuries() - 0.042_623_631_9).abs() < 1e-10);
        // JD_UTC = 2453101.5 + 28288.386009 s / 86400 s; Vallado: UT1-UTC = -0.4399619 s
        // gives JD_UT1 = 2453101.827406783.
        assert!((t.jd_utc() - 2_453_101.827_411_875).abs() < 1e-8);
        assert!((t.jd_ut1(-0.439_961_9) - 2_453_101.827_406_783).abs() < 1e-8);
        // TDB differs from TT by less than 1.7 ms (the amplitude of the annual term).
        let dt = (t.tdb_centuries() - t.tt_centuries()) * 36_525.0 * 86_400.0;
        assert!(dt.abs() < 1.7e-3 && dt.abs() > 0.0);
    }

    #[test]
    fn decimal_year() {
        assert_eq!(utc("2026-01-01T00:00:00Z").decimal_year_utc(), 2026.0);
        let mid = utc("2024-07-02T00:00:00Z").decimal_year_utc(); // day 183 of 366
        assert!((mid - (2024.0 + 183.0 / 366.0)).abs() < 1e-12);
    }

    #[test]
    fn checked_plus_rejects_nan() {
        assert!(Epoch::J2000.checked_plus_seconds(f64::NAN).is_err());
        assert!(Epoch::J2000.checked_plus_seconds(1e300).is_err());
        assert_eq!(
            Epoch::J2000.checked_plus_seconds(1.5),
            Ok(Epoch::from_tai_ns(1_500_000_000))
        );
    }
}
