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
    /// Estimate the wheel slip and side-slip gain; without, the filter is the pose-only one.
    pub estimate_slip: bool,
    /// Initial 1-σ of each wheel's slip (dimensionless); the prior mean is 0.
    pub initial_slip_std: f64,
    /// Random walk density of the slip common to both wheels (1/√s): how fast the ground may
    /// change.
    pub slip_random_walk_per_sqrt_s: f64,
    /// Random walk density of half the slip difference between the wheels (1/√s). It turns
    /// into a yaw-rate error `Δs·v/b`, so it is kept well below the common walk.
    pub slip_difference_random_walk_per_sqrt_s: f64,
    /// Initial 1-σ of the side-slip gain (rad per m/s²).
    pub initial_side_slip_gain_std: f64,
    /// Random walk density of the side-slip gain ((rad per m/s²)/√s).
    pub side_slip_gain_random_walk_per_sqrt_s: f64,
    /// 1-σ of one gyro sample (rad/s).
    pub gyro_noise_radps: f64,
    /// Initial 1-σ of the gyro bias (rad/s).
    pub initial_gyro_bias_std_radps: f64,
    /// Random walk density of the gyro bias ((rad/s)/√s).
    pub gyro_bias_random_walk: f64,
    /// Fixes rejected for this long (s), agreeing with each other, re-anchor the filter.
    pub reanchor_after_s: f64,
    /// Fixes with a 1-σ above this (m) correct the pose but not the slip states (a consider
    /// update): RTK-fixed fixes (≈ 1–2 cm) teach the slip, float and coarser ones do not.
    pub slip_learning_max_sigma_m: f64,
}

impl EkfParams {
    /// Typical values for a field robot with RTK GPS, for the given track width: 1 s GPS
    /// timeout, the 99.9 % gate, a 0.3 m alarm, a start known to 0.5 m and 0.2 rad; slip
    /// estimated from a prior of 0 ± 0.1, a side-slip gain of 0 ± 0.05 rad/(m/s²) (the wet
    /// preset's value is one σ); a MEMS gyro of 0.002 rad/s per sample with a bias of
    /// 0 ± 0.01 rad/s walking 10⁻⁴ (rad/s)/√s; re-anchoring after 3 s of coherent rejections
    /// (a receiver that jumps for up to 3 s is ridden out on odometry, the dead-reckoning
    /// limit stopping the robot meanwhile; longer, the fixes are believed).
    ///
    /// The process noise is small because the slip states carry what used to be called wheel
    /// noise: encoder counts are exact up to a tick whose error does not accumulate, so what
    /// remains white is 2 mm/s + 0.2 % per sample and a heading walk of 0.0002 rad/√s. The
    /// common slip walks 0.002/√s: a step of 0.1 (wet ground tripling its slip) is followed
    /// within 10 m through the fading memory, which inflates the covariance on the trend of
    /// innovations the step causes, and between steps the pose does not follow noisy fixes
    /// (on the wet 7 m circle with 20 s of 10 cm RTK-float fixes, position error p95 6.0 cm at
    /// 0.005/√s, 4.8 cm at 0.002/√s); the slip difference walks 2·10⁻⁵/√s because it is a yaw-rate
    /// error `2·Δs·v/b` that the fixes see only through the heading, and larger values let
    /// noisy (RTK-float) fixes turn the heading: with 10 cm fixes on the wet 7 m circle, 0.002
    /// gives a position error p95 of 11 cm, 2·10⁻⁵ one of 6 cm.
    ///
    /// ```
    /// let p = furrow_control::estimator::ekf::EkfParams::with_track_width(0.6);
    /// assert_eq!(p.track_width_m, 0.6);
    /// ```
    pub fn with_track_width(track_width_m: f64) -> Self {
        EkfParams {
            track_width_m,
            wheel_speed_noise_mps: 0.002,
            wheel_speed_noise_frac: 0.002,
            heading_random_walk_rad_per_sqrt_s: 0.0002,
            gps_timeout_s: 1.0,
            gate_chi2: CHI2_2DOF_999,
            position_std_alarm_m: 0.3,
            initial_std_m: 0.5,
            initial_heading_std_rad: 0.2,
            estimate_slip: true,
            initial_slip_std: 0.1,
            slip_random_walk_per_sqrt_s: 0.002,
            slip_difference_random_walk_per_sqrt_s: 0.00002,
            initial_side_slip_gain_std: 0.05,
            side_slip_gain_random_walk_per_sqrt_s: 0.0002,
            gyro_noise_radps: 0.002,
            initial_gyro_bias_std_radps: 0.01,
            gyro_bias_random_walk: 1e-4,
            reanchor_after_s: 3.0,
            slip_learning_max_sigma_m: 0.05,
        }
    }

