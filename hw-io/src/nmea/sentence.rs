//! NMEA 0183 sentences: checksum and the navigation sentences Furrow uses.
//!
//! Checksum (NMEA 0183 §5.3.1): `*hh` after the last data field, `hh` the XOR of every byte
//! between the start character (`$`/`!`) and `*`, two hex digits (either case accepted).
//! A sentence **without** a checksum is rejected ([`Error::NoChecksum`]): the field is
//! optional in the standard for some sentences, but every receiver in the gpsd captures sends
//! it, gpsd rejects sentences without it too, and a line cut short by a lost byte otherwise
//! looks valid. The sentence must end right after `hh`.
//!
//! Address field (up to the first comma): 2-character talker (GP, GN, GL, GA, GB, BD, GQ, …; not checked) then the
//! 3-character type. Types parsed: GGA, RMC, VTG, HDT, GST; anything else with a valid
//! checksum, including proprietary `$P…` and `!` encapsulated sentences, is
//! [`Sentence::Other`]. Empty fields, and fields missing at the end (older NMEA versions omit
//! the trailing ones), are `None`. A present field that does not parse is
//! [`Error::Malformed`], naming the field (1-based after the address, as in NMEA tables).
//!
//! Positions: `ddmm.mmmm` / `dddmm.mmmm` with hemisphere N/S/E/W, converted
//! `deg = dd + mm.mmmm/60`, negative south and west. Speeds: knots × 1852/3600 = m/s.

use core::fmt;

/// UTC time of day as sent (`hhmmss.sss`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UtcTime {
    /// 0–23.
    pub hour: u8,
    /// 0–59.
    pub minute: u8,
    /// 0–60 (60 only in a leap second).
    pub second: u8,
    /// Fraction of the second, ns (up to 9 digits are kept).
    pub nanos: u32,
}

impl UtcTime {
    /// Seconds since midnight.
    pub fn seconds_of_day(&self) -> f64 {
        (self.hour as u32 * 3600 + self.minute as u32 * 60 + self.second as u32) as f64
            + self.nanos as f64 * 1e-9
    }
}

/// UTC date (`ddmmyy`). Two-digit years 80–99 are 1980–1999, 00–79 are 2000–2079 (GPS time
/// starts in 1980).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Date {
    /// Full year.
    pub year: u16,
    /// 1–12.
    pub month: u8,
    /// 1–31.
    pub day: u8,
}

/// GGA fix quality (field 6), 0–8 per NMEA 0183 v4.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixQuality {
    /// 0: no fix.
    Invalid,
    /// 1: autonomous GNSS.
    Gps,
    /// 2: differential (SBAS, DGPS).
    Dgps,
    /// 3: PPS / precise.
    Pps,
    /// 4: RTK with fixed integer ambiguities.
    RtkFixed,
    /// 5: RTK float.
    RtkFloat,
    /// 6: dead reckoning.
    DeadReckoning,
    /// 7: manual input.
    Manual,
    /// 8: simulator.
    Simulator,
}

impl FixQuality {
    /// The NMEA digit.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The quality of NMEA digit `code` (0–8).
    ///
    /// ```
    /// use furrow_hw_io::nmea::FixQuality;
    /// assert_eq!(FixQuality::from_code(5), Some(FixQuality::RtkFloat));
    /// assert_eq!(FixQuality::from_code(9), None);
    /// ```
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            0 => FixQuality::Invalid,
            1 => FixQuality::Gps,
            2 => FixQuality::Dgps,
            3 => FixQuality::Pps,
            4 => FixQuality::RtkFixed,
            5 => FixQuality::RtkFloat,
            6 => FixQuality::DeadReckoning,
            7 => FixQuality::Manual,
            8 => FixQuality::Simulator,
            _ => return None,
        })
    }
}

/// RMC status (field 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RmcStatus {
    /// `A`: data valid.
    Valid,
    /// `V`: navigation receiver warning (no valid fix).
    Invalid,
}

/// FAA mode indicator (RMC field 12, VTG field 9; NMEA 2.3+).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaaMode {
    /// `A`
    Autonomous,
    /// `D`
    Differential,
    /// `E`
    Estimated,
    /// `F`
    RtkFloat,
    /// `M`
    Manual,
    /// `N`
    NotValid,
    /// `P`
    Precise,
    /// `R`
    RtkFixed,
    /// `S`
    Simulator,
}

