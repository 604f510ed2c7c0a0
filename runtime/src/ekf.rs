//! Extended Kalman filter for the pose of a differential-drive robot: wheel odometry predicts,
//! GPS positions (and optionally a heading) correct, late fixes are applied at their epoch.
//!
//! # Model
//!
//! State `x = [x, y, θ]ᵀ` (local ENU metres, heading counter-clockwise from east), covariance
//! `P`.
//!
//! **Prediction** from the measured wheel surface speeds `u = [v_l, v_r]ᵀ` held constant over
//! `Δ` (eq. 2 of Xue, Dong & Yan 2018 with the wheel mapping `v_l = v − ω·b/2`,
//! `v_r = v + ω·b/2`):
//!
//! ```text
//! v = (v_l + v_r)/2,   ω = (v_r − v_l)/b,   φ = ω·Δ
//! x' = x + v·Δ·f(θ, φ),   f = (sin(θ+φ) − sin θ)/φ      (→ cos θ as φ → 0)
//! y' = y + v·Δ·g(θ, φ),   g = −(cos(θ+φ) − cos θ)/φ     (→ sin θ as φ → 0)
//! θ' = wrap(θ + φ)
//! ```
//!
//! which is the exact arc for constant `(v, ω)`; for `|φ| < 10⁻³` `f`, `g` and their
//! derivatives are evaluated from their Taylor series (truncation below 10⁻¹⁰ relative), which
//! is the straight-line limit without the cancellation of the closed form.
//!
//! Jacobians, with `(Δx, Δy)` the displacement above:
//!
//! ```text
//! F = ∂x'/∂x = | 1  0  −Δy |      G = ∂x'/∂u = | Δ·f   v·Δ²·f_φ | · | 1/2   1/2 |
//!              | 0  1   Δx |                   | Δ·g   v·Δ²·g_φ |   | −1/b  1/b |
//!              | 0  0   1  |                   | 0     Δ        |
//! ```
//!
//! **Process noise.** Each wheel speed sample has an independent error of standard deviation
//! `σ_i = wheel_speed_noise_mps + wheel_speed_noise_frac·|v_i|` (the sample's mean over its
//! interval, so the noise is white from sample to sample), plus a heading random walk of
//! density `q = heading_random_walk_rad_per_sqrt_s` that stands for what odometry does not
//! model (slip in turns, unequal wheel radii):
//!
//! ```text
//! P' = F·P·Fᵀ + G·diag(σ_l², σ_r²)·Gᵀ + diag(0, 0, q²·Δ)
//! ```
//!
//! **GPS position update** at the fix epoch `t_f`: `z = [east, north]ᵀ`, `R = σ²·I₂` with `σ`
//! the fix's own 1-σ (GST) or a configured value, chosen by [`gps_sigma`] from the fix quality.
//! The fix is applied at the first history entry `e` with `t_e ≥ t_f`; the remaining offset
//! `δ = t_f − t_e ∈ (−Δ_e, 0]` is bridged with the same arc and the entry's own wheel speeds,
//! so fixes need not fall on encoder samples:
//!
//! ```text
//! h(x) = [x + Δx(θ, v_e, ω_e, δ),  y + Δy(θ, v_e, ω_e, δ)]ᵀ,   H = | 1 0 −Δy |
//!                                                                | 0 1  Δx |
//! ν = z − h(x),   S = H·P·Hᵀ + R,   d² = νᵀ·S⁻¹·ν
//! ```
//!
//! A fix with `d² > gate_chi2` is rejected as an outlier (χ² with 2 degrees of freedom:
//! 13.82 keeps 99.9 % of good fixes) and counted; otherwise `K = P·Hᵀ·S⁻¹`,
//! `x ← x + K·ν`, and `P ← (I − K·H)·P·(I − K·H)ᵀ + K·R·Kᵀ` (Joseph form, which keeps `P`
//! symmetric positive semi-definite in floating point).
//!
//! **Heading update** (dual-antenna HDT, or course over ground when moving): `h(x) = θ + ω_e·δ`,
//! `H = [0 0 1]`, innovation `ν = wrap(z − h(x))`, gated with the same `gate_chi2` (in one
//! degree of freedom that is looser: 13.82 ↔ 99.98 %).
//!
//! # Latency: retrodiction by re-propagation
//!
//! The filter keeps the last [`HISTORY`] prediction steps: for each, its time, wheel speeds,
//! `Δ`, the prior `(x⁻, P⁻)` after propagation, and the measurements applied there. A fix for
//! an epoch in the past is applied at its entry (after the entry's other measurements, in the
//! fixed order GPS then heading), and every later step is propagated again from the stored
//! wheel speeds, re-applying the measurements stored on the way (they are not gated again). The
//! result is the same, operation for operation, as if the fix had arrived without latency.
//! A fix older than the oldest entry is **rejected** ([`UpdateOutcome::TooOld`]): the state at
//! its epoch is no longer known, and applying it at a later epoch would pull the robot back.
//! A fix newer than the last prediction is accepted up to one sample period ahead
//! (extrapolated with the last wheel speeds), beyond that it is [`UpdateOutcome::FromFuture`].
//!
//! Allocation-free after [`Ekf::new`] (which allocates the history once); `predict`,
//! `update_gps` and `update_heading` cost `O(latency / period)` 3×3 operations.
//!
//! ```
//! use furrow_runtime::ekf::{Ekf, EkfParams};
//! use furrow_runtime::geometry::Pose2;
//!
//! let mut ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
//! for k in 1..=100 {
//!     ekf.predict(k as f64 * 0.01, 1.0, 1.0, 0.01).unwrap();
//! }
//! // A fix for t = 0.9 arriving at t = 1.0, 5 cm north of the track.
//! assert!(ekf.update_gps(0.9, 0.9, 0.05, 0.05).is_accepted());
//! assert!(ekf.pose().y > 0.0 && ekf.status(1.0).position_std_m < 0.5);
//! ```

use crate::angle::wrap;
use crate::geometry::{Pose2, Twist};
use crate::msg::fix_quality;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, RowVector3, Vector2, Vector3};

/// Capacity of the history: covers GPS latencies up to `HISTORY` prediction periods
/// (5.1 s at 100 Hz).
pub const HISTORY: usize = 512;

/// χ² quantile with 2 degrees of freedom for 99.9 %: `−2·ln(0.001)`.
pub const CHI2_2DOF_999: f64 = 13.815_510_557_964_274;

/// Below this `|ω·Δ|` the arc functions come from their Taylor series.
const SMALL_PHI: f64 = 1e-3;
/// Clock tolerance when matching a fix epoch to a history entry (s).
const T_EPS: f64 = 1e-9;
/// Inputs beyond these are rejected as implausible rather than risking overflow.
const MAX_WHEEL_SPEED: f64 = 1e3;
const MAX_DT: f64 = 10.0;
const MAX_COORD: f64 = 1e8;
const MAX_SIGMA: f64 = 1e6;

