//! NMEA 0183 sentence writer: the parser's types back to text, with the `*hh` checksum.
//!
//! Used by the device emulator (`furrow emulate`) to play a receiver, and by tests to produce
//! sentences that the [`parse`](super::parse) function must read back. Each `write_*` function
//! appends one complete line, `$` … `*hh\r\n`, to a `String`; a field that is `None` (or a
//! non-finite number) is left empty, as receivers do when they have no value.
//!
//! Precision is that of a high-precision RTK receiver (u-blox ZED-F9P "high precision" mode,
//! Trimble): latitude and longitude with 7 decimals of arc minutes (1e-7′ = 0.19 mm of
//! latitude), so that centimetre noise is not hidden by rounding; time to the centisecond.
//! Such GGA lines are up to ~90 characters, over NMEA's 82, which the parser accepts (its
//! limit is [`MAX_LINE`](super::MAX_LINE) = 128) as real RTK receivers need.
//!
//! ```
//! use furrow_hw_io::nmea::{parse, writer, Hdt, Sentence};
//! let mut s = String::new();
//! writer::write_hdt(&Hdt { talker: *b"GP", heading_deg: Some(274.07) }, &mut s);
//! assert_eq!(s, "$GPHDT,274.07,T*03\r\n");
//! let Ok(Sentence::Hdt(h)) = parse(s.trim_end().as_bytes()) else { panic!() };
//! assert_eq!(h.heading_deg, Some(274.07));
//! ```

use super::sentence::{Date, FaaMode, FixQuality, Gga, Gst, Hdt, Rmc, RmcStatus, UtcTime, Vtg};
use core::fmt::Write;

/// Knots per metre per second (1 kn = 1852 m / 3600 s).
const KNOTS_PER_MPS: f64 = 3600.0 / 1852.0;

/// XOR of the bytes between the start character and `*`: `body` excludes both.
///
/// ```
/// assert_eq!(furrow_hw_io::nmea::writer::checksum(b"GPHDT,274.07,T"), 0x03);
/// ```
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0u8, |a, &b| a ^ b)
}

/// Appends `$body*hh\r\n`.
///
/// ```
/// let mut s = String::new();
/// furrow_hw_io::nmea::writer::write_line("GPHDT,274.07,T", &mut s);
/// assert_eq!(s, "$GPHDT,274.07,T*03\r\n");
/// ```
pub fn write_line(body: &str, out: &mut String) {
    let _ = write!(out, "${body}*{:02X}\r\n", checksum(body.as_bytes()));
}

/// Starts a sentence body: talker (two ASCII letters, `GP` if not) and type.
fn begin(talker: [u8; 2], kind: &str) -> String {
    let t = if talker.iter().all(u8::is_ascii_uppercase) {
        talker
    } else {
        *b"GP"
    };
    let mut b = String::with_capacity(96);
    b.push(t[0] as char);
    b.push(t[1] as char);
    b.push_str(kind);
    b
}

fn push_num(b: &mut String, x: Option<f64>, decimals: usize) {
    b.push(',');
    if let Some(x) = x.filter(|x| x.is_finite()) {
        let _ = write!(b, "{x:.decimals$}");
    }
}

fn push_time(b: &mut String, t: Option<UtcTime>) {
    b.push(',');
    if let Some(t) = t {
        // Centiseconds, truncated so that 59.999 s never prints as 60.00.
        let cs = (t.nanos / 10_000_000).min(99);
        let _ = write!(
            b,
            "{:02}{:02}{:02}.{:02}",
            t.hour.min(23),
            t.minute.min(59),
            t.second.min(60),
            cs
        );
    }
}

fn push_date(b: &mut String, d: Option<Date>) {
    b.push(',');
    if let Some(d) = d {
        let _ = write!(
            b,
            "{:02}{:02}{:02}",
            d.day.min(31),
            d.month.min(12),
            d.year % 100
        );
    }
}