/// GGA: fix data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gga {
    /// Talker, e.g. `*b"GN"`.
    pub talker: [u8; 2],
    /// Field 1.
    pub time: Option<UtcTime>,
    /// Fields 2–3, degrees, north positive.
    pub lat_deg: Option<f64>,
    /// Fields 4–5, degrees, east positive.
    pub lon_deg: Option<f64>,
    /// Field 6.
    pub quality: Option<FixQuality>,
    /// Field 7: satellites used.
    pub satellites: Option<u8>,
    /// Field 8.
    pub hdop: Option<f64>,
    /// Field 9: antenna altitude above mean sea level (geoid), m.
    pub altitude_msl_m: Option<f64>,
    /// Field 11: geoid separation (ellipsoid height − MSL height), m.
    pub geoid_separation_m: Option<f64>,
    /// Field 13: age of differential corrections, s.
    pub dgps_age_s: Option<f64>,
    /// Field 14: differential reference station id.
    pub dgps_station: Option<u16>,
}

/// RMC: recommended minimum data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rmc {
    /// Talker.
    pub talker: [u8; 2],
    /// Field 1.
    pub time: Option<UtcTime>,
    /// Field 2.
    pub status: Option<RmcStatus>,
    /// Fields 3–4, degrees.
    pub lat_deg: Option<f64>,
    /// Fields 5–6, degrees.
    pub lon_deg: Option<f64>,
    /// Field 7, converted from knots to m/s.
    pub speed_mps: Option<f64>,
    /// Field 8: course over ground, degrees true.
    pub course_deg: Option<f64>,
    /// Field 9.
    pub date: Option<Date>,
    /// Fields 10–11: magnetic variation, degrees, east positive.
    pub magnetic_variation_deg: Option<f64>,
    /// Field 12.
    pub mode: Option<FaaMode>,
    /// A field was left out and the ones after it moved up (some receivers end an RMC
    /// `…,181207,0,A` with the variation's direction missing before the mode): the sentence
    /// is used as gpsd uses it, and counted as irregular.
    pub irregular: bool,
}

/// VTG: course and speed over ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vtg {
    /// Talker.
    pub talker: [u8; 2],
    /// Course over ground, degrees true.
    pub course_true_deg: Option<f64>,
    /// Course over ground, degrees magnetic.
    pub course_magnetic_deg: Option<f64>,
    /// Speed, m/s (from knots, or from km/h when knots are empty).
    pub speed_mps: Option<f64>,
    /// Field 9 (NMEA 2.3+).
    pub mode: Option<FaaMode>,
}

/// HDT: true heading (e.g. from a dual-antenna receiver).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hdt {
    /// Talker.
    pub talker: [u8; 2],
    /// Field 1, degrees true.
    pub heading_deg: Option<f64>,
}

/// GST: pseudorange error statistics (1σ, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gst {
    /// Talker.
    pub talker: [u8; 2],
    /// Field 1.
    pub time: Option<UtcTime>,
    /// Field 2: RMS of the pseudorange residuals.
    pub rms: Option<f64>,
    /// Field 3: semi-major axis of the error ellipse.
    pub sigma_major_m: Option<f64>,
    /// Field 4: semi-minor axis.
    pub sigma_minor_m: Option<f64>,
    /// Field 5: orientation of the semi-major axis, degrees from true north.
    pub orientation_deg: Option<f64>,
    /// Field 6: latitude error.
    pub sigma_lat_m: Option<f64>,
    /// Field 7: longitude error.
    pub sigma_lon_m: Option<f64>,
    /// Field 8: altitude error.
    pub sigma_alt_m: Option<f64>,
}

/// A parsed sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sentence {
    /// GGA.
    Gga(Gga),
    /// RMC.
    Rmc(Rmc),
    /// VTG.
    Vtg(Vtg),
    /// HDT.
    Hdt(Hdt),
    /// GST.
    Gst(Gst),
    /// Valid checksum, type not parsed here.
    Other,
}

