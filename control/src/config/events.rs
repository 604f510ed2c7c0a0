//! `[[events]]`: scripted field conditions of the simulator — a GNSS fix that degrades under a
//! tree line, a wet patch where the wheels slip more, a receiver latency jump.
//!
//! Each entry has one trigger and any subset of settings:
//! - time: `at_s` (s since the start) with `duration_s`; without `duration_s` the event lasts
//!   until the next time-triggered event starts (by `at_s`), or to the end of the run;
//! - arc length: `from_m` ≤ s < `to_m` on the reference path, s being the projection of the
//!   TRUE pose. On a closed path the range repeats every lap (s is taken modulo the path
//!   length, so a range may also span the start: `from_m = 40, to_m = 50` on a 44 m loop
//!   covers [40, 44) and [0, 6)); on an open path s is compared as is (it is < 0 before the
//!   start and > length past the end).
//!
//! How the settings combine at a time is [`crate::field_events`]'s business; this is the
//! plain data and its checks.

use serde::{Deserialize, Serialize};

use crate::error::{check, finite, non_negative, positive, Error};
use crate::msg::fix_quality;

/// Most entries of `[[events]]`: the active ones are logged as a 64-bit mask.
pub const MAX_EVENTS: usize = 64;

/// The fix quality a receiver reports (NMEA GGA).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GnssQuality {
    RtkFixed,
    RtkFloat,
    Dgps,
    Gps,
    /// GGA quality 0: the receiver talks but has no usable position.
    None,
}

impl GnssQuality {
    /// Its NMEA GGA quality code ([`fix_quality`]).
    pub fn code(self) -> u32 {
        match self {
            GnssQuality::RtkFixed => fix_quality::RTK_FIXED,
            GnssQuality::RtkFloat => fix_quality::RTK_FLOAT,
            GnssQuality::Dgps => fix_quality::DGPS,
            GnssQuality::Gps => fix_quality::GPS,
            GnssQuality::None => fix_quality::NONE,
        }
    }

    /// Position noise σ per axis (m) of an event that sets this quality without
    /// `gnss_sigma_m`: RTK fixed the base `gps.noise_sigma_m`, float 0.1 m, DGPS 0.5 m,
    /// autonomous GPS 2 m (typical receiver specifications); no fix: 0 (nothing is measured).
    pub fn default_sigma_m(self, rtk_fixed_sigma_m: f64) -> f64 {
        match self {
            GnssQuality::RtkFixed => rtk_fixed_sigma_m,
            GnssQuality::RtkFloat => 0.1,
            GnssQuality::Dgps => 0.5,
            GnssQuality::Gps => 2.0,
            GnssQuality::None => 0.0,
        }
    }
}

/// One `[[events]]` entry.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventConfig {
    /// Label in the log and the report; absent: `event N`.
    pub name: Option<String>,
    /// Time trigger: start (s since the start of the run).
    pub at_s: Option<f64>,
    /// Time trigger: length (s); absent: until the next time-triggered event starts.
    pub duration_s: Option<f64>,
    /// Arc-length trigger: start of the range on the reference path (m).
    pub from_m: Option<f64>,
    /// Arc-length trigger: end of the range (m), > `from_m`.
    pub to_m: Option<f64>,
    /// Fix quality the receiver reports.
    pub gnss: Option<GnssQuality>,
    /// Position noise σ per axis (m); absent: the default of `gnss` (if set).
    pub gnss_sigma_m: Option<f64>,
    /// σ the receiver states in GST (m); absent: the noise σ; 0: no GST.
    pub gst_sigma_m: Option<f64>,
    /// `true`: the receiver is silent (no fixes at all).
    pub outage: Option<bool>,
    /// Receiver latency (s).
    pub latency_s: Option<f64>,
    /// Longitudinal slip ratio of each wheel, absolute, in [0, 1).
    pub slip_ratio_left: Option<f64>,
    pub slip_ratio_right: Option<f64>,
    /// Factor on the base slip ratios of `[plant]` (not with `slip_ratio_*`).
    pub slip_scale: Option<f64>,
    /// Side-slip gain (rad per m/s² of lateral acceleration), >= 0.
    pub side_slip_gain_rad_per_mps2: Option<f64>,
}

/// When an event applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// From `at_s` for `duration_s` (`None`: until the next time event).
    Time { at_s: f64, duration_s: Option<f64> },
    /// While the true pose's projection is in `[from_m, to_m)`.
    Range { from_m: f64, to_m: f64 },
}