/// `ddmm.mmmmmmm,N` (or `dddmm.…,E` when `lon`); empty fields for `None`/non-finite.
fn push_angle(b: &mut String, deg: Option<f64>, lon: bool) {
    let limit = if lon { 180.0 } else { 90.0 };
    match deg.filter(|d| d.is_finite() && d.abs() <= limit) {
        None => b.push_str(",,"),
        Some(d) => {
            // Integer units of 1e-7 arc minutes, so that rounding never prints 60 minutes.
            let u = (d.abs() * 60.0e7).round() as u64;
            let (whole, rem) = (u / 600_000_000, u % 600_000_000);
            let (min, frac) = (rem / 10_000_000, rem % 10_000_000);
            let hemi = match (lon, d < 0.0) {
                (false, false) => 'N',
                (false, true) => 'S',
                (true, false) => 'E',
                (true, true) => 'W',
            };
            if lon {
                let _ = write!(b, ",{whole:03}{min:02}.{frac:07},{hemi}");
            } else {
                let _ = write!(b, ",{whole:02}{min:02}.{frac:07},{hemi}");
            }
        }
    }
}

fn faa_char(m: FaaMode) -> char {
    match m {
        FaaMode::Autonomous => 'A',
        FaaMode::Differential => 'D',
        FaaMode::Estimated => 'E',
        FaaMode::RtkFloat => 'F',
        FaaMode::Manual => 'M',
        FaaMode::NotValid => 'N',
        FaaMode::Precise => 'P',
        FaaMode::RtkFixed => 'R',
        FaaMode::Simulator => 'S',
    }
}

/// The FAA mode a receiver reports with a GGA quality (RMC/VTG field "mode").
///
/// ```
/// use furrow_hw_io::nmea::{writer::faa_mode_for, FaaMode, FixQuality};
/// assert_eq!(faa_mode_for(FixQuality::RtkFloat), FaaMode::RtkFloat);
/// ```
pub fn faa_mode_for(q: FixQuality) -> FaaMode {
    match q {
        FixQuality::Invalid => FaaMode::NotValid,
        FixQuality::Gps => FaaMode::Autonomous,
        FixQuality::Dgps => FaaMode::Differential,
        FixQuality::Pps => FaaMode::Precise,
        FixQuality::RtkFixed => FaaMode::RtkFixed,
        FixQuality::RtkFloat => FaaMode::RtkFloat,
        FixQuality::DeadReckoning => FaaMode::Estimated,
        FixQuality::Manual => FaaMode::Manual,
        FixQuality::Simulator => FaaMode::Simulator,
    }
}

/// Appends a GGA line. Altitude and geoid separation in metres with 3 decimals, HDOP with 2.
///
/// ```
/// use furrow_hw_io::nmea::{parse, writer, FixQuality, Gga, Sentence, UtcTime};
/// let gga = Gga {
///     talker: *b"GN",
///     time: Some(UtcTime { hour: 12, minute: 35, second: 19, nanos: 0 }),
///     lat_deg: Some(48.1173), lon_deg: Some(-11.516666666),
///     quality: Some(FixQuality::RtkFixed), satellites: Some(12), hdop: Some(0.6),
///     altitude_msl_m: Some(545.4), geoid_separation_m: Some(46.9),
///     dgps_age_s: Some(1.0), dgps_station: Some(0),
/// };
/// let mut s = String::new();
/// writer::write_gga(&gga, &mut s);
/// assert!(s.starts_with("$GNGGA,123519.00,4807.0380000,N,01131.0000000,W,4,12,0.60,545.400,M,"));
/// let Ok(Sentence::Gga(back)) = parse(s.trim_end().as_bytes()) else { panic!("{s}") };
/// assert_eq!(back.quality, Some(FixQuality::RtkFixed));
/// assert!((back.lon_deg.unwrap() + 11.516666666).abs() < 1e-8);
/// ```
pub fn write_gga(g: &Gga, out: &mut String) {
    let mut b = begin(g.talker, "GGA");
    push_time(&mut b, g.time);
    push_angle(&mut b, g.lat_deg, false);
    push_angle(&mut b, g.lon_deg, true);
    b.push(',');
    if let Some(q) = g.quality {
        let _ = write!(b, "{}", q.code());
    }
    b.push(',');
    if let Some(n) = g.satellites {
        let _ = write!(b, "{n:02}");
    }
    push_num(&mut b, g.hdop, 2);
    push_num(&mut b, g.altitude_msl_m, 3);
    b.push_str(",M");
    push_num(&mut b, g.geoid_separation_m, 3);
    b.push_str(",M");
    push_num(&mut b, g.dgps_age_s, 1);
    b.push(',');
    if let Some(s) = g.dgps_station {
        let _ = write!(b, "{:04}", s.min(9999));
    }
    write_line(&b, out);
}