/// Why a line was not turned into a [`Sentence`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// Longer than `limit` characters before the terminator (dropped by the framer).
    TooLong {
        /// The limit, [`super::MAX_LINE`].
        limit: usize,
    },
    /// The line was cut off after `len` bytes by a new start character or a non-printable byte.
    Interrupted {
        /// Bytes received before the interruption.
        len: usize,
    },
    /// No `*hh` checksum.
    NoChecksum,
    /// `*` not followed by exactly two hex digits at the end of the line.
    BadChecksumField,
    /// The checksum does not match.
    BadChecksum {
        /// XOR computed over the received bytes.
        computed: u8,
        /// Value sent.
        received: u8,
    },
    /// The line does not start with `$`/`!`, or contains non-printable bytes.
    BadAddress,
    /// A field of a known sentence type is present but invalid.
    Malformed {
        /// Sentence type, e.g. `"GGA"`.
        sentence: &'static str,
        /// 1-based field number after the address.
        field: u8,
        /// What the field should be.
        expected: &'static str,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::TooLong { limit } => write!(
                f,
                "NMEA line longer than {limit} characters dropped: check the baud rate and \
                 that the receiver sends line ends"
            ),
            Error::Interrupted { len } => write!(
                f,
                "NMEA line abandoned after {len} bytes by a new '$' or a non-printable byte \
                 (receiver restart, binary messages enabled, or a noisy link)"
            ),
            Error::NoChecksum => write!(f, "NMEA sentence without '*hh' checksum rejected"),
            Error::BadChecksumField => {
                write!(
                    f,
                    "NMEA checksum is not two hex digits at the end of the line"
                )
            }
            Error::BadChecksum { computed, received } => write!(
                f,
                "NMEA checksum mismatch: computed {computed:02X}, received {received:02X} \
                 (corrupted bytes on the serial link)"
            ),
            Error::BadAddress => write!(f, "NMEA line has no valid address field"),
            Error::Malformed {
                sentence,
                field,
                expected,
            } => write!(
                f,
                "NMEA {sentence} field {field} malformed: expected {expected}"
            ),
        }
    }
}

impl std::error::Error for Error {}

/// Most fields looked at in one sentence; later ones are ignored.
const MAX_FIELDS: usize = 20;

/// The comma-separated data fields of a sentence (address excluded), without allocation.
struct Fields<'a> {
    f: [&'a [u8]; MAX_FIELDS],
    n: usize,
    sentence: &'static str,
}

impl<'a> Fields<'a> {
    fn new(data: &'a [u8], sentence: &'static str) -> Self {
        let mut f: [&[u8]; MAX_FIELDS] = [&[]; MAX_FIELDS];
        let mut n = 0;
        for part in data.split(|&b| b == b',') {
            if n == MAX_FIELDS {
                break;
            }
            f[n] = part;
            n += 1;
        }
        Fields { f, n, sentence }
    }

    /// Field `i` (1-based); missing fields are empty.
    fn get(&self, i: usize) -> &'a [u8] {
        if i >= 1 && i <= self.n {
            self.f[i - 1]
        } else {
            &[]
        }
    }

    fn err(&self, i: usize, expected: &'static str) -> Error {
        Error::Malformed {
            sentence: self.sentence,
            field: i as u8,
            expected,
        }
    }

    fn f64(&self, i: usize) -> Result<Option<f64>, Error> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        parse_decimal(s)
            .map(Some)
            .ok_or_else(|| self.err(i, "a decimal number"))
    }

    fn u16(&self, i: usize) -> Result<Option<u16>, Error> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        parse_uint(s)
            .filter(|&v| v <= u16::MAX as u64)
            .map(|v| Some(v as u16))
            .ok_or_else(|| self.err(i, "an unsigned integer"))
    }

    fn time(&self, i: usize) -> Result<Option<UtcTime>, Error> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        parse_time(s)
            .map(Some)
            .ok_or_else(|| self.err(i, "UTC time hhmmss[.sss]"))
    }

    fn date(&self, i: usize) -> Result<Option<Date>, Error> {
        let s = self.get(i);
        if s.is_empty() {
            return Ok(None);
        }
        parse_date(s)
            .map(Some)
            .ok_or_else(|| self.err(i, "UTC date ddmmyy"))
    }

    /// Latitude (`deg_digits` = 2) or longitude (3) at field `i` with hemisphere at `i + 1`.
    fn angle(&self, i: usize, lon: bool) -> Result<Option<f64>, Error> {
        let (v, h) = (self.get(i), self.get(i + 1));
        if v.is_empty() && h.is_empty() {
            return Ok(None);
        }
        let (pos, neg, max, what_v, what_h) = if lon {
            (
                b'E',
                b'W',
                180.0,
                "longitude dddmm.mmmm",
                "hemisphere E or W",
            )
        } else {
            (b'N', b'S', 90.0, "latitude ddmm.mmmm", "hemisphere N or S")
        };
        let sign = match h {
            [c] if *c == pos => 1.0,
            [c] if *c == neg => -1.0,
            _ => return Err(self.err(i + 1, what_h)),
        };
        let deg = parse_deg_min(v)
            .filter(|d| *d <= max)
            .ok_or_else(|| self.err(i, what_v))?;
        Ok(Some(sign * deg))
    }

    /// A single-letter field mapped by `f`.
    fn letter<T>(
        &self,
        i: usize,
        expected: &'static str,
        f: impl Fn(u8) -> Option<T>,
    ) -> Result<Option<T>, Error> {
        match self.get(i) {
            [] => Ok(None),
            [c] => f(*c).map(Some).ok_or_else(|| self.err(i, expected)),
            _ => Err(self.err(i, expected)),
        }
    }

    fn faa_mode(&self, i: usize) -> Result<Option<FaaMode>, Error> {
        self.letter(i, "FAA mode A, D, E, F, M, N, P, R or S", |c| {
            Some(match c {
                b'A' => FaaMode::Autonomous,
                b'D' => FaaMode::Differential,
                b'E' => FaaMode::Estimated,
                b'F' => FaaMode::RtkFloat,
                b'M' => FaaMode::Manual,
                b'N' => FaaMode::NotValid,
                b'P' => FaaMode::Precise,
                b'R' => FaaMode::RtkFixed,
                b'S' => FaaMode::Simulator,
                _ => return None,
            })
        })
    }
}

