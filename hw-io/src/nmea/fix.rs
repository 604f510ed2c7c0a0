//! One fix per receiver epoch, assembled from the sentences of that epoch.
//!
//! A receiver sends several sentences per epoch — in its own order (u-blox: RMC, VTG, GGA,
//! GST; others GGA first) — and the estimator wants one fix: position and quality (GGA), σ
//! (GST), course and speed (RMC/VTG), heading (HDT). [`FixAssembler`] groups sentences by their
//! UTC time (HDT and VTG, which carry none, join the epoch in progress) and emits a
//! [`GnssFix`] as soon as the epoch is complete: it learns which sentence type ends an epoch
//! (the one seen just before the time changes) and from then on emits on that sentence, with
//! no added latency; until it has learned, or if that sentence goes missing, an epoch is
//! emitted when the next one begins. An epoch without GGA gives no fix.

use super::sentence::{Date, FixQuality, Gga, Gst, Hdt, Rmc, Sentence, UtcTime, Vtg};

/// A fix, in the receiver's terms (WGS84, degrees clockwise from north).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssFix {
    /// UTC time of the fix (GGA).
    pub time: UtcTime,
    /// UTC date (RMC), when sent.
    pub date: Option<Date>,
    /// Fix quality (GGA field 6).
    pub quality: FixQuality,
    /// Latitude, longitude (°); `None` without a fix.
    pub lat_deg: Option<f64>,
    /// Longitude (°).
    pub lon_deg: Option<f64>,
    /// Ellipsoidal height (m): GGA altitude above mean sea level + geoid separation.
    pub height_m: Option<f64>,
    /// 1-σ of latitude and longitude error (m) from GST of the same epoch.
    pub sigma_lat_m: Option<f64>,
    /// 1-σ of the longitude error (m).
    pub sigma_lon_m: Option<f64>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f64>,
    /// Satellites used.
    pub satellites: Option<u8>,
    /// Age of the differential corrections (s).
    pub correction_age_s: Option<f64>,
    /// Speed over ground (m/s, RMC or VTG).
    pub speed_mps: Option<f64>,
    /// Course over ground (° clockwise from north, RMC or VTG).
    pub course_deg: Option<f64>,
    /// True heading (° clockwise from north, HDT: a dual-antenna receiver).
    pub heading_deg: Option<f64>,
}

/// Converts an NMEA bearing (° clockwise from north) to an ENU angle (rad, counter-clockwise
/// from east, in `(−π, π]`), the convention of `Pose2::theta`.
///
/// ```
/// use furrow_hw_io::nmea::fix::bearing_to_enu_rad;
/// assert!((bearing_to_enu_rad(90.0)).abs() < 1e-12);           // east
/// assert!((bearing_to_enu_rad(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12); // north
/// ```
pub fn bearing_to_enu_rad(bearing_deg: f64) -> f64 {
    furrow_control::angle::wrap((90.0 - bearing_deg).to_radians())
}

impl GnssFix {
    /// A per-axis 1-σ (m): the larger of GST's latitude and longitude σ, else a typical value
    /// for the quality (RTK fixed 0.02, float 0.25, DGPS 0.5, others 2.0); `None` without fix.
    pub fn sigma_m(&self) -> Option<f64> {
        self.lat_deg?;
        if let (Some(a), Some(b)) = (self.sigma_lat_m, self.sigma_lon_m) {
            if a.is_finite() && b.is_finite() && a >= 0.0 && b >= 0.0 {
                return Some(a.max(b));
            }
        }
        Some(furrow_control::estimator::ekf::typical_gps_sigma_m(
            self.quality.code() as u32,
        ))
    }

    /// Heading in the ENU convention (rad): HDT if sent, else the course over ground when the
    /// speed is at least `min_speed_mps` (below it the course is noise).
    pub fn heading_enu_rad(&self, min_speed_mps: f64) -> Option<f64> {
        if let Some(h) = self.heading_deg.filter(|h| h.is_finite()) {
            return Some(bearing_to_enu_rad(h));
        }
        match (self.course_deg, self.speed_mps) {
            (Some(c), Some(v)) if c.is_finite() && v >= min_speed_mps => {
                Some(bearing_to_enu_rad(c))
            }
            _ => None,
        }
    }