/// Appends an RMC line (NMEA 2.3 form, with the mode field). Speed is written in knots with 3
/// decimals, course in degrees with 2.
///
/// ```
/// use furrow_hw_io::nmea::{parse, writer, Rmc, RmcStatus, Sentence};
/// let rmc = Rmc { talker: *b"GN", time: None, status: Some(RmcStatus::Invalid), lat_deg: None,
///     lon_deg: None, speed_mps: None, course_deg: None, date: None,
///     magnetic_variation_deg: None, mode: None, irregular: false };
/// let mut s = String::new();
/// writer::write_rmc(&rmc, &mut s);
/// assert_eq!(s, "$GNRMC,,V,,,,,,,,,,*03\r\n");
/// assert!(matches!(parse(s.trim_end().as_bytes()), Ok(Sentence::Rmc(_))));
/// ```
pub fn write_rmc(r: &Rmc, out: &mut String) {
    let mut b = begin(r.talker, "RMC");
    push_time(&mut b, r.time);
    b.push(',');
    match r.status {
        Some(RmcStatus::Valid) => b.push('A'),
        Some(RmcStatus::Invalid) => b.push('V'),
        None => {}
    }
    push_angle(&mut b, r.lat_deg, false);
    push_angle(&mut b, r.lon_deg, true);
    push_num(&mut b, r.speed_mps.map(|v| v * KNOTS_PER_MPS), 3);
    push_num(&mut b, r.course_deg, 2);
    push_date(&mut b, r.date);
    match r.magnetic_variation_deg.filter(|m| m.is_finite()) {
        Some(m) => {
            let _ = write!(b, ",{:.1},{}", m.abs(), if m < 0.0 { 'W' } else { 'E' });
        }
        None => b.push_str(",,"),
    }
    b.push(',');
    if let Some(m) = r.mode {
        b.push(faa_char(m));
    }
    write_line(&b, out);
}

/// Appends a VTG line (course true and magnetic, speed in knots and km/h, mode).
///
/// ```
/// use furrow_hw_io::nmea::{parse, writer, Sentence, Vtg};
/// let mut s = String::new();
/// writer::write_vtg(&Vtg { talker: *b"GP", course_true_deg: Some(54.7), course_magnetic_deg: None,
///     speed_mps: Some(1.0), mode: None }, &mut s);
/// let Ok(Sentence::Vtg(v)) = parse(s.trim_end().as_bytes()) else { panic!("{s}") };
/// assert!((v.speed_mps.unwrap() - 1.0).abs() < 1e-3);
/// ```
pub fn write_vtg(v: &Vtg, out: &mut String) {
    let mut b = begin(v.talker, "VTG");
    push_num(&mut b, v.course_true_deg, 2);
    b.push_str(",T");
    push_num(&mut b, v.course_magnetic_deg, 2);
    b.push_str(",M");
    push_num(&mut b, v.speed_mps.map(|s| s * KNOTS_PER_MPS), 3);
    b.push_str(",N");
    push_num(&mut b, v.speed_mps.map(|s| s * 3.6), 3);
    b.push_str(",K");
    b.push(',');
    if let Some(m) = v.mode {
        b.push(faa_char(m));
    }
    write_line(&b, out);
}

/// Appends an HDT line (true heading, degrees clockwise from north, 2 decimals).
pub fn write_hdt(h: &Hdt, out: &mut String) {
    let mut b = begin(h.talker, "HDT");
    push_num(&mut b, h.heading_deg, 2);
    b.push_str(",T");
    write_line(&b, out);
}