const KNOT_MPS: f64 = 1852.0 / 3600.0;

fn parse_uint(s: &[u8]) -> Option<u64> {
    if s.is_empty() || s.len() > 18 || !s.iter().all(u8::is_ascii_digit) {
        return None;
    }
    Some(s.iter().fold(0u64, |a, &d| a * 10 + (d - b'0') as u64))
}

/// `[+-]digits[.digits]` or `[+-].digits`; nothing else (no exponent, inf, nan).
fn parse_decimal(s: &[u8]) -> Option<f64> {
    let body = match s.first()? {
        b'+' | b'-' => &s[1..],
        _ => s,
    };
    let mut dot = false;
    let mut digits = 0;
    for &b in body {
        match b {
            b'0'..=b'9' => digits += 1,
            b'.' if !dot => dot = true,
            _ => return None,
        }
    }
    if digits == 0 {
        return None;
    }
    // Only ASCII digits, sign and one dot: valid UTF-8 and a valid Rust float literal.
    core::str::from_utf8(s).ok()?.parse().ok()
}

/// `d…dmm[.mmmm]` → degrees; minutes < 60.
fn parse_deg_min(s: &[u8]) -> Option<f64> {
    let (int, frac) = match s.iter().position(|&b| b == b'.') {
        Some(p) => (&s[..p], &s[p..]),
        None => (s, &s[s.len()..]),
    };
    if int.len() < 3 || int.len() > 5 {
        return None;
    }
    let whole = parse_uint(int)?;
    let deg = (whole / 100) as f64;
    let min_int = (whole % 100) as f64;
    let min_frac = if frac.len() > 1 {
        if !frac[1..].iter().all(u8::is_ascii_digit) {
            return None;
        }
        core::str::from_utf8(frac).ok()?.parse::<f64>().ok()?
    } else {
        // "" or a lone ".": no fraction.
        0.0
    };
    if min_int >= 60.0 {
        return None;
    }
    Some(deg + (min_int + min_frac) / 60.0)
}

fn two(s: &[u8]) -> Option<u8> {
    match s {
        [a @ b'0'..=b'9', b @ b'0'..=b'9'] => Some((a - b'0') * 10 + (b - b'0')),
        _ => None,
    }
}

fn parse_time(s: &[u8]) -> Option<UtcTime> {
    if s.len() < 6 {
        return None;
    }
    let (hour, minute, second) = (two(&s[0..2])?, two(&s[2..4])?, two(&s[4..6])?);
    if hour > 23 || minute > 59 || second > 60 {
        return None;
    }
    let rest = &s[6..];
    let nanos = match rest {
        [] => 0,
        [b'.', frac @ ..] => {
            if !frac.iter().all(u8::is_ascii_digit) {
                return None;
            }
            let mut n = 0u32;
            for i in 0..9 {
                n = n * 10 + frac.get(i).map_or(0, |d| (d - b'0') as u32);
            }
            n
        }
        _ => return None,
    };
    Some(UtcTime {
        hour,
        minute,
        second,
        nanos,
    })
}