    /// Whether the fix has a position of at least `min` quality in the order none < GPS <
    /// DGPS < RTK float < RTK fixed (other qualities count as GPS).
    pub fn at_least(&self, min: FixQuality) -> bool {
        let rank = |q: FixQuality| match q {
            FixQuality::Invalid => 0,
            FixQuality::Dgps | FixQuality::Pps => 2,
            FixQuality::RtkFloat => 3,
            FixQuality::RtkFixed => 4,
            _ => 1,
        };
        self.lat_deg.is_some() && rank(self.quality) >= rank(min)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Gga,
    Rmc,
    Vtg,
    Hdt,
    Gst,
}

#[derive(Debug, Clone, Copy, Default)]
struct Partial {
    gga: Option<Gga>,
    rmc: Option<Rmc>,
    vtg: Option<Vtg>,
    hdt: Option<Hdt>,
    gst: Option<Gst>,
}

impl Partial {
    fn build(&self) -> Option<GnssFix> {
        let g = self.gga?;
        let time = g.time?;
        let quality = g.quality.unwrap_or(FixQuality::Invalid);
        let has_fix = quality != FixQuality::Invalid;
        let pos = |x: Option<f64>| x.filter(|_| has_fix);
        let (speed, course) = match (self.rmc, self.vtg) {
            (Some(r), _) if r.speed_mps.is_some() => (r.speed_mps, r.course_deg),
            (_, Some(v)) => (v.speed_mps, v.course_true_deg),
            (Some(r), None) => (r.speed_mps, r.course_deg),
            (None, None) => (None, None),
        };
        let gst = self.gst.filter(|s| s.time.is_none_or(|t| t == time));
        Some(GnssFix {
            time,
            date: self.rmc.and_then(|r| r.date),
            quality,
            lat_deg: pos(g.lat_deg),
            lon_deg: pos(g.lon_deg).filter(|_| g.lat_deg.is_some()),
            height_m: pos(g.altitude_msl_m).map(|a| a + g.geoid_separation_m.unwrap_or(0.0)),
            sigma_lat_m: gst.and_then(|s| s.sigma_lat_m),
            sigma_lon_m: gst.and_then(|s| s.sigma_lon_m),
            hdop: g.hdop,
            satellites: g.satellites,
            correction_age_s: g.dgps_age_s,
            speed_mps: speed.filter(|_| has_fix),
            course_deg: course.filter(|_| has_fix),
            heading_deg: self.hdt.and_then(|h| h.heading_deg),
        })
    }
}

/// Groups sentences into epochs and emits one [`GnssFix`] per epoch (see the module doc).
///
/// ```
/// use furrow_hw_io::nmea::{fix::FixAssembler, Reader};
/// let text = b"$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n\
///              $GPGGA,123520,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*4D\r\n";
/// let (mut reader, mut fixes) = (Reader::new(), FixAssembler::new());
/// let mut n = 0;
/// for s in reader.push(text).flatten() {
///     fixes.push(&s, |f| { assert!(f.lat_deg.is_some()); n += 1; });
/// }
/// assert_eq!(n, 2); // the first when the second began, the second at once (GGA ends epochs)
/// ```
#[derive(Debug, Clone, Default)]
pub struct FixAssembler {
    cur: Partial,
    cur_time: Option<UtcTime>,
    emitted: bool,
    prev_kind: Option<Kind>,
    last_kind: Option<Kind>,
}

impl FixAssembler {
    /// Nothing learned yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one sentence; calls `on_fix` for each epoch it completes (at most two: the
    /// previous epoch if it had not been emitted, and this one).
    pub fn push(&mut self, s: &Sentence, mut on_fix: impl FnMut(GnssFix)) {
        let (kind, time) = match s {
            Sentence::Gga(g) => (Kind::Gga, g.time),
            Sentence::Rmc(r) => (Kind::Rmc, r.time),
            Sentence::Gst(g) => (Kind::Gst, g.time),
            Sentence::Vtg(_) => (Kind::Vtg, None),
            Sentence::Hdt(_) => (Kind::Hdt, None),
            _ => return,
        };
        if let Some(t) = time {
            if self.cur_time.is_some_and(|c| c != t) {
                self.last_kind = self.prev_kind;
                if !self.emitted {
                    if let Some(f) = self.cur.build() {
                        on_fix(f);
                    }
                }
                self.cur = Partial::default();
                self.emitted = false;
            }
            self.cur_time = Some(t);
        }
        match *s {
            Sentence::Gga(g) => self.cur.gga = Some(g),
            Sentence::Rmc(r) => self.cur.rmc = Some(r),
            Sentence::Gst(g) => self.cur.gst = Some(g),
            Sentence::Vtg(v) => self.cur.vtg = Some(v),
            Sentence::Hdt(h) => self.cur.hdt = Some(h),
            _ => {}
        }
        self.prev_kind = Some(kind);
        if !self.emitted && self.last_kind == Some(kind) {
            if let Some(f) = self.cur.build() {
                self.emitted = true;
                on_fix(f);
            }
        }
    }