/// Appends a GST line (pseudorange error statistics; σ in metres with 3 decimals).
///
/// ```
/// use furrow_hw_io::nmea::{parse, writer, Gst, Sentence};
/// let gst = Gst { talker: *b"GN", time: None, rms: Some(0.01), sigma_major_m: Some(0.02),
///     sigma_minor_m: Some(0.02), orientation_deg: Some(0.0), sigma_lat_m: Some(0.02),
///     sigma_lon_m: Some(0.02), sigma_alt_m: Some(0.04) };
/// let mut s = String::new();
/// writer::write_gst(&gst, &mut s);
/// let Ok(Sentence::Gst(back)) = parse(s.trim_end().as_bytes()) else { panic!("{s}") };
/// assert_eq!(back.sigma_lat_m, Some(0.02));
/// ```
pub fn write_gst(g: &Gst, out: &mut String) {
    let mut b = begin(g.talker, "GST");
    push_time(&mut b, g.time);
    push_num(&mut b, g.rms, 3);
    push_num(&mut b, g.sigma_major_m, 3);
    push_num(&mut b, g.sigma_minor_m, 3);
    push_num(&mut b, g.orientation_deg, 1);
    push_num(&mut b, g.sigma_lat_m, 3);
    push_num(&mut b, g.sigma_lon_m, 3);
    push_num(&mut b, g.sigma_alt_m, 3);
    write_line(&b, out);
}