fn parse_date(s: &[u8]) -> Option<Date> {
    if s.len() != 6 {
        return None;
    }
    let (day, month, yy) = (two(&s[0..2])?, two(&s[2..4])?, two(&s[4..6])?);
    if !(1..=31).contains(&day) || !(1..=12).contains(&month) {
        return None;
    }
    let year = if yy >= 80 { 1900 } else { 2000 } + yy as u16;
    Some(Date { year, month, day })
}

fn hex(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'A'..=b'F' => Some(b - b'A' + 10),
        b'a'..=b'f' => Some(b - b'a' + 10),
        _ => None,
    }
}

/// Verifies the checksum of a line (`$…*hh`, no terminator) and returns the part between the
/// start character and `*`.
///
/// ```
/// use furrow_hw_io::nmea::sentence::{checked_body, Error};
/// assert_eq!(checked_body(b"$GPHDT,274.07,T*03"), Ok(&b"GPHDT,274.07,T"[..]));
/// assert_eq!(checked_body(b"$GPHDT,274.07,T*04"),
///            Err(Error::BadChecksum { computed: 0x03, received: 0x04 }));
/// ```
pub fn checked_body(line: &[u8]) -> Result<&[u8], Error> {
    let rest = match line.split_first() {
        Some((b'$' | b'!', rest)) => rest,
        _ => return Err(Error::BadAddress),
    };
    if !rest.iter().all(|b| (0x20..=0x7e).contains(b)) {
        return Err(Error::BadAddress);
    }
    let star = rest
        .iter()
        .position(|&b| b == b'*')
        .ok_or(Error::NoChecksum)?;
    let (body, tail) = (&rest[..star], &rest[star + 1..]);
    let received = match tail {
        [h, l] => match (hex(*h), hex(*l)) {
            (Some(h), Some(l)) => h << 4 | l,
            _ => return Err(Error::BadChecksumField),
        },
        _ => return Err(Error::BadChecksumField),
    };
    let computed = body.iter().fold(0u8, |a, &b| a ^ b);
    if computed != received {
        return Err(Error::BadChecksum { computed, received });
    }
    Ok(body)
}

/// Parses one line (`$` or `!` to the last checksum digit, no terminator).
///
/// ```
/// use furrow_hw_io::nmea::{parse, Sentence};
/// let Ok(Sentence::Rmc(rmc)) =
///     parse(b"$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A")
/// else { panic!() };
/// assert!((rmc.speed_mps.unwrap() - 22.4 * 1852.0 / 3600.0).abs() < 1e-12);
/// assert_eq!(rmc.date.unwrap().year, 1994);
/// assert_eq!(rmc.magnetic_variation_deg, Some(-3.1));
/// ```
pub fn parse(line: &[u8]) -> Result<Sentence, Error> {
    let body = checked_body(line)?;
    if line[0] == b'!' {
        return Ok(Sentence::Other);
    }
    let (address, data) = match body.iter().position(|&b| b == b',') {
        Some(p) => (&body[..p], &body[p + 1..]),
        None => (body, &body[body.len()..]),
    };
    if address.len() != 5 || address[0] == b'P' || !address.iter().all(u8::is_ascii_alphanumeric) {
        // Proprietary ($P + manufacturer, free-form: SiRF sends `$PSRFTXTVersion GSW3…`) or
        // non-standard addresses: valid checksum, so a sentence, just not one parsed here.
        return Ok(Sentence::Other);
    }
    let talker = [address[0], address[1]];
    match &address[2..] {
        b"GGA" => parse_gga(talker, &Fields::new(data, "GGA")).map(Sentence::Gga),
        b"RMC" => parse_rmc(talker, &Fields::new(data, "RMC")).map(Sentence::Rmc),
        b"VTG" => parse_vtg(talker, &Fields::new(data, "VTG")).map(Sentence::Vtg),
        b"HDT" => parse_hdt(talker, &Fields::new(data, "HDT")).map(Sentence::Hdt),
        b"GST" => parse_gst(talker, &Fields::new(data, "GST")).map(Sentence::Gst),
        _ => Ok(Sentence::Other),
    }
}