/// Tuning of the [`Ekf`] (`[estimator.ekf]` in a scenario).
///
/// ```
/// let p = furrow_runtime::ekf::EkfParams::with_track_width(0.5);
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
    /// Position standard deviation (m) above which [`EkfStatus::covariance_growing`] is set.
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
    /// let p = furrow_runtime::ekf::EkfParams::with_track_width(0.6);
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
    /// let mut p = furrow_runtime::ekf::EkfParams::with_track_width(0.5);
    /// p.track_width_m = -3.0;
    /// assert!(p.validate().unwrap_err().contains("estimator.ekf.track_width_m must be > 0, got -3"));
    /// ```
    pub fn validate(&self) -> Result<(), String> {
        fn positive(name: &str, v: f64, what: &str) -> Result<(), String> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "estimator.ekf.{name} must be > 0, got {v} ({what})"
                ))
            }
        }
        fn non_negative(name: &str, v: f64, what: &str) -> Result<(), String> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "estimator.ekf.{name} must be >= 0, got {v} ({what})"
                ))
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

/// What became of a measurement offered to the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UpdateOutcome {
    /// Applied; `nis` is the normalised innovation squared `d²`.
    Accepted { nis: f64 },
    /// Rejected by the Mahalanobis gate (`d² > gate_chi2`); counted in
    /// [`EkfStatus::rejected_fixes`] (GPS) or [`EkfStatus::rejected_headings`].
    Outlier { nis: f64 },
    /// The epoch is older than the history (latency above [`HISTORY`] periods).
    TooOld,
    /// The epoch is more than one sample period after the last prediction.
    FromFuture,
    /// A measurement of the same kind was already applied at that history entry.
    Duplicate,
    /// A non-finite or implausible argument (σ ≤ 0, |coordinate| > 10⁸ m, …).
    Invalid,
}

impl UpdateOutcome {
    /// `true` for [`UpdateOutcome::Accepted`].
    ///
    /// ```
    /// use furrow_runtime::ekf::UpdateOutcome;
    /// assert!(UpdateOutcome::Accepted { nis: 1.0 }.is_accepted());
    /// assert!(!UpdateOutcome::TooOld.is_accepted());
    /// ```
    pub fn is_accepted(&self) -> bool {
        matches!(self, UpdateOutcome::Accepted { .. })
    }
}

/// Health of the filter, for the pose message and the controller's stale-pose logic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfStatus {
    /// √ of the largest eigenvalue of the 2×2 position covariance (m): the worst direction.
    pub position_std_m: f64,
    /// √P_θθ (rad).
    pub heading_std_rad: f64,
    /// Time since the epoch of the last accepted fix, or since `t0` before the first (s).
    pub time_since_gps_s: f64,
    /// `time_since_gps_s > gps_timeout_s`.
    pub gps_lost: bool,
    /// `position_std_m > position_std_alarm_m`.
    pub covariance_growing: bool,
    /// GPS fixes rejected by the gate.
    pub rejected_fixes: u64,
    /// GPS fixes not applied for another reason (too old, from the future, duplicate, invalid).
    pub dropped_fixes: u64,
    /// Heading measurements rejected by the gate.
    pub rejected_headings: u64,
    /// GPS fixes applied.
    pub accepted_fixes: u64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Input {
    v_left: f64,
    v_right: f64,
    dt: f64,
}

#[derive(Debug, Clone, Copy)]
struct GpsMeas {
    t: f64,
    z: Vector2<f64>,
    sigma: f64,
}

#[derive(Debug, Clone, Copy)]
struct HeadingMeas {
    t: f64,
    z: f64,
    sigma: f64,
}

/// One prediction step: its end time, input, the prior after propagation, and what was
/// applied there.
#[derive(Debug, Clone, Copy)]
struct Entry {
    t: f64,
    input: Input,
    x: Vector3<f64>,
    p: Matrix3<f64>,
    gps: Option<GpsMeas>,
    heading: Option<HeadingMeas>,
}

impl Default for Entry {
    fn default() -> Self {
        Entry {
            t: 0.0,
            input: Input::default(),
            x: Vector3::zeros(),
            p: Matrix3::zeros(),
            gps: None,
            heading: None,
        }
    }
}

/// Displacement over `dt` along the arc of constant `(v, ω)` from heading `theta`, and its
/// derivatives with respect to `v` and `ω`.
#[derive(Debug, Clone, Copy)]
struct Arc {
    dx: f64,
    dy: f64,
    dx_dv: f64,
    dy_dv: f64,
    dx_dw: f64,
    dy_dw: f64,
}

fn arc(theta: f64, v: f64, w: f64, dt: f64) -> Arc {
    let phi = w * dt;
    let (s0, c0) = theta.sin_cos();
    let (f, g, fp, gp) = if phi.abs() < SMALL_PHI {
        let p2 = phi * phi;
        (
            c0 * (1.0 - p2 / 6.0) + s0 * (-phi / 2.0 + p2 * phi / 24.0),
            c0 * (phi / 2.0 - p2 * phi / 24.0) + s0 * (1.0 - p2 / 6.0),
            -c0 * phi / 3.0 + s0 * (-0.5 + p2 / 8.0),
            c0 * (0.5 - p2 / 8.0) - s0 * phi / 3.0,
        )
    } else {
        let (s1, c1) = (theta + phi).sin_cos();
        let p2 = phi * phi;
        (
            (s1 - s0) / phi,
            -(c1 - c0) / phi,
            (c1 * phi - (s1 - s0)) / p2,
            (s1 * phi + (c1 - c0)) / p2,
        )
    };
    Arc {
        dx: v * dt * f,
        dy: v * dt * g,
        dx_dv: dt * f,
        dy_dv: dt * g,
        dx_dw: v * dt * dt * fp,
        dy_dw: v * dt * dt * gp,
    }
}

fn body_speeds(input: &Input, b: f64) -> (f64, f64) {
    (
        0.5 * (input.v_left + input.v_right),
        (input.v_right - input.v_left) / b,
    )
}

fn symmetrize(p: &Matrix3<f64>) -> Matrix3<f64> {
    (p + p.transpose()) * 0.5
}

fn all_finite(x: &Vector3<f64>, p: &Matrix3<f64>) -> bool {
    x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())
}

/// The GPS quality hook: the σ (m) to use for a fix of NMEA GGA `quality` with the receiver's
/// own estimate `gst_sigma_m` (GST; NaN or ≤ 0 when the receiver gives none), falling back to
/// `configured_sigma_m`. `None` for "no fix" and unknown quality codes, which must not be
/// offered to [`Ekf::update_gps`].
///
/// ```
/// use furrow_runtime::ekf::gps_sigma;
/// use furrow_runtime::msg::fix_quality;
/// assert_eq!(gps_sigma(fix_quality::RTK_FIXED, 0.02, 0.5), Some(0.02));
/// assert_eq!(gps_sigma(fix_quality::GPS, f64::NAN, 2.5), Some(2.5));
/// assert_eq!(gps_sigma(fix_quality::NONE, 0.02, 0.5), None);
/// ```
pub fn gps_sigma(quality: u32, gst_sigma_m: f64, configured_sigma_m: f64) -> Option<f64> {
    match quality {
        fix_quality::GPS | fix_quality::DGPS | fix_quality::RTK_FIXED | fix_quality::RTK_FLOAT => {
            if gst_sigma_m.is_finite() && gst_sigma_m > 0.0 {
                Some(gst_sigma_m)
            } else if configured_sigma_m.is_finite() && configured_sigma_m > 0.0 {
                Some(configured_sigma_m)
            } else {
                None
            }
        }
        _ => None,
    }
}