/// UTC date and time of day of a Unix time (s, to the millisecond; negative times are clamped
/// to the epoch).
/// Civil calendar from days since 1970-01-01 (H. Hinnant's `civil_from_days`).
///
/// ```
/// use furrow_hw_io::nmea::writer::utc_from_unix;
/// let (d, t) = utc_from_unix(1_777_593_600.25); // 2026-05-01T00:00:00.25Z
/// assert_eq!((d.year, d.month, d.day), (2026, 5, 1));
/// assert_eq!((t.hour, t.minute, t.second, t.nanos), (0, 0, 0, 250_000_000));
/// ```
pub fn utc_from_unix(unix_s: f64) -> (Date, UtcTime) {
    let s = if unix_s.is_finite() && unix_s > 0.0 {
        unix_s.min(253_402_300_799.0) // 9999-12-31T23:59:59Z
    } else {
        0.0
    };
    // Rounded to the millisecond: an f64 Unix time of today resolves only ~0.24 µs, so
    // 1777593600.3 is stored as …600.29999995, which must still print as .30, not .29.
    let ms = (s * 1000.0).round() as i64;
    let nanos = (ms.rem_euclid(1000) * 1_000_000) as u32;
    let secs = ms.div_euclid(1000);
    let (days, sod) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u8;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u8;
    let year = (yoe + era * 400 + i64::from(month <= 2)) as u16;
    (
        Date { year, month, day },
        UtcTime {
            hour: (sod / 3600) as u8,
            minute: (sod / 60 % 60) as u8,
            second: (sod % 60) as u8,
            nanos,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nmea::{parse, Sentence};

    #[test]
    fn civil_dates_against_known_days() {
        // Reference points: the Unix epoch, a leap day, and the turn of a century rule year.
        let (d, _) = utc_from_unix(0.0);
        assert_eq!((d.year, d.month, d.day), (1970, 1, 1));
        let (d, t) = utc_from_unix(951_782_400.0 + 86_399.0); // 2000-02-29T23:59:59Z
        assert_eq!(
            (d.year, d.month, d.day, t.hour, t.second),
            (2000, 2, 29, 23, 59)
        );
        let (d, _) = utc_from_unix(4_107_542_400.0); // 2100-03-01, 2100 is not a leap year
        assert_eq!((d.year, d.month, d.day), (2100, 3, 1));
        // A tenth of a second that f64 stores just below itself still prints as .30.
        let (_, t) = utc_from_unix(1_777_593_600.0 + 0.3);
        let mut s = String::new();
        push_time(&mut s, Some(t));
        assert_eq!(s, ",000000.30");
    }

    #[test]
    fn angles_round_trip_to_a_tenth_of_a_millimetre() {
        // 1e-7 arc minute = 1.67e-9 degree; half of that is the worst rounding.
        for &(lat, lon) in &[
            (32.0583, 118.7965),
            (-33.8688, -151.2093),
            (0.0, -0.0),
            (89.99999999, 179.99999999),
            (12.999999999, 7.9999999999),
        ] {
            let g = Gga {
                talker: *b"GN",
                time: None,
                lat_deg: Some(lat),
                lon_deg: Some(lon),
                quality: Some(FixQuality::RtkFixed),
                satellites: Some(9),
                hdop: Some(0.7),
                altitude_msl_m: Some(10.0),
                geoid_separation_m: Some(0.0),
                dgps_age_s: None,
                dgps_station: None,
            };
            let mut s = String::new();
            write_gga(&g, &mut s);
            assert!(s.len() <= crate::nmea::MAX_LINE + 2, "{s}");
            let Ok(Sentence::Gga(b)) = parse(s.trim_end().as_bytes()) else {
                panic!("{s}")
            };
            assert!((b.lat_deg.unwrap() - lat).abs() <= 0.84e-9, "{s}");
            assert!((b.lon_deg.unwrap() - lon).abs() <= 0.84e-9, "{s}");
        }
    }

    #[test]
    fn empty_fix_is_parsed_as_no_fix() {
        let g = Gga {
            talker: *b"GP",
            time: None,
            lat_deg: None,
            lon_deg: None,
            quality: Some(FixQuality::Invalid),
            satellites: Some(0),
            hdop: None,
            altitude_msl_m: None,
            geoid_separation_m: None,
            dgps_age_s: None,
            dgps_station: None,
        };
        let mut s = String::new();
        write_gga(&g, &mut s);
        assert_eq!(s, "$GPGGA,,,,,,0,00,,,M,,M,,*66\r\n");
        let Ok(Sentence::Gga(b)) = parse(s.trim_end().as_bytes()) else {
            panic!("{s}")
        };
        assert_eq!(b.quality, Some(FixQuality::Invalid));
        assert_eq!(b.lat_deg, None);
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use crate::nmea::{parse, Sentence};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 5_000, ..ProptestConfig::default() })]
        /// Write → parse is the identity to the written precision, for any position, time of
        /// day, quality and σ (an independent check of both directions: the parser was
        /// validated against gpsd on real receivers).
        #[test]
        fn gga_and_gst_round_trip(lat in -90.0f64..=90.0, lon in -180.0f64..=180.0,
                                  alt in -500.0f64..9000.0, sod in 0u32..86_400,
                                  cs in 0u32..100, q in 0u8..9, sigma in 0.0f64..50.0) {
            let quality = [FixQuality::Invalid, FixQuality::Gps, FixQuality::Dgps,
                FixQuality::Pps, FixQuality::RtkFixed, FixQuality::RtkFloat,
                FixQuality::DeadReckoning, FixQuality::Manual, FixQuality::Simulator][q as usize];
            let time = UtcTime { hour: (sod / 3600) as u8, minute: (sod / 60 % 60) as u8,
                second: (sod % 60) as u8, nanos: cs * 10_000_000 };
            let g = Gga { talker: *b"GN", time: Some(time), lat_deg: Some(lat), lon_deg: Some(lon),
                quality: Some(quality), satellites: Some(12), hdop: Some(0.8),
                altitude_msl_m: Some(alt), geoid_separation_m: Some(-3.5),
                dgps_age_s: Some(1.0), dgps_station: Some(7) };
            let mut s = String::new();
            write_gga(&g, &mut s);
            let Ok(Sentence::Gga(b)) = parse(s.trim_end().as_bytes()) else {
                return Err(TestCaseError::fail(s));
            };
            prop_assert_eq!(b.time, Some(time));
            prop_assert_eq!(b.quality, Some(quality));
            // Half a unit of the 7th decimal of arc minutes, in degrees.
            prop_assert!((b.lat_deg.unwrap() - lat).abs() <= 0.84e-9);
            prop_assert!((b.lon_deg.unwrap() - lon).abs() <= 0.84e-9);
            prop_assert!((b.altitude_msl_m.unwrap() - alt).abs() <= 5.0e-4);
            let gst = Gst { talker: *b"GP", time: Some(time), rms: Some(sigma),
                sigma_major_m: Some(sigma), sigma_minor_m: Some(sigma), orientation_deg: Some(0.0),
                sigma_lat_m: Some(sigma), sigma_lon_m: Some(sigma), sigma_alt_m: Some(sigma) };
            let mut s = String::new();
            write_gst(&gst, &mut s);
            let Ok(Sentence::Gst(b)) = parse(s.trim_end().as_bytes()) else {
                return Err(TestCaseError::fail(s));
            };
            prop_assert!((b.sigma_lat_m.unwrap() - sigma).abs() <= 5.0e-4);
        }
    }
}