    /// Emits the epoch in progress if it has not been (call when the stream has been quiet
    /// for longer than an epoch, e.g. before a gap).
    pub fn flush(&mut self, mut on_fix: impl FnMut(GnssFix)) {
        if !self.emitted {
            if let Some(f) = self.cur.build() {
                self.emitted = true;
                on_fix(f);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulator::nmea_out::{write_epoch, Epoch, Sentences};
    use crate::nmea::Reader;
    use furrow_control::geodesy::LocalFrame;

    fn epoch(i: u32, quality: FixQuality) -> Epoch {
        Epoch {
            unix_s: 1_777_593_600.0 + 0.2 * i as f64,
            east_m: 1.0 + i as f64,
            north_m: 2.0,
            sigma_m: 0.01 * (i + 1) as f64,
            gst: true,
            quality,
            course_rad: 0.0,
            speed_mps: 5.0,
            heading_rad: 0.1 * i as f64,
        }
    }

    /// Sentences in u-blox order (RMC, VTG, GGA, GST, HDT): each epoch's fix carries that
    /// epoch's σ and heading, and from the second epoch on it comes out at its last sentence.
    #[test]
    fn groups_by_epoch_in_receiver_order() {
        let frame = LocalFrame::new(32.0, 118.8, 5.0);
        let which = Sentences {
            vtg: true,
            hdt: true,
            ..Sentences::default()
        };
        let mut r = Reader::new();
        let mut a = FixAssembler::new();
        let mut fixes: Vec<(usize, GnssFix)> = Vec::new();
        let mut count = 0;
        for i in 0..4 {
            let mut text = String::new();
            write_epoch(&epoch(i, FixQuality::RtkFixed), &frame, &which, &mut text);
            // Reorder to RMC, VTG, GGA, GST, HDT.
            let lines: Vec<&str> = text.split_inclusive('\n').collect();
            let ordered = [lines[1], lines[2], lines[0], lines[3], lines[4]].concat();
            for s in r.push(ordered.as_bytes()).flatten() {
                count += 1;
                a.push(&s, |f| fixes.push((count, f)));
            }
        }
        assert_eq!(r.counters().accepted, 20);
        // Epoch 0 is emitted when epoch 1's RMC arrives (sentence 6); then every epoch at its
        // HDT, the learned last sentence (10, 15, 20).
        let at: Vec<usize> = fixes.iter().map(|(c, _)| *c).collect();
        assert_eq!(at, [6, 10, 15, 20]);
        for (i, (_, f)) in fixes.iter().enumerate() {
            let enu = frame.to_enu(f.lat_deg.unwrap(), f.lon_deg.unwrap(), f.height_m.unwrap());
            assert!((enu.x - (1.0 + i as f64)).abs() < 1e-3, "{enu}");
            assert!((f.sigma_m().unwrap() - 0.01 * (i + 1) as f64).abs() < 1e-12);
            let h = f.heading_enu_rad(0.5).unwrap();
            assert!((h - 0.1 * i as f64).abs() < 1e-3, "{h}");
            assert_eq!(f.quality, FixQuality::RtkFixed);
            assert!((f.speed_mps.unwrap() - 5.0).abs() < 1e-3);
        }
    }

    #[test]
    fn no_fix_and_quality_ranks() {
        let frame = LocalFrame::new(32.0, 118.8, 5.0);
        let mut r = Reader::new();
        let mut a = FixAssembler::new();
        let mut fixes = Vec::new();
        for (i, q) in [
            FixQuality::RtkFixed,
            FixQuality::RtkFloat,
            FixQuality::Invalid,
        ]
        .into_iter()
        .enumerate()
        {
            let mut text = String::new();
            write_epoch(
                &epoch(i as u32, q),
                &frame,
                &Sentences::default(),
                &mut text,
            );
            for s in r.push(text.as_bytes()).flatten() {
                a.push(&s, |f| fixes.push(f));
            }
        }
        a.flush(|f| fixes.push(f));
        assert_eq!(fixes.len(), 3);
        assert!(fixes[0].at_least(FixQuality::RtkFixed));
        assert!(
            !fixes[1].at_least(FixQuality::RtkFixed) && fixes[1].at_least(FixQuality::RtkFloat)
        );
        assert!(!fixes[2].at_least(FixQuality::Gps));
        assert_eq!(fixes[2].sigma_m(), None);
        assert_eq!(fixes[2].heading_enu_rad(0.0), None);
        // HDT absent: heading from the course at speed (course_rad 0 = east), not below it.
        assert!(fixes[0].heading_enu_rad(1.0).unwrap().abs() < 1e-3);
        assert_eq!(fixes[0].heading_enu_rad(10.0), None);
    }
}