    /// The pose-only filter: slip not estimated, so the wheel noise (2 cm/s + 2 %) and the
    /// heading walk (0.005 rad/√s) must cover what slip does to odometry.
    pub fn pose_only(track_width_m: f64) -> Self {
        EkfParams {
            estimate_slip: false,
            wheel_speed_noise_mps: 0.02,
            wheel_speed_noise_frac: 0.02,
            heading_random_walk_rad_per_sqrt_s: 0.005,
            ..Self::with_track_width(track_width_m)
        }
    }

    /// Diagonal of the prior covariance, in state order `[x, y, θ, s_l, s_r, k_β, b_g]`.
    pub(super) fn prior_variances(&self) -> nalgebra::SVector<f64, 7> {
        let (sp, sh) = (self.initial_std_m, self.initial_heading_std_rad);
        let (ss, sk) = if self.estimate_slip {
            (self.initial_slip_std, self.initial_side_slip_gain_std)
        } else {
            (0.0, 0.0)
        };
        let sb = self.initial_gyro_bias_std_radps;
        nalgebra::SVector::<f64, 7>::from_column_slice(&[
            sp * sp,
            sp * sp,
            sh * sh,
            ss * ss,
            ss * ss,
            sk * sk,
            sb * sb,
        ])
    }

    /// Process noise density `Q` (per second) of the random walks; the gyro bias walks only
    /// while a gyro is used. The slips walk as a common part `q_c` and a difference `q_d`:
    /// `Q_slip = q_c²·[1 1; 1 1] + q_d²·[1 −1; −1 1]`.
    pub(super) fn random_walks(&self, gyro: bool) -> nalgebra::SMatrix<f64, 7, 7> {
        let mut q = nalgebra::SMatrix::<f64, 7, 7>::zeros();
        let h = self.heading_random_walk_rad_per_sqrt_s;
        q[(2, 2)] = h * h;
        if self.estimate_slip {
            let c = self.slip_random_walk_per_sqrt_s.powi(2);
            let d = self.slip_difference_random_walk_per_sqrt_s.powi(2);
            q[(3, 3)] = c + d;
            q[(4, 4)] = c + d;
            q[(3, 4)] = c - d;
            q[(4, 3)] = c - d;
            q[(5, 5)] = self.side_slip_gain_random_walk_per_sqrt_s.powi(2);
        }
        if gyro {
            q[(6, 6)] = self.gyro_bias_random_walk.powi(2);
        }
        q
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
        for (name, v, what) in [
            (
                "initial_slip_std",
                self.initial_slip_std,
                "1-sigma of the start slip, e.g. 0.1",
            ),
            (
                "slip_random_walk_per_sqrt_s",
                self.slip_random_walk_per_sqrt_s,
                "slip random walk density, e.g. 0.02 per sqrt(s)",
            ),
            (
                "slip_difference_random_walk_per_sqrt_s",
                self.slip_difference_random_walk_per_sqrt_s,
                "slip difference random walk density, e.g. 0.002 per sqrt(s)",
            ),
            (
                "initial_side_slip_gain_std",
                self.initial_side_slip_gain_std,
                "1-sigma of the side-slip gain, in rad per m/s^2",
            ),
            (
                "side_slip_gain_random_walk_per_sqrt_s",
                self.side_slip_gain_random_walk_per_sqrt_s,
                "side-slip gain random walk density",
            ),
            (
                "gyro_noise_radps",
                self.gyro_noise_radps,
                "1-sigma of a gyro sample, in rad/s",
            ),
            (
                "initial_gyro_bias_std_radps",
                self.initial_gyro_bias_std_radps,
                "1-sigma of the gyro bias, in rad/s",
            ),
            (
                "gyro_bias_random_walk",
                self.gyro_bias_random_walk,
                "gyro bias random walk density, in (rad/s)/sqrt(s)",
            ),
        ] {
            non_negative(name, v, what)?;
        }
        positive(
            "reanchor_after_s",
            self.reanchor_after_s,
            "seconds of coherent rejected fixes before the filter re-anchors on them",
        )?;
        positive(
            "slip_learning_max_sigma_m",
            self.slip_learning_max_sigma_m,
            "the largest fix 1-sigma (m) the slip is learnt from, e.g. 0.05",
        )?;
        Ok(())
    }
}