impl EventConfig {
    /// The trigger of a validated entry.
    pub fn trigger(&self) -> Trigger {
        match (self.at_s, self.from_m, self.to_m) {
            (Some(at_s), _, _) => Trigger::Time {
                at_s,
                duration_s: self.duration_s,
            },
            (None, Some(from_m), Some(to_m)) => Trigger::Range { from_m, to_m },
            // Not reached after `validate`; an empty range is never active.
            _ => Trigger::Range {
                from_m: 0.0,
                to_m: 0.0,
            },
        }
    }

    /// Label of entry `i`: its `name`, else `event i`.
    pub fn label(&self, i: usize) -> String {
        self.name.clone().unwrap_or_else(|| format!("event {i}"))
    }

    /// Checks entry `i`; fields are named `events[i].field`. `base_slip` is `[plant]`'s
    /// `(left, right)` slip ratio, which `slip_scale` multiplies.
    pub fn validate(&self, i: usize, base_slip: (f64, f64)) -> Result<(), Error> {
        let f = |name: &str| format!("events[{i}].{name}");
        let time = self.at_s.is_some() || self.duration_s.is_some();
        let range = self.from_m.is_some() || self.to_m.is_some();
        if time == range {
            return Err(Error::invalid(format!(
                "events[{i}] needs exactly one trigger: at_s (with an optional duration_s) or \
                 from_m and to_m, got {}",
                if time { "both" } else { "neither" }
            )));
        }
        if time {
            let Some(at) = self.at_s else {
                return Err(Error::invalid(format!(
                    "events[{i}].duration_s needs events[{i}].at_s (the start, s)"
                )));
            };
            non_negative(&f("at_s"), at)?;
            if let Some(d) = self.duration_s {
                positive(&f("duration_s"), d)?;
            }
        } else {
            let (Some(a), Some(b)) = (self.from_m, self.to_m) else {
                return Err(Error::invalid(format!(
                    "events[{i}] needs both from_m and to_m (an arc-length range, m)"
                )));
            };
            finite(&f("from_m"), a)?;
            finite(&f("to_m"), b)?;
            check(b > a, &f("to_m"), &format!("> from_m = {a}"), b)?;
        }
        if let Some(s) = self.gnss_sigma_m {
            non_negative(&f("gnss_sigma_m"), s)?;
        }
        if let Some(s) = self.gst_sigma_m {
            non_negative(&f("gst_sigma_m"), s)?;
        }
        if let Some(l) = self.latency_s {
            non_negative(&f("latency_s"), l)?;
        }
        for (name, v) in [
            ("slip_ratio_left", self.slip_ratio_left),
            ("slip_ratio_right", self.slip_ratio_right),
        ] {
            if let Some(s) = v {
                check((0.0..1.0).contains(&s), &f(name), "in [0, 1)", s)?;
            }
        }
        if let Some(k) = self.slip_scale {
            if self.slip_ratio_left.is_some() || self.slip_ratio_right.is_some() {
                return Err(Error::invalid(format!(
                    "events[{i}] sets both slip_scale and slip_ratio_left/right: use one \
                     (slip_scale multiplies [plant]'s ratios, slip_ratio_* replace them)"
                )));
            }
            non_negative(&f("slip_scale"), k)?;
            let worst = base_slip.0.max(base_slip.1);
            check(
                k * worst < 1.0,
                &f("slip_scale"),
                &format!(
                    "< {} (the scaled slip ratio {worst} × slip_scale must be < 1)",
                    1.0 / worst
                ),
                k,
            )?;
        }
        if let Some(g) = self.side_slip_gain_rad_per_mps2 {
            non_negative(&f("side_slip_gain_rad_per_mps2"), g)?;
        }
        Ok(())
    }
}

/// Checks every entry and their number; `max_latency_s` bounds each `latency_s` (the
/// receiver's delay line, `gps.latency_s` × `gps.rate_hz` ≤ 1024 fixes).
pub fn validate(
    events: &[EventConfig],
    base_slip: (f64, f64),
    max_latency_s: f64,
) -> Result<(), Error> {
    if events.len() > MAX_EVENTS {
        return Err(Error::invalid(format!(
            "events: at most {MAX_EVENTS} entries, got {}; merge some",
            events.len()
        )));
    }
    for (i, e) in events.iter().enumerate() {
        e.validate(i, base_slip)?;
        if let Some(l) = e.latency_s {
            check(
                l <= max_latency_s,
                &format!("events[{i}].latency_s"),
                &format!("<= {max_latency_s} (1024 fixes in flight at gps.rate_hz)"),
                l,
            )?;
        }
    }
    Ok(())
}
