//! What the emulated receiver sends for one fix: GGA, RMC and optionally VTG, GST, HDT.

use crate::nmea::writer::{
    faa_mode_for, utc_from_unix, write_gga, write_gst, write_hdt, write_rmc, write_vtg,
};
use crate::nmea::{FixQuality, Gga, Gst, Hdt, Rmc, RmcStatus, Vtg};
use furrow_control::geodesy::LocalFrame;
use nalgebra::Vector3;

/// Which sentences to send.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sentences {
    /// Talker (`GN` for a multi-constellation receiver).
    pub talker: [u8; 2],
    /// VTG (course and speed).
    pub vtg: bool,
    /// GST (σ of the position).
    pub gst: bool,
    /// HDT (true heading, as from a dual-antenna receiver).
    pub hdt: bool,
}

impl Default for Sentences {
    /// GN talker, GGA + RMC + GST, no VTG or HDT.
    fn default() -> Self {
        Sentences {
            talker: *b"GN",
            vtg: false,
            gst: true,
            hdt: false,
        }
    }
}

/// One epoch of the receiver, in the local frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Epoch {
    /// Unix time of the fix (s).
    pub unix_s: f64,
    /// Measured east, north (m, local ENU).
    pub east_m: f64,
    /// Measured north (m).
    pub north_m: f64,
    /// Stated 1-σ horizontal accuracy per axis (m), sent in GST.
    pub sigma_m: f64,
    /// The receiver sends GST for this epoch (with `Sentences::gst`).
    pub gst: bool,
    /// Fix quality; `Invalid` sends empty position fields.
    pub quality: FixQuality,
    /// Course over ground (rad, counter-clockwise from east; NaN if unknown).
    pub course_rad: f64,
    /// Speed over ground (m/s; NaN if unknown).
    pub speed_mps: f64,
    /// True heading of the robot (rad, counter-clockwise from east), for HDT.
    pub heading_rad: f64,
}

/// NMEA degrees clockwise from north in `[0, 360)` of an angle counter-clockwise from east.
pub fn nmea_bearing_deg(theta_rad: f64) -> f64 {
    let d = (90.0 - theta_rad.to_degrees()).rem_euclid(360.0);
    if d >= 359.995 {
        0.0
    } else {
        d
    }
}

/// Appends the sentences of `e` to `out`; positions through `frame` (WGS84, exact).
pub fn write_epoch(e: &Epoch, frame: &LocalFrame, which: &Sentences, out: &mut String) {
    let (date, time) = utc_from_unix(e.unix_s);
    let valid = e.quality != FixQuality::Invalid;
    let (lat, lon, h) = frame.from_enu(&Vector3::new(e.east_m, e.north_m, 0.0));
    let pos = |x: f64| valid.then_some(x);
    let course = (e.course_rad.is_finite() && valid).then(|| nmea_bearing_deg(e.course_rad));
    let speed = (e.speed_mps.is_finite() && valid).then_some(e.speed_mps);
    let mode = Some(faa_mode_for(e.quality));
    let (sats, hdop) = match e.quality {
        FixQuality::Invalid => (0, None),
        FixQuality::RtkFixed | FixQuality::RtkFloat => (18, Some(0.6)),
        _ => (10, Some(1.1)),
    };
    let rtk = matches!(e.quality, FixQuality::RtkFixed | FixQuality::RtkFloat);
    write_gga(
        &Gga {
            talker: which.talker,
            time: Some(time),
            lat_deg: pos(lat),
            lon_deg: pos(lon),
            quality: Some(e.quality),
            satellites: Some(sats),
            hdop,
            altitude_msl_m: pos(h),
            geoid_separation_m: pos(0.0),
            dgps_age_s: rtk.then_some(1.0),
            dgps_station: rtk.then_some(0),
        },
        out,
    );
    write_rmc(
        &Rmc {
            talker: which.talker,
            time: Some(time),
            status: Some(if valid {
                RmcStatus::Valid
            } else {
                RmcStatus::Invalid
            }),
            lat_deg: pos(lat),
            lon_deg: pos(lon),
            speed_mps: speed,
            course_deg: course,
            date: Some(date),
            magnetic_variation_deg: None,
            mode,
            irregular: false,
        },
        out,
    );
    if which.vtg {
        write_vtg(
            &Vtg {
                talker: which.talker,
                course_true_deg: course,
                course_magnetic_deg: None,
                speed_mps: speed,
                mode,
            },
            out,
        );
    }
    if which.gst && e.gst && valid {
        write_gst(
            &Gst {
                talker: which.talker,
                time: Some(time),
                rms: Some(e.sigma_m),
                sigma_major_m: Some(e.sigma_m),
                sigma_minor_m: Some(e.sigma_m),
                orientation_deg: Some(0.0),
                sigma_lat_m: Some(e.sigma_m),
                sigma_lon_m: Some(e.sigma_m),
                sigma_alt_m: Some(2.0 * e.sigma_m),
            },
            out,
        );
    }
    if which.hdt && valid && e.heading_rad.is_finite() {
        write_hdt(
            &Hdt {
                talker: which.talker,
                heading_deg: Some(nmea_bearing_deg(e.heading_rad)),
            },
            out,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nmea::{Reader, Sentence};

    #[test]
    fn bearings() {
        use std::f64::consts::FRAC_PI_2;
        // East is 90°, north 0°, west 270°, south 180°.
        assert!((nmea_bearing_deg(0.0) - 90.0).abs() < 1e-12);
        assert!(nmea_bearing_deg(FRAC_PI_2).abs() < 1e-12);
        assert!((nmea_bearing_deg(std::f64::consts::PI) - 270.0).abs() < 1e-12);
        assert!((nmea_bearing_deg(-FRAC_PI_2) - 180.0).abs() < 1e-12);
    }

    #[test]
    fn epoch_parses_back_to_its_local_position() {
        let frame = LocalFrame::new(32.0583, 118.7965, 10.0);
        let e = Epoch {
            unix_s: 1_777_593_600.2,
            east_m: 7.1234,
            north_m: -3.4567,
            sigma_m: 0.01,
            gst: true,
            quality: FixQuality::RtkFixed,
            course_rad: 1.0,
            speed_mps: 1.0,
            heading_rad: 1.0,
        };
        let mut s = String::new();
        let all = Sentences {
            vtg: true,
            hdt: true,
            ..Sentences::default()
        };
        write_epoch(&e, &frame, &all, &mut s);
        let mut r = Reader::new();
        let got: Vec<Sentence> = r.push(s.as_bytes()).flatten().collect();
        assert_eq!(got.len(), 5, "{s}");
        let Sentence::Gga(g) = got[0] else { panic!() };
        let enu = frame.to_enu(
            g.lat_deg.unwrap(),
            g.lon_deg.unwrap(),
            g.altitude_msl_m.unwrap(),
        );
        // Rounding: 1e-7 arc minute (≤ 0.19 mm) and the 1 mm of altitude.
        assert!(
            (enu.x - e.east_m).abs() < 5e-4 && (enu.y - e.north_m).abs() < 5e-4,
            "{enu}"
        );
        assert!((g.time.unwrap().seconds_of_day() - 0.2).abs() < 1e-9);
        let Sentence::Hdt(h) = got[4] else { panic!() };
        assert!((h.heading_deg.unwrap() - nmea_bearing_deg(1.0)).abs() < 0.006);
    }
}