fn parse_gga(talker: [u8; 2], f: &Fields) -> Result<Gga, Error> {
    let quality = f.letter(6, "fix quality 0-8", |c| {
        c.checked_sub(b'0').and_then(FixQuality::from_code)
    })?;
    let satellites = match f.u16(7)? {
        Some(n) if n <= u8::MAX as u16 => Some(n as u8),
        Some(_) => return Err(f.err(7, "a satellite count 0-255")),
        None => None,
    };
    Ok(Gga {
        talker,
        time: f.time(1)?,
        lat_deg: f.angle(2, false)?,
        lon_deg: f.angle(4, true)?,
        quality,
        satellites,
        hdop: f.f64(8)?,
        altitude_msl_m: f.f64(9)?,
        geoid_separation_m: f.f64(11)?,
        dgps_age_s: f.f64(13)?,
        dgps_station: f.u16(14)?,
    })
}

fn parse_rmc(talker: [u8; 2], f: &Fields) -> Result<Rmc, Error> {
    let status = f.letter(2, "status A or V", |c| match c {
        b'A' => Some(RmcStatus::Valid),
        b'V' => Some(RmcStatus::Invalid),
        _ => None,
    })?;
    // Eleven fields, a variation and then a mode letter: the variation's direction was left
    // out and the mode moved up into its place. The variation, whose sign is unknown, is
    // dropped. (With no variation either, `…,010611,,A`, the mode letter is taken as an empty
    // direction, as before.)
    let shifted = f.n == 11
        && !f.get(10).is_empty()
        && f.get(11) != b"E"
        && f.get(11) != b"W"
        && f.faa_mode(11).is_ok_and(|m| m.is_some());
    let (variation, mode) = if shifted {
        (None, f.faa_mode(11)?)
    } else {
        let variation = match (f.f64(10)?, f.get(11)) {
            (None, _) => None,
            (Some(v), b"E") => Some(v),
            (Some(v), b"W") => Some(-v),
            (Some(_), _) => return Err(f.err(11, "variation direction E or W")),
        };
        (variation, f.faa_mode(12)?)
    };
    Ok(Rmc {
        talker,
        time: f.time(1)?,
        status,
        lat_deg: f.angle(3, false)?,
        lon_deg: f.angle(5, true)?,
        speed_mps: f.f64(7)?.map(|k| k * KNOT_MPS),
        course_deg: f.f64(8)?,
        date: f.date(9)?,
        magnetic_variation_deg: variation,
        mode,
        irregular: shifted,
    })
}

fn parse_vtg(talker: [u8; 2], f: &Fields) -> Result<Vtg, Error> {
    // NMEA 2.3+: course,T,course,M,knots,N,km/h,K[,mode]; pre-2.3 some receivers send just
    // course,course,knots,km/h (gpsd handles both the same way).
    if f.get(2) == b"T" || f.n >= 8 {
        let kmh = f.f64(7)?;
        Ok(Vtg {
            talker,
            course_true_deg: f.f64(1)?,
            course_magnetic_deg: f.f64(3)?,
            speed_mps: match f.f64(5)? {
                Some(k) => Some(k * KNOT_MPS),
                None => kmh.map(|v| v / 3.6),
            },
            mode: f.faa_mode(9)?,
        })
    } else {
        let kmh = f.f64(4)?;
        Ok(Vtg {
            talker,
            course_true_deg: f.f64(1)?,
            course_magnetic_deg: f.f64(2)?,
            speed_mps: match f.f64(3)? {
                Some(k) => Some(k * KNOT_MPS),
                None => kmh.map(|v| v / 3.6),
            },
            mode: None,
        })
    }
}

fn parse_hdt(talker: [u8; 2], f: &Fields) -> Result<Hdt, Error> {
    let heading = f.f64(1)?;
    if heading.is_some_and(|h| !(0.0..=360.0).contains(&h)) {
        return Err(f.err(1, "a heading 0-360 degrees"));
    }
    Ok(Hdt {
        talker,
        heading_deg: heading,
    })
}

fn parse_gst(talker: [u8; 2], f: &Fields) -> Result<Gst, Error> {
    Ok(Gst {
        talker,
        time: f.time(1)?,
        rms: f.f64(2)?,
        sigma_major_m: f.f64(3)?,
        sigma_minor_m: f.f64(4)?,
        orientation_deg: f.f64(5)?,
        sigma_lat_m: f.f64(6)?,
        sigma_lon_m: f.f64(7)?,
        sigma_alt_m: f.f64(8)?,
    })
}