/// σ (m) per axis of a fix without GST, by NMEA GGA quality: RTK fixed 2 cm, float 25 cm,
/// DGPS 0.5 m, others 2 m (typical receiver specifications).
pub fn typical_gps_sigma_m(quality: u32) -> f64 {
    use crate::msg::fix_quality as f;
    match quality {
        f::RTK_FIXED => 0.02,
        f::RTK_FLOAT => 0.25,
        f::DGPS => 0.5,
        _ => 2.0,
    }
}

/// The pose EKF (see the module documentation for the equations).
#[derive(Debug, Clone)]
pub struct Ekf {
    params: EkfParams,
    x: Vector3<f64>,
    p: Matrix3<f64>,
    t: f64,
    t0: f64,
    twist: Twist,
    history: Box<[Entry; HISTORY]>,
    /// Index of the newest entry.
    newest: usize,
    len: usize,
    last_fix_t: Option<f64>,
    rejected_fixes: u64,
    dropped_fixes: u64,
    rejected_headings: u64,
    accepted_fixes: u64,
}

impl Ekf {
    /// A filter at `initial` with covariance `diag(σ_p², σ_p², σ_θ²)` from `params`, valid at
    /// time `t0` (s, the clock of `predict` and of the fix epochs).
    ///
    /// ```
    /// use furrow_runtime::ekf::{Ekf, EkfParams};
    /// use furrow_runtime::geometry::Pose2;
    /// let ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
    /// assert!((ekf.covariance()[(0, 0)] - 0.25).abs() < 1e-12);
    /// assert!(Ekf::new(EkfParams::with_track_width(0.0), Pose2::default(), 0.0).is_err());
    /// ```
    pub fn new(params: EkfParams, initial: Pose2, t0: f64) -> Result<Self, String> {
        params.validate()?;
        if !(initial.x.is_finite() && initial.y.is_finite() && initial.theta.is_finite()) {
            return Err(format!(
                "estimator.ekf: the initial pose must be finite, got {initial:?}"
            ));
        }
        if !t0.is_finite() {
            return Err(format!(
                "estimator.ekf: the start time must be finite, got {t0}"
            ));
        }
        let x = Vector3::new(initial.x, initial.y, wrap(initial.theta));
        let sp = params.initial_std_m;
        let sh = params.initial_heading_std_rad;
        let p = Matrix3::from_diagonal(&Vector3::new(sp * sp, sp * sp, sh * sh));
        let mut history = Box::new([Entry::default(); HISTORY]);
        history[0] = Entry {
            t: t0,
            x,
            p,
            ..Entry::default()
        };
        Ok(Ekf {
            params,
            x,
            p,
            t: t0,
            t0,
            twist: Twist::default(),
            history,
            newest: 0,
            len: 1,
            last_fix_t: None,
            rejected_fixes: 0,
            dropped_fixes: 0,
            rejected_headings: 0,
            accepted_fixes: 0,
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &EkfParams {
        &self.params
    }

    /// The current estimate.
    pub fn pose(&self) -> Pose2 {
        Pose2 {
            x: self.x[0],
            y: self.x[1],
            theta: self.x[2],
        }
    }

    /// The current covariance of `[x, y, θ]`.
    pub fn covariance(&self) -> Matrix3<f64> {
        self.p
    }

    /// Body speed and yaw rate of the last prediction's wheel speeds.
    pub fn twist(&self) -> Twist {
        self.twist
    }

    /// Time of the last prediction (or `t0`).
    pub fn time(&self) -> f64 {
        self.t
    }

    fn propagate(
        &self,
        x: &Vector3<f64>,
        p: &Matrix3<f64>,
        u: &Input,
    ) -> (Vector3<f64>, Matrix3<f64>) {
        let b = self.params.track_width_m;
        let (v, w) = body_speeds(u, b);
        let a = arc(x[2], v, w, u.dt);
        let xn = Vector3::new(x[0] + a.dx, x[1] + a.dy, wrap(x[2] + w * u.dt));
        let f = Matrix3::new(1.0, 0.0, -a.dy, 0.0, 1.0, a.dx, 0.0, 0.0, 1.0);
        let j = Matrix3x2::new(a.dx_dv, a.dx_dw, a.dy_dv, a.dy_dw, 0.0, u.dt);
        let m = Matrix2::new(0.5, 0.5, -1.0 / b, 1.0 / b);
        let g = j * m;
        let sl =
            self.params.wheel_speed_noise_mps + self.params.wheel_speed_noise_frac * u.v_left.abs();
        let sr = self.params.wheel_speed_noise_mps
            + self.params.wheel_speed_noise_frac * u.v_right.abs();
        let wheel = Matrix2::new(sl * sl, 0.0, 0.0, sr * sr);
        let q = self.params.heading_random_walk_rad_per_sqrt_s;
        let mut pn = f * p * f.transpose() + g * wheel * g.transpose();
        pn[(2, 2)] += q * q * u.dt;
        (xn, symmetrize(&pn))
    }

    /// Dead-reckons over `dt` (s) with the wheel surface speeds `v_left`, `v_right` (m/s) from
    /// the encoders, held over the interval ending at `t` (s), and records the step.
    ///
    /// Rejects, leaving the filter unchanged, non-finite arguments, `dt < 0` or `dt > 10 s`,
    /// `|v| > 1000 m/s`, and `t` before the previous prediction.
    ///
    /// ```
    /// use furrow_runtime::ekf::{Ekf, EkfParams};
    /// use furrow_runtime::geometry::Pose2;
    /// let mut ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
    /// ekf.predict(0.1, 1.0, 1.0, 0.1).unwrap();
    /// assert!((ekf.pose().x - 0.1).abs() < 1e-12);
    /// assert!(ekf.predict(0.2, f64::NAN, 1.0, 0.1).is_err());
    /// ```
    pub fn predict(
        &mut self,
        t: f64,
        v_left: f64,
        v_right: f64,
        dt: f64,
    ) -> Result<(), &'static str> {
        if !(t.is_finite() && v_left.is_finite() && v_right.is_finite() && dt.is_finite()) {
            return Err("ekf predict: non-finite argument");
        }
        if !(0.0..=MAX_DT).contains(&dt) {
            return Err("ekf predict: dt must be in [0, 10] s");
        }
        if v_left.abs() > MAX_WHEEL_SPEED || v_right.abs() > MAX_WHEEL_SPEED {
            return Err("ekf predict: wheel speed above 1000 m/s");
        }
        if t < self.t {
            return Err("ekf predict: time went backwards");
        }
        let u = Input {
            v_left,
            v_right,
            dt,
        };
        let (x, p) = self.propagate(&self.x, &self.p, &u);
        if !all_finite(&x, &p) {
            return Err("ekf predict: the state overflowed");
        }
        self.x = x;
        self.p = p;
        self.t = t;
        let (v, omega) = body_speeds(&u, self.params.track_width_m);
        self.twist = Twist { v, omega };
        self.newest = (self.newest + 1) % HISTORY;
        self.len = (self.len + 1).min(HISTORY);
        self.history[self.newest] = Entry {
            t,
            input: u,
            x,
            p,
            gps: None,
            heading: None,
        };
        Ok(())
    }

    /// Ring index of the `i`-th newest entry (0 = newest).
    fn idx(&self, i: usize) -> usize {
        (self.newest + HISTORY - i) % HISTORY
    }

    /// The age `i` (0 = newest) of the entry a measurement at `t_m` belongs to: the oldest entry
    /// with `t_e ≥ t_m`, or the newest for an epoch up to one period after it.
    fn entry_for(&self, t_m: f64) -> Result<usize, UpdateOutcome> {
        let newest = &self.history[self.newest];
        if t_m > newest.t + T_EPS {
            return if t_m - newest.t <= newest.input.dt + T_EPS {
                Ok(0)
            } else {
                Err(UpdateOutcome::FromFuture)
            };
        }
        let mut found = 0;
        for i in 0..self.len {
            let e = &self.history[self.idx(i)];
            if e.t + T_EPS >= t_m {
                found = i;
            } else {
                return Ok(found);
            }
        }
        // Every entry is at or after t_m: the oldest must cover it with its own interval.
        let oldest = &self.history[self.idx(found)];
        if t_m + T_EPS >= oldest.t - oldest.input.dt {
            Ok(found)
        } else {
            Err(UpdateOutcome::TooOld)
        }
    }

    /// Innovation, Jacobian and innovation covariance of a GPS fix against `(x, p)` of `e`.
    fn gps_terms(
        &self,
        x: &Vector3<f64>,
        p: &Matrix3<f64>,
        e: &Entry,
        m: &GpsMeas,
    ) -> (Vector2<f64>, Matrix2x3<f64>, Matrix2<f64>, Matrix2<f64>) {
        let (v, w) = body_speeds(&e.input, self.params.track_width_m);
        let a = arc(x[2], v, w, m.t - e.t);
        let nu = m.z - Vector2::new(x[0] + a.dx, x[1] + a.dy);
        let h = Matrix2x3::new(1.0, 0.0, -a.dy, 0.0, 1.0, a.dx);
        let r = Matrix2::identity() * (m.sigma * m.sigma);
        let s = h * p * h.transpose() + r;
        (nu, h, s, r)
    }

    fn apply_gps(
        &self,
        x: &mut Vector3<f64>,
        p: &mut Matrix3<f64>,
        e: &Entry,
        m: &GpsMeas,
        gate: bool,
    ) -> UpdateOutcome {
        let (nu, h, s, r) = self.gps_terms(x, p, e, m);
        let Some(s_inv) = s.try_inverse() else {
            return UpdateOutcome::Invalid;
        };
        let nis = (nu.transpose() * s_inv * nu)[0];
        if !nis.is_finite() {
            return UpdateOutcome::Invalid;
        }
        if gate && nis > self.params.gate_chi2 {
            return UpdateOutcome::Outlier { nis };
        }
        let k = *p * h.transpose() * s_inv;
        let ikh = Matrix3::identity() - k * h;
        let xn = *x + k * nu;
        let pn = symmetrize(&(ikh * *p * ikh.transpose() + k * r * k.transpose()));
        if !all_finite(&xn, &pn) {
            return UpdateOutcome::Invalid;
        }
        *x = Vector3::new(xn[0], xn[1], wrap(xn[2]));
        *p = pn;
        UpdateOutcome::Accepted { nis }
    }

    fn apply_heading(
        &self,
        x: &mut Vector3<f64>,
        p: &mut Matrix3<f64>,
        e: &Entry,
        m: &HeadingMeas,
        gate: bool,
    ) -> UpdateOutcome {
        let (_, w) = body_speeds(&e.input, self.params.track_width_m);
        let nu = wrap(m.z - (x[2] + w * (m.t - e.t)));
        let h = RowVector3::new(0.0, 0.0, 1.0);
        let r = m.sigma * m.sigma;
        let s = p[(2, 2)] + r;
        let nis = nu * nu / s;
        if !nis.is_finite() || s <= 0.0 {
            return UpdateOutcome::Invalid;
        }
        if gate && nis > self.params.gate_chi2 {
            return UpdateOutcome::Outlier { nis };
        }
        let k = p.column(2) / s;
        let ikh = Matrix3::identity() - k * h;
        let xn = *x + k * nu;
        let pn = symmetrize(&(ikh * *p * ikh.transpose() + k * k.transpose() * r));
        if !all_finite(&xn, &pn) {
            return UpdateOutcome::Invalid;
        }
        *x = Vector3::new(xn[0], xn[1], wrap(xn[2]));
        *p = pn;
        UpdateOutcome::Accepted { nis }
    }

    /// Applies the stored measurements of the entry of age `i`, to `(x, p)` = its prior, with
    /// `new` (if any) gated in its place in the order GPS then heading.
    fn apply_stored(&self, i: usize, x: &mut Vector3<f64>, p: &mut Matrix3<f64>) {
        let e = self.history[self.idx(i)];
        if let Some(m) = &e.gps {
            self.apply_gps(x, p, &e, m, false);
        }
        if let Some(m) = &e.heading {
            self.apply_heading(x, p, &e, m, false);
        }
    }

    /// Re-propagates from the entry of age `i` (whose posterior is `(x, p)`) to now.
    fn repropagate(&mut self, i: usize, mut x: Vector3<f64>, mut p: Matrix3<f64>) {
        for j in (0..i).rev() {
            let k = self.idx(j);
            let u = self.history[k].input;
            let (xn, pn) = self.propagate(&x, &p, &u);
            self.history[k].x = xn;
            self.history[k].p = pn;
            x = xn;
            p = pn;
            self.apply_stored(j, &mut x, &mut p);
        }
        self.x = x;
        self.p = p;
    }

    /// Corrects with a GPS position `(east, north)` (m, local frame) measured at the epoch
    /// `t_fix` (s, possibly in the past), with 1-σ `sigma_m` per axis (see [`gps_sigma`]).
    ///
    /// ```
    /// use furrow_runtime::ekf::{Ekf, EkfParams, UpdateOutcome};
    /// use furrow_runtime::geometry::Pose2;
    /// let mut ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
    /// assert!(ekf.update_gps(0.0, 0.1, 0.0, 0.1).is_accepted());
    /// assert_eq!(ekf.update_gps(0.0, 0.1, 0.0, -1.0), UpdateOutcome::Invalid);
    /// ```
    pub fn update_gps(&mut self, t_fix: f64, east: f64, north: f64, sigma_m: f64) -> UpdateOutcome {
        let valid = t_fix.is_finite()
            && east.is_finite()
            && north.is_finite()
            && east.abs() <= MAX_COORD
            && north.abs() <= MAX_COORD
            && sigma_m.is_finite()
            && sigma_m > 0.0
            && sigma_m <= MAX_SIGMA;
        if !valid {
            self.dropped_fixes += 1;
            return UpdateOutcome::Invalid;
        }
        let i = match self.entry_for(t_fix) {
            Ok(i) => i,
            Err(o) => {
                self.dropped_fixes += 1;
                return o;
            }
        };
        let e = self.history[self.idx(i)];
        if e.gps.is_some() {
            self.dropped_fixes += 1;
            return UpdateOutcome::Duplicate;
        }
        let m = GpsMeas {
            t: t_fix,
            z: Vector2::new(east, north),
            sigma: sigma_m,
        };
        let (mut x, mut p) = (e.x, e.p);
        let outcome = self.apply_gps(&mut x, &mut p, &e, &m, true);
        match outcome {
            UpdateOutcome::Accepted { .. } => {}
            UpdateOutcome::Outlier { .. } => {
                self.rejected_fixes += 1;
                return outcome;
            }
            _ => {
                self.dropped_fixes += 1;
                return outcome;
            }
        }
        if let Some(h) = &e.heading {
            self.apply_heading(&mut x, &mut p, &e, h, false);
        }
        let k = self.idx(i);
        self.history[k].gps = Some(m);
        self.repropagate(i, x, p);
        self.accepted_fixes += 1;
        self.last_fix_t = Some(self.last_fix_t.map_or(t_fix, |t| t.max(t_fix)));
        outcome
    }

    /// Corrects with a heading `heading_rad` (counter-clockwise from east) measured at `t`
    /// (s, possibly in the past) with 1-σ `sigma_rad`: a dual-antenna HDT, or the course over
    /// ground when driving forward fast enough for it to mean the heading. The innovation is
    /// wrapped, so 179° against −179° is a 2° error.
    ///
    /// ```
    /// use furrow_runtime::ekf::{Ekf, EkfParams};
    /// use furrow_runtime::geometry::Pose2;
    /// let mut ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
    /// assert!(ekf.update_heading(0.0, 0.1, 0.01).is_accepted());
    /// assert!((ekf.pose().theta - 0.1).abs() < 0.001);
    /// ```
    pub fn update_heading(&mut self, t: f64, heading_rad: f64, sigma_rad: f64) -> UpdateOutcome {
        let valid = t.is_finite()
            && heading_rad.is_finite()
            && heading_rad.abs() <= MAX_COORD
            && sigma_rad.is_finite()
            && sigma_rad > 0.0
            && sigma_rad <= MAX_SIGMA;
        if !valid {
            return UpdateOutcome::Invalid;
        }
        let i = match self.entry_for(t) {
            Ok(i) => i,
            Err(o) => return o,
        };
        let e = self.history[self.idx(i)];
        if e.heading.is_some() {
            return UpdateOutcome::Duplicate;
        }
        let m = HeadingMeas {
            t,
            z: wrap(heading_rad),
            sigma: sigma_rad,
        };
        let (mut x, mut p) = (e.x, e.p);
        if let Some(g) = &e.gps {
            self.apply_gps(&mut x, &mut p, &e, g, false);
        }
        let outcome = self.apply_heading(&mut x, &mut p, &e, &m, true);
        match outcome {
            UpdateOutcome::Accepted { .. } => {}
            UpdateOutcome::Outlier { .. } => {
                self.rejected_headings += 1;
                return outcome;
            }
            _ => return outcome,
        }
        let k = self.idx(i);
        self.history[k].heading = Some(m);
        self.repropagate(i, x, p);
        outcome
    }

    /// Health at time `t_now` (s).
    ///
    /// ```
    /// use furrow_runtime::ekf::{Ekf, EkfParams};
    /// use furrow_runtime::geometry::Pose2;
    /// let ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
    /// let s = ekf.status(2.0);
    /// assert!(s.gps_lost && s.covariance_growing); // 1 s timeout, 0.5 m > 0.3 m alarm
    /// assert!((s.position_std_m - 0.5).abs() < 1e-12);
    /// ```
    pub fn status(&self, t_now: f64) -> EkfStatus {
        let (a, b, c) = (self.p[(0, 0)], self.p[(0, 1)], self.p[(1, 1)]);
        let half = 0.5 * (a - c);
        let lambda_max = 0.5 * (a + c) + (half * half + b * b).sqrt();
        let position_std_m = lambda_max.max(0.0).sqrt();
        let time_since_gps_s = t_now - self.last_fix_t.unwrap_or(self.t0);
        EkfStatus {
            position_std_m,
            heading_std_rad: self.p[(2, 2)].max(0.0).sqrt(),
            time_since_gps_s,
            gps_lost: time_since_gps_s > self.params.gps_timeout_s,
            covariance_growing: position_std_m > self.params.position_std_alarm_m,
            rejected_fixes: self.rejected_fixes,
            dropped_fixes: self.dropped_fixes,
            rejected_headings: self.rejected_headings,
            accepted_fixes: self.accepted_fixes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use proptest::prelude::*;

    const B: f64 = 0.5;

    fn params() -> EkfParams {
        EkfParams::with_track_width(B)
    }

    /// Wilson–Hilferty approximation of the χ² quantile with `k` degrees of freedom at the
    /// standard normal quantile `z` (relative error below 10⁻³ for k ≥ 100).
    fn chi2_quantile(k: f64, z: f64) -> f64 {
        let a = 2.0 / (9.0 * k);
        k * (1.0 - a + z * a.sqrt()).powi(3)
    }

    #[test]
    fn ekf_predict_integrates_a_circle_exactly() {
        // As estimator.rs: wheels 0.9 / 1.1 m/s, b = 0.5 → v = 1, ω = 0.4, radius 2.5; the
        // closed form after half a circle is x = 2.5·sin(0.4t), y = 2.5·(1 − cos(0.4t)).
        let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        let dt = 0.01;
        let steps = (std::f64::consts::PI / 0.4 / dt).round() as usize;
        for k in 0..steps {
            ekf.predict((k + 1) as f64 * dt, 0.9, 1.1, dt).unwrap();
        }
        let t = steps as f64 * dt;
        let p = ekf.pose();
        assert!((p.x - 2.5 * (0.4 * t).sin()).abs() < 1e-9, "{p:?}");
        assert!((p.y - 2.5 * (1.0 - (0.4 * t).cos())).abs() < 1e-9, "{p:?}");
        assert!((p.theta - wrap(0.4 * t)).abs() < 1e-9, "{p:?}");
        let tw = ekf.twist();
        assert!(
            (tw.v - 1.0).abs() < 1e-12 && (tw.omega - 0.4).abs() < 1e-12,
            "{tw:?}"
        );
    }

    #[test]
    fn ekf_jacobians_match_finite_differences() {
        // F and G are derived by hand; central differences of the motion model check them,
        // on an arc (φ = 0.04) and in the series branch (φ = 2·10⁻⁴).
        for &(vl, vr) in &[(0.9, 1.1), (1.0, 1.0001)] {
            let (th, dt, h) = (0.7, 0.1, 1e-6);
            let step = |th: f64, vl: f64, vr: f64| {
                let u = Input {
                    v_left: vl,
                    v_right: vr,
                    dt,
                };
                let (v, w) = body_speeds(&u, B);
                let a = arc(th, v, w, dt);
                (a.dx, a.dy)
            };
            let (v, w) = body_speeds(
                &Input {
                    v_left: vl,
                    v_right: vr,
                    dt,
                },
                B,
            );
            let a = arc(th, v, w, dt);
            let (px, py) = step(th + h, vl, vr);
            let (mx, my) = step(th - h, vl, vr);
            assert!(((px - mx) / (2.0 * h) + a.dy).abs() < 1e-8);
            assert!(((py - my) / (2.0 * h) - a.dx).abs() < 1e-8);
            let g = Matrix3x2::new(a.dx_dv, a.dx_dw, a.dy_dv, a.dy_dw, 0.0, dt)
                * Matrix2::new(0.5, 0.5, -1.0 / B, 1.0 / B);
            let (px, py) = step(th, vl + h, vr);
            let (mx, my) = step(th, vl - h, vr);
            assert!(
                ((px - mx) / (2.0 * h) - g[(0, 0)]).abs() < 1e-8,
                "{vl} {vr}"
            );
            assert!(
                ((py - my) / (2.0 * h) - g[(1, 0)]).abs() < 1e-8,
                "{vl} {vr}"
            );
            let (px, py) = step(th, vl, vr + h);
            let (mx, my) = step(th, vl, vr - h);
            assert!(
                ((px - mx) / (2.0 * h) - g[(0, 1)]).abs() < 1e-8,
                "{vl} {vr}"
            );
            assert!(
                ((py - my) / (2.0 * h) - g[(1, 1)]).abs() < 1e-8,
                "{vl} {vr}"
            );
        }
    }

    #[test]
    fn ekf_lateral_variance_from_heading_walk_matches_closed_form() {
        // Driving east at v = 1 m/s with only the heading random walk (q = 0.01 rad/√s) and
        // an exactly known start: θ_k is a random walk with step variance q²Δ and
        // y_n = vΔ·Σθ_k, so Var y_n = v²Δ²·q²Δ·Σ_{m<n} m² = v²q²Δ³(n−1)n(2n−1)/6 exactly for
        // the discrete model, → v²q²T³/3 in continuous time (10 s: 0.0333 m²).
        let mut p = params();
        p.wheel_speed_noise_mps = 0.0;
        p.wheel_speed_noise_frac = 0.0;
        p.heading_random_walk_rad_per_sqrt_s = 0.01;
        p.initial_std_m = 0.0;
        p.initial_heading_std_rad = 0.0;
        let mut ekf = Ekf::new(p, Pose2::default(), 0.0).unwrap();
        let (dt, n, v, q) = (0.01, 1000usize, 1.0, 0.01);
        for k in 0..n {
            ekf.predict((k + 1) as f64 * dt, v, v, dt).unwrap();
        }
        let var_y = ekf.covariance()[(1, 1)];
        let nf = n as f64;
        let discrete = v * v * q * q * dt.powi(3) * (nf - 1.0) * nf * (2.0 * nf - 1.0) / 6.0;
        let continuous = v * v * q * q * (nf * dt).powi(3) / 3.0;
        assert!(
            (var_y / discrete - 1.0).abs() < 1e-9,
            "{var_y} vs {discrete}"
        );
        assert!(
            (var_y / continuous - 1.0).abs() < 0.10,
            "{var_y} vs {continuous}"
        );
        assert!((ekf.covariance()[(2, 2)] - q * q * nf * dt).abs() < 1e-15);
        // No longitudinal uncertainty without wheel noise.
        assert!(ekf.covariance()[(0, 0)].abs() < 1e-15);
    }

    #[test]
    fn ekf_covariance_grows_monotonically_without_gps() {
        // Without fixes nothing removes uncertainty: the heading variance can only grow
        // (F's last row is [0 0 1], Q ⪰ 0), on any path; on a straight path every
        // error source adds to the position error, so its worst-direction std grows too.
        let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        let mut last = ekf.status(0.0);
        for k in 0..2000 {
            ekf.predict((k + 1) as f64 * 0.01, 1.0, 1.0, 0.01).unwrap();
            let s = ekf.status((k + 1) as f64 * 0.01);
            assert!(s.position_std_m >= last.position_std_m, "step {k}");
            assert!(s.heading_std_rad >= last.heading_std_rad, "step {k}");
            last = s;
        }
        assert!(last.position_std_m > 0.5 + 1e-3);
        let mut circle = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        let mut h = circle.status(0.0).heading_std_rad;
        for k in 0..2000 {
            circle
                .predict((k + 1) as f64 * 0.01, 0.9, 1.1, 0.01)
                .unwrap();
            let s = circle.status((k + 1) as f64 * 0.01);
            assert!(s.heading_std_rad > h, "step {k}");
            h = s.heading_std_rad;
        }
    }

    /// Result of one simulated run on the circle with noise matching the filter's model.
    struct Run {
        nees_final: f64,
        sq_err_ekf: f64,
        sq_err_gps: f64,
        n_err: usize,
        rejected: u64,
    }

    /// Truth: wheels 0.9 / 1.1 m/s (circle of radius 2.5 m) with the model's heading random
    /// walk; encoders report truth + the model's wheel noise at 100 Hz; GPS with σ = 0.1 m at
    /// 5 Hz arrives 0.1 s after its epoch. The start is drawn from the filter's prior.
    fn run_circle(seed: u64, seconds: f64) -> Run {
        let p = params();
        let mut rng = Rng::new(seed);
        let (dt, sigma_gps, latency_steps) = (0.01, 0.1, 10usize);
        let mut truth = Vector3::new(
            p.initial_std_m * rng.normal(),
            p.initial_std_m * rng.normal(),
            p.initial_heading_std_rad * rng.normal(),
        );
        let mut ekf = Ekf::new(p, Pose2::default(), 0.0).unwrap();
        let steps = (seconds / dt).round() as usize;
        let mut pending: [(usize, f64, f64, f64); 4] = [(usize::MAX, 0.0, 0.0, 0.0); 4];
        let (mut sq_err_ekf, mut sq_err_gps, mut n_err) = (0.0, 0.0, 0);
        let (vl, vr) = (0.9, 1.1);
        for k in 1..=steps {
            let t = k as f64 * dt;
            // Truth over the interval, then its heading walk.
            let (v, w) = (0.5 * (vl + vr), (vr - vl) / B);
            let a = arc(truth[2], v, w, dt);
            truth = Vector3::new(
                truth[0] + a.dx,
                truth[1] + a.dy,
                truth[2] + w * dt + p.heading_random_walk_rad_per_sqrt_s * dt.sqrt() * rng.normal(),
            );
            let sl = p.wheel_speed_noise_mps + p.wheel_speed_noise_frac * vl;
            let sr = p.wheel_speed_noise_mps + p.wheel_speed_noise_frac * vr;
            let ml = vl + sl * rng.normal();
            let mr = vr + sr * rng.normal();
            ekf.predict(t, ml, mr, dt).unwrap();
            if k % 20 == 0 {
                let fix = (
                    k + latency_steps,
                    t,
                    truth[0] + sigma_gps * rng.normal(),
                    truth[1] + sigma_gps * rng.normal(),
                );
                let slot = pending.iter_mut().find(|s| s.0 == usize::MAX).unwrap();
                *slot = fix;
                if t > 5.0 {
                    sq_err_gps += (fix.2 - truth[0]).powi(2) + (fix.3 - truth[1]).powi(2);
                }
            }
            for s in pending.iter_mut() {
                if s.0 == k {
                    let outcome = ekf.update_gps(s.1, s.2, s.3, sigma_gps);
                    assert!(
                        matches!(
                            outcome,
                            UpdateOutcome::Accepted { .. } | UpdateOutcome::Outlier { .. }
                        ),
                        "{outcome:?}"
                    );
                    s.0 = usize::MAX;
                    if t > 5.0 {
                        let e = ekf.pose();
                        sq_err_ekf += (e.x - truth[0]).powi(2) + (e.y - truth[1]).powi(2);
                        n_err += 1;
                    }
                }
            }
        }
        let e = ekf.pose();
        let err = Vector3::new(e.x - truth[0], e.y - truth[1], wrap(e.theta - truth[2]));
        let nees = (err.transpose() * ekf.covariance().try_inverse().unwrap() * err)[0];
        Run {
            nees_final: nees,
            sq_err_ekf,
            sq_err_gps,
            n_err,
            rejected: ekf.status(seconds).rejected_fixes,
        }
    }

    #[test]
    fn ekf_beats_raw_gps_and_is_consistent_on_a_noisy_circle() {
        // 100 independent runs of 30 s. Consistency (Bar-Shalom, Li & Kirubarajan 2001,
        // §5.4): with the truth drawn from the model, the final NEES of each run is χ²(3), so
        // their sum over M runs is χ²(3M); it must lie in the two-sided 99 % band.
        let m = 100;
        let (mut nees_sum, mut sq_ekf, mut sq_gps, mut n, mut rejected) = (0.0, 0.0, 0.0, 0, 0);
        for seed in 0..m {
            let r = run_circle(1000 + seed, 30.0);
            nees_sum += r.nees_final;
            sq_ekf += r.sq_err_ekf;
            sq_gps += r.sq_err_gps;
            n += r.n_err;
            rejected += r.rejected;
        }
        let k = 3.0 * m as f64;
        let (lo, hi) = (chi2_quantile(k, -2.576), chi2_quantile(k, 2.576));
        let anees = nees_sum / m as f64;
        let rms_ekf = (sq_ekf / n as f64).sqrt();
        let rms_gps = (sq_gps / n as f64).sqrt();
        eprintln!(
            "ANEES {anees:.3} (band {:.3}..{:.3}); RMS ekf {rms_ekf:.4} m, gps {rms_gps:.4} m, \
             ratio {:.3}; rejected {rejected} of {n}",
            lo / m as f64,
            hi / m as f64,
            rms_ekf / rms_gps
        );
        assert!(nees_sum > lo && nees_sum < hi, "ANEES {anees}");
        // Raw GPS error RMS is σ·√2 = 0.141 m; odometry good to ~1 cm over a few fixes lets
        // the filter average ~10 of them, √10 ≈ 3: require at least a factor 2.5 (measured 3.4).
        assert!(rms_ekf < 0.4 * rms_gps, "{rms_ekf} vs {rms_gps}");
        // The 99.9 % gate rejects about 1 good fix in 1000.
        assert!((rejected as f64) < 0.005 * n as f64, "{rejected} of {n}");
    }

    /// Drives a circle (wheels 0.95 / 1.05 m/s: v = 1, ω = 0.2, radius 5 m) and offers noisy
    /// fixes and headings of it, each `latency` steps after its epoch.
    fn drive_with_fixes(latency: usize) -> Ekf {
        let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        let dt = 0.01;
        let mut rng = Rng::new(5);
        let truth = |t: f64| {
            (
                5.0 * (0.2 * t).sin(),
                5.0 * (1.0 - (0.2 * t).cos()),
                0.2 * t,
            )
        };
        // (arrival step, epoch, east, north) and (arrival step, epoch, heading).
        let mut fixes = Vec::new();
        let mut headings = Vec::new();
        for k in 1..=300usize {
            let t = k as f64 * dt;
            let (x, y, th) = truth(t);
            if k % 20 == 0 {
                fixes.push((
                    k + latency,
                    t,
                    x + 0.03 * rng.normal(),
                    y + 0.03 * rng.normal(),
                ));
                // A heading for the same entry, arriving at the same step.
                headings.push((k + latency, t, th + 0.01 * rng.normal()));
            }
            if k % 20 == 7 {
                // An epoch between encoder samples.
                let (_, _, th) = truth(t - 0.004);
                headings.push((k + latency, t - 0.004, th + 0.01 * rng.normal()));
            }
        }
        // Drive on past the last epoch so that every late measurement arrives.
        for k in 1..=320usize {
            let t = k as f64 * dt;
            ekf.predict(t, 0.95, 1.05, dt).unwrap();
            // Headings are offered before fixes: the filter must apply both in its own fixed
            // order (GPS, then heading) whatever the arrival order.
            for h in headings.iter().filter(|h| h.0 == k) {
                let o = ekf.update_heading(h.1, h.2, 0.05);
                assert!(o.is_accepted(), "{o:?}");
            }
            for f in fixes.iter().filter(|f| f.0 == k) {
                let o = ekf.update_gps(f.1, f.2, f.3, 0.05);
                assert!(o.is_accepted(), "{o:?}");
            }
        }
        ekf
    }

    #[test]
    fn ekf_late_fix_equals_fix_at_its_epoch() {
        // Retrodiction: fixes and headings delivered 0.1 s (10 steps) late must give the state
        // of a replay where each arrives right at its epoch, up to rounding (1e-9; the same
        // operations run in the same order, and measured the two are bit-identical).
        let late = drive_with_fixes(10);
        let prompt = drive_with_fixes(0);
        let (a, b) = (late.pose(), prompt.pose());
        assert!(
            (a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9,
            "{a:?} {b:?}"
        );
        assert!((a.theta - b.theta).abs() < 1e-9, "{a:?} {b:?}");
        assert!((late.covariance() - prompt.covariance()).abs().max() < 1e-9);
        assert_eq!(late.status(3.2).accepted_fixes, 15);
    }

    #[test]
    fn ekf_late_fix_agreeing_with_its_epoch_does_not_pull_back() {
        // Driving east at 1 m/s with exact odometry; a fix for t = 1.0 at x = 1.0 arriving
        // at t = 1.5 agrees with the estimate then, so x stays 1.5 (a filter comparing it with
        // the current estimate would pull x back towards 1.0).
        let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        for k in 0..150 {
            ekf.predict((k + 1) as f64 * 0.01, 1.0, 1.0, 0.01).unwrap();
        }
        assert!(ekf.update_gps(1.0, 1.0, 0.0, 0.05).is_accepted());
        assert!((ekf.pose().x - 1.5).abs() < 1e-9, "{:?}", ekf.pose());
        assert!(ekf.pose().y.abs() < 1e-12);
    }

    fn converged_on_a_line() -> Ekf {
        let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        let mut rng = Rng::new(9);
        for k in 1..=1000usize {
            let t = k as f64 * 0.01;
            ekf.predict(t, 1.0, 1.0, 0.01).unwrap();
            if k % 20 == 0 {
                let o = ekf.update_gps(t, t + 0.02 * rng.normal(), 0.02 * rng.normal(), 0.02);
                assert!(o.is_accepted(), "{o:?}");
            }
        }
        ekf
    }

    #[test]
    fn ekf_outlier_is_gated_and_counted() {
        // After 10 s of RTK fixes (σ = 2 cm) the position std is a few cm, so a fix 5 m off
        // has d² in the thousands, far above 13.8: rejected, counted, state untouched.
        let mut ekf = converged_on_a_line();
        ekf.predict(10.01, 1.0, 1.0, 0.01).unwrap();
        let before = (ekf.pose(), ekf.covariance());
        let o = ekf.update_gps(10.01, 10.01, 5.0, 0.02);
        assert!(
            matches!(o, UpdateOutcome::Outlier { nis } if nis > 1000.0),
            "{o:?}"
        );
        assert_eq!(ekf.status(10.01).rejected_fixes, 1);
        assert_eq!((ekf.pose(), ekf.covariance()), before);
        // A good fix for the same epoch still goes in.
        assert!(ekf.update_gps(10.01, 10.01, 0.0, 0.02).is_accepted());
        assert_eq!(ekf.status(10.01).rejected_fixes, 1);
    }

    #[test]
    fn ekf_gps_lost_after_timeout() {
        // Timeout 1 s: the last fix has epoch 10.0, so at 10.9 GPS is fine, at 11.1 lost; the
        // position std then grows past the 0.3 m alarm after long enough dead reckoning.
        let mut ekf = converged_on_a_line();
        let mut k = 1000usize;
        let mut lost_at = None;
        let mut alarm_at = None;
        while k < 100_000 && alarm_at.is_none() {
            k += 1;
            let t = k as f64 * 0.01;
            ekf.predict(t, 1.0, 1.0, 0.01).unwrap();
            let s = ekf.status(t);
            assert_eq!(s.time_since_gps_s, t - 10.0);
            if s.gps_lost && lost_at.is_none() {
                lost_at = Some(t);
            }
            if s.covariance_growing {
                alarm_at = Some(t);
            }
        }
        let lost_at = lost_at.unwrap();
        assert!(lost_at > 11.0 && lost_at < 11.0 + 0.011, "{lost_at}");
        assert!(alarm_at.unwrap() > lost_at);
        // Before the first fix the clock runs from t0.
        let fresh = Ekf::new(params(), Pose2::default(), 5.0).unwrap();
        assert!(!fresh.status(5.9).gps_lost && fresh.status(6.1).gps_lost);
    }

    #[test]
    fn ekf_fix_older_than_history_or_from_future_is_rejected() {
        let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        for k in 1..=1000usize {
            ekf.predict(k as f64 * 0.01, 1.0, 1.0, 0.01).unwrap();
        }
        // History covers the last 512 steps, (4.88, 10.0].
        let before = ekf.pose();
        assert_eq!(ekf.update_gps(4.0, 4.0, 0.0, 0.1), UpdateOutcome::TooOld);
        assert_eq!(
            ekf.update_gps(10.5, 10.5, 0.0, 0.1),
            UpdateOutcome::FromFuture
        );
        assert_eq!(ekf.status(10.0).dropped_fixes, 2);
        assert_eq!(ekf.pose(), before);
        assert!(ekf.update_gps(4.9, 4.9, 0.0, 0.1).is_accepted());
        assert_eq!(ekf.update_gps(4.9, 4.9, 0.0, 0.1), UpdateOutcome::Duplicate);
    }

    #[test]
    fn ekf_heading_innovation_is_wrapped() {
        // Estimate π − 0.01, measurement −π + 0.01: the error is +0.02 rad, not −2π + 0.02.
        let mut p = params();
        p.initial_heading_std_rad = 0.05;
        let start = Pose2 {
            theta: std::f64::consts::PI - 0.01,
            ..Pose2::default()
        };
        let mut ekf = Ekf::new(p, start, 0.0).unwrap();
        let o = ekf.update_heading(0.0, -std::f64::consts::PI + 0.01, 0.05);
        // Equal variances: the posterior is half-way, at π (or −π after wrapping).
        assert!(matches!(o, UpdateOutcome::Accepted { nis } if (nis - 0.08).abs() < 1e-9));
        assert!(wrap(ekf.pose().theta - std::f64::consts::PI).abs() < 1e-9);
        assert!((ekf.covariance()[(2, 2)] - 0.05f64.powi(2) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn ekf_params_errors_name_the_field() {
        let mut p = params();
        p.track_width_m = -3.0;
        let e = p.validate().unwrap_err();
        assert!(
            e.starts_with("estimator.ekf.track_width_m must be > 0, got -3"),
            "{e}"
        );
        let mut p = params();
        p.wheel_speed_noise_frac = f64::NAN;
        assert!(p.validate().unwrap_err().contains("wheel_speed_noise_frac"));
        let mut p = params();
        p.gate_chi2 = 0.0;
        assert!(Ekf::new(p, Pose2::default(), 0.0)
            .unwrap_err()
            .contains("gate_chi2"));
        let bad = Pose2 {
            x: f64::INFINITY,
            ..Pose2::default()
        };
        assert!(Ekf::new(params(), bad, 0.0).is_err());
    }

    #[derive(Debug, Clone)]
    enum Op {
        Predict(f64, f64, f64),
        Gps(f64, f64, f64, f64),
        Heading(f64, f64, f64),
    }

    fn op() -> impl Strategy<Value = Op> {
        prop_oneof![
            (-50.0..50.0f64, -50.0..50.0f64, 0.0..1.0f64)
                .prop_map(|(l, r, d)| Op::Predict(l, r, d)),
            (0.0..2.0f64, -1e4..1e4f64, -1e4..1e4f64, 1e-4..100.0f64)
                .prop_map(|(a, e, n, s)| Op::Gps(a, e, n, s)),
            (0.0..2.0f64, -10.0..10.0f64, 1e-4..10.0f64).prop_map(|(a, h, s)| Op::Heading(a, h, s)),
        ]
    }

    fn finite(ekf: &Ekf) -> bool {
        let p = ekf.pose();
        p.x.is_finite()
            && p.y.is_finite()
            && p.theta.is_finite()
            && ekf.covariance().iter().all(|v| v.is_finite())
    }

    proptest! {
        #[test]
        fn ekf_never_nan_for_finite_input(ops in proptest::collection::vec(op(), 1..200)) {
            let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
            let mut t = 0.0;
            for o in ops {
                match o {
                    Op::Predict(l, r, d) => {
                        t += d;
                        prop_assert!(ekf.predict(t, l, r, d).is_ok());
                    }
                    Op::Gps(age, e, n, s) => {
                        ekf.update_gps(t - age, e, n, s);
                    }
                    Op::Heading(age, h, s) => {
                        ekf.update_heading(t - age, h, s);
                    }
                }
                prop_assert!(finite(&ekf), "{:?}", ekf);
                let c = ekf.covariance();
                prop_assert!(c[(0, 0)] >= 0.0 && c[(1, 1)] >= 0.0 && c[(2, 2)] >= 0.0);
                prop_assert!((-std::f64::consts::PI..=std::f64::consts::PI).contains(&ekf.pose().theta));
            }
        }

        #[test]
        fn ekf_rejects_non_finite_input(which in 0usize..4, bad in prop_oneof![
            Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)
        ]) {
            let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
            ekf.predict(0.01, 1.0, 1.0, 0.01).unwrap();
            let before = (ekf.pose(), ekf.covariance());
            let mut args = [0.02, 1.0, 1.0, 0.01];
            args[which] = bad;
            prop_assert!(ekf.predict(args[0], args[1], args[2], args[3]).is_err());
            let mut g = [0.01, 0.01, 0.0, 0.1];
            g[which] = bad;
            prop_assert_eq!(ekf.update_gps(g[0], g[1], g[2], g[3]), UpdateOutcome::Invalid);
            let mut h = [0.01, 0.0, 0.1];
            h[which % 3] = bad;
            prop_assert_eq!(ekf.update_heading(h[0], h[1], h[2]), UpdateOutcome::Invalid);
            prop_assert_eq!((ekf.pose(), ekf.covariance()), before);
        }
    }
}
