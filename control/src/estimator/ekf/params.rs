//! Tuning of the EKF: noise densities, gate, alarms, with their validation.

use super::CHI2_2DOF_999;
use crate::error::Error;

/// Tuning of the [`Ekf`](super::Ekf) (`[estimator.ekf]` in a scenario).
///
/// ```
/// let p = furrow_control::estimator::ekf::EkfParams::with_track_width(0.5);
/// assert!(p.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfParams {
    /// Distance between the wheel contact lines `b` (m).
    pub track_width_m: f64,
    /// Floor of the per-wheel speed noise σ (m/s, one encoder sample).
    pub wheel_speed_noise_mps: f64,
    /// Part of the per-wheel speed noise proportional to `|v_wheel|` (dimensionless).
    pub wheel_speed_noise_frac: f64,
    /// Heading random walk density `q` (rad/√s): heading variance grows by `q²·Δ`.
    pub heading_random_walk_rad_per_sqrt_s: f64,
    /// No accepted fix for longer than this (s) means GPS is lost.
    pub gps_timeout_s: f64,
    /// Mahalanobis gate `d²` for GPS fixes (χ², 2 degrees of freedom), e.g. [`CHI2_2DOF_999`].
    pub gate_chi2: f64,
    /// Position standard deviation (m) above which [`EkfStatus::covariance_growing`](super::EkfStatus::covariance_growing) is set.
    pub position_std_alarm_m: f64,
    /// Initial 1-σ of x and y (m).
    pub initial_std_m: f64,
    /// Initial 1-σ of θ (rad).
    pub initial_heading_std_rad: f64,
}

impl EkfParams {
    /// Typical values for a field robot with RTK GPS, for the given track width: 2 cm/s + 2 %
    /// wheel noise, 0.005 rad/√s heading walk, 1 s GPS timeout, the 99.9 % gate, a 0.3 m alarm,
    /// and a start known to 0.5 m and 0.2 rad.
    ///
    /// ```
    /// let p = furrow_control::estimator::ekf::EkfParams::with_track_width(0.6);
    /// assert_eq!(p.track_width_m, 0.6);
    /// ```
    pub fn with_track_width(track_width_m: f64) -> Self {
        EkfParams {
            track_width_m,
            wheel_speed_noise_mps: 0.02,
            wheel_speed_noise_frac: 0.02,
            heading_random_walk_rad_per_sqrt_s: 0.005,
            gps_timeout_s: 1.0,
            gate_chi2: CHI2_2DOF_999,
            position_std_alarm_m: 0.3,
            initial_std_m: 0.5,
            initial_heading_std_rad: 0.2,
        }
    }

    /// Checks every field; the error names the field, the value and the fix.
    ///
    /// ```
    /// let mut p = furrow_control::estimator::ekf::EkfParams::with_track_width(0.5);
    /// p.track_width_m = -3.0;
    /// assert!(p.validate().unwrap_err().to_string().contains("estimator.ekf.track_width_m must be > 0, got -3"));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        fn positive(name: &str, v: f64, what: &str) -> Result<(), Error> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::Invalid(format!(
                    "estimator.ekf.{name} must be > 0, got {v} ({what})"
                )))
            }
        }
        fn non_negative(name: &str, v: f64, what: &str) -> Result<(), Error> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::Invalid(format!(
                    "estimator.ekf.{name} must be >= 0, got {v} ({what})"
                )))
            }
        }
        positive(
            "track_width_m",
            self.track_width_m,
            "distance between the wheel contact lines, in metres",
        )?;
        non_negative(
            "wheel_speed_noise_mps",
            self.wheel_speed_noise_mps,
            "1-sigma wheel speed error per encoder sample, in m/s",
        )?;
        non_negative(
            "wheel_speed_noise_frac",
            self.wheel_speed_noise_frac,
            "wheel speed error as a fraction of the speed, e.g. 0.02",
        )?;
        non_negative(
            "heading_random_walk_rad_per_sqrt_s",
            self.heading_random_walk_rad_per_sqrt_s,
            "heading random walk density, in rad/sqrt(s)",
        )?;
        positive(
            "gps_timeout_s",
            self.gps_timeout_s,
            "seconds without an accepted fix before GPS counts as lost",
        )?;
        positive(
            "gate_chi2",
            self.gate_chi2,
            "chi-square gate with 2 degrees of freedom; 13.8 keeps 99.9 % of good fixes",
        )?;
        positive(
            "position_std_alarm_m",
            self.position_std_alarm_m,
            "position standard deviation that raises the alarm, in metres",
        )?;
        non_negative(
            "initial_std_m",
            self.initial_std_m,
            "1-sigma of the start position, in metres",
        )?;
        non_negative(
            "initial_heading_std_rad",
            self.initial_heading_std_rad,
            "1-sigma of the start heading, in radians",
        )?;
        Ok(())
    }
}
