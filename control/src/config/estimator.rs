//! `[estimator]`: which pose the controller gets and how fixes are used.

use serde::{Deserialize, Serialize};

use crate::error::{check, non_negative, positive, Error};
use crate::estimator::ekf::EkfParams;

/// Which pose the controller gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// The simulator's ground truth (the paper's simulations).
    #[default]
    Truth,
    /// Wheel odometry at the control rate, corrected by each GPS fix (`"gps"` is accepted too).
    #[serde(alias = "gps")]
    GpsOdometry,
    /// Extended Kalman filter: odometry prediction, gated GPS updates at the fix's epoch.
    Ekf,
}

/// `[estimator]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    #[serde(default)]
    pub kind: EstimatorKind,
    /// Fraction of the GPS position innovation applied per fix, in (0, 1].
    #[serde(default = "default_pos_gain")]
    pub position_gain: f64,
    /// Fraction of the GPS course innovation applied per fix when moving, in [0, 1].
    #[serde(default = "default_heading_gain")]
    pub heading_gain: f64,
    /// Fixes of lower quality are ignored: `"gps"` (any fix), `"dgps"`, `"rtk_float"`, or
    /// `"rtk_fixed"` (centimetre fixes only).
    #[serde(default)]
    pub min_fix_quality: MinFixQuality,
    /// 1-σ of a dual-antenna receiver's true heading (rad) for the EKF: 0.01 rad ≈ 0.6°, a
    /// 1 m baseline in RTK.
    #[serde(default = "default_heading_sigma")]
    pub heading_sigma_rad: f64,
    /// EKF: estimate each wheel's slip and the side-slip gain online.
    #[serde(default = "super::yes")]
    pub estimate_slip: bool,
    /// EKF: how fast the slip may change (random walk density, 1/√s).
    #[serde(default = "default_slip_walk")]
    pub slip_random_walk_per_sqrt_s: f64,
    /// EKF: fixes rejected by the gate for this long (s), agreeing with each other, re-anchor
    /// the filter on them.
    #[serde(default = "default_reanchor")]
    pub reanchor_after_s: f64,
}

fn default_slip_walk() -> f64 {
    EkfParams::with_track_width(1.0).slip_random_walk_per_sqrt_s
}
fn default_reanchor() -> f64 {
    EkfParams::with_track_width(1.0).reanchor_after_s
}

fn default_heading_sigma() -> f64 {
    0.01
}

/// The lowest GPS fix quality the estimator uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MinFixQuality {
    #[default]
    Gps,
    Dgps,
    RtkFloat,
    RtkFixed,
}

impl MinFixQuality {
    /// Whether a fix of NMEA GGA quality `q` ([`crate::msg::fix_quality`]) is good enough.
    /// Ranks: none < GPS < DGPS < RTK float < RTK fixed; other codes (PPS, dead reckoning,
    /// manual, simulation) are never used.
    pub fn accepts(self, q: u32) -> bool {
        use crate::msg::fix_quality as f;
        let rank = |q: u32| match q {
            f::GPS => 1,
            f::DGPS => 2,
            f::RTK_FLOAT => 3,
            f::RTK_FIXED => 4,
            _ => 0,
        };
        let min = match self {
            MinFixQuality::Gps => 1,
            MinFixQuality::Dgps => 2,
            MinFixQuality::RtkFloat => 3,
            MinFixQuality::RtkFixed => 4,
        };
        rank(q) >= min
    }
}

fn default_pos_gain() -> f64 {
    0.5
}
fn default_heading_gain() -> f64 {
    0.2
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            kind: EstimatorKind::Truth,
            position_gain: default_pos_gain(),
            heading_gain: default_heading_gain(),
            min_fix_quality: MinFixQuality::Gps,
            heading_sigma_rad: default_heading_sigma(),
            estimate_slip: true,
            slip_random_walk_per_sqrt_s: default_slip_walk(),
            reanchor_after_s: default_reanchor(),
        }
    }
}

impl EstimatorConfig {
    /// Checks the gains and the heading σ.
    pub fn validate(&self) -> Result<(), Error> {
        check(
            self.position_gain > 0.0 && self.position_gain <= 1.0,
            "estimator.position_gain",
            "in (0, 1]",
            self.position_gain,
        )?;
        check(
            (0.0..=1.0).contains(&self.heading_gain),
            "estimator.heading_gain",
            "in [0, 1]",
            self.heading_gain,
        )?;
        check(
            self.heading_sigma_rad > 0.0 && self.heading_sigma_rad < 1.0,
            "estimator.heading_sigma_rad",
            "in (0, 1) rad",
            self.heading_sigma_rad,
        )?;
        non_negative(
            "estimator.slip_random_walk_per_sqrt_s",
            self.slip_random_walk_per_sqrt_s,
        )?;
        positive("estimator.reanchor_after_s", self.reanchor_after_s)?;
        Ok(())
    }

    /// The EKF's tuning for a robot of track width `track_width_m`: the defaults with this
    /// section's choices.
    pub fn ekf_params(&self, track_width_m: f64) -> EkfParams {
        EkfParams {
            estimate_slip: self.estimate_slip,
            slip_random_walk_per_sqrt_s: self.slip_random_walk_per_sqrt_s,
            reanchor_after_s: self.reanchor_after_s,
            ..EkfParams::with_track_width(track_width_m)
        }
    }
}
