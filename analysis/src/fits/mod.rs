//! Fits of a run (faer least squares), each with coefficients, standard errors, R² and
//! residual statistics:
//!
//! - [`lateral_slip`]: side-slip angle against lateral acceleration;
//! - [`longitudinal_slip`]: per-wheel slip ratio, mean and against acceleration and speed;
//! - [`calibration`]: wheel-radius and track-width multipliers of odometry;
//! - [`distribution`], [`autocorr`]: the cross-track error's distribution and correlation time.
//!
//! [`gps_intervals`] prepares the GPS-based data; [`lsq`] is the solver, [`golden`] the
//! one-parameter search.

pub mod autocorr;
pub mod calibration;
pub mod distribution;
pub mod golden;
pub mod gps_intervals;
pub mod lateral_slip;
pub mod longitudinal_slip;
pub mod lsq;

use crate::error::Error;
use serde::Serialize;

/// A fit, or why it could not be made.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Outcome<T> {
    Fitted(T),
    Failed { error: String },
}

impl<T> Outcome<T> {
    /// From a fit result.
    pub fn from(r: Result<T, Error>) -> Self {
        match r {
            Ok(v) => Outcome::Fitted(v),
            Err(e) => Outcome::Failed {
                error: e.to_string(),
            },
        }
    }

    /// The fit, if made.
    pub fn fitted(&self) -> Option<&T> {
        match self {
            Outcome::Fitted(v) => Some(v),
            Outcome::Failed { .. } => None,
        }
    }

    /// Why the fit was not made, if it was not.
    pub fn error(&self) -> Option<&str> {
        match self {
            Outcome::Fitted(_) => None,
            Outcome::Failed { error } => Some(error),
        }
    }
}

/// `fits` in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fits {
    pub lateral_slip: Outcome<lateral_slip::LateralSlip>,
    pub longitudinal_slip: Outcome<longitudinal_slip::LongitudinalSlip>,
    pub kinematic_calibration: Outcome<calibration::Calibration>,
    pub cross_track_distribution: Option<distribution::Distribution>,
    pub cross_track_autocorrelation: Option<autocorr::Autocorrelation>,
}

/// Speed below which GPS course and slip ratios are not used (m/s).
pub const MIN_SPEED_MPS: f64 = 0.2;

/// All fits of a run from its GPS intervals and settled cross-track errors (`dt` apart).
pub fn fit_all(
    iv: &[gps_intervals::Interval],
    track_width: f64,
    cross_track: &[f64],
    dt: f64,
) -> Fits {
    Fits {
        lateral_slip: Outcome::from(lateral_slip::lateral_slip(iv, MIN_SPEED_MPS)),
        longitudinal_slip: Outcome::from(longitudinal_slip::longitudinal_slip(
            iv,
            track_width,
            MIN_SPEED_MPS,
        )),
        kinematic_calibration: Outcome::from(calibration::calibration(
            iv,
            track_width,
            MIN_SPEED_MPS,
        )),
        cross_track_distribution: distribution::distribution(cross_track),
        cross_track_autocorrelation: autocorr::autocorrelation(cross_track, dt),
    }
}
