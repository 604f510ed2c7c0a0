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
//! use furrow_control::estimator::ekf::{Ekf, EkfParams};
//! use furrow_control::geometry::Pose2;
//!
//! let mut ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
//! for k in 1..=100 {
//!     ekf.predict(k as f64 * 0.01, 1.0, 1.0, 0.01).unwrap();
//! }
//! // A fix for t = 0.9 arriving at t = 1.0, 5 cm north of the track.
//! assert!(ekf.update_gps(0.9, 0.9, 0.05, 0.05).is_accepted());
//! assert!(ekf.pose().y > 0.0 && ekf.status(1.0).position_std_m < 0.5);
//! ```

mod arc;
mod gps_quality;
mod outcome;
mod params;
#[cfg(test)]
mod tests;

pub use gps_quality::{gps_sigma, typical_gps_sigma_m};
pub use outcome::{EkfStatus, UpdateOutcome};
pub use params::EkfParams;

use crate::angle::wrap;
use crate::error::Error;
use crate::geometry::{Pose2, Twist};
use arc::arc;
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, RowVector3, Vector2, Vector3};

/// Capacity of the history: covers GPS latencies up to `HISTORY` prediction periods
/// (5.1 s at 100 Hz).
pub const HISTORY: usize = 512;

/// χ² quantile with 2 degrees of freedom for 99.9 %: `−2·ln(0.001)`.
pub const CHI2_2DOF_999: f64 = 13.815_510_557_964_274;

/// Clock tolerance when matching a fix epoch to a history entry (s).
const T_EPS: f64 = 1e-9;
/// Inputs beyond these are rejected as implausible rather than risking overflow.
const MAX_WHEEL_SPEED: f64 = 1e3;
const MAX_DT: f64 = 10.0;
const MAX_COORD: f64 = 1e8;
const MAX_SIGMA: f64 = 1e6;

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
    /// use furrow_control::estimator::ekf::{Ekf, EkfParams};
    /// use furrow_control::geometry::Pose2;
    /// let ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
    /// assert!((ekf.covariance()[(0, 0)] - 0.25).abs() < 1e-12);
    /// assert!(Ekf::new(EkfParams::with_track_width(0.0), Pose2::default(), 0.0).is_err());
    /// ```
    pub fn new(params: EkfParams, initial: Pose2, t0: f64) -> Result<Self, Error> {
        params.validate()?;
        if !(initial.x.is_finite() && initial.y.is_finite() && initial.theta.is_finite()) {
            return Err(Error::Invalid(format!(
                "estimator.ekf: the initial pose must be finite, got {initial:?}"
            )));
        }
        if !t0.is_finite() {
            return Err(Error::Invalid(format!(
                "estimator.ekf: the start time must be finite, got {t0}"
            )));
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
    /// use furrow_control::estimator::ekf::{Ekf, EkfParams};
    /// use furrow_control::geometry::Pose2;
    /// let mut ekf = Ekf::new(EkfParams::with_track_width(0.5), Pose2::default(), 0.0).unwrap();
    /// ekf.predict(0.1, 1.0, 1.0, 0.1).unwrap();
    /// assert!((ekf.pose().x - 0.1).abs() < 1e-12);
    /// assert!(ekf.predict(0.2, f64::NAN, 1.0, 0.1).is_err());
    /// ```
    pub fn predict(&mut self, t: f64, v_left: f64, v_right: f64, dt: f64) -> Result<(), Error> {
        if !(t.is_finite() && v_left.is_finite() && v_right.is_finite() && dt.is_finite()) {
            return Err(Error::Rejected("ekf predict: non-finite argument"));
        }
        if !(0.0..=MAX_DT).contains(&dt) {
            return Err(Error::Rejected("ekf predict: dt must be in [0, 10] s"));
        }
        if v_left.abs() > MAX_WHEEL_SPEED || v_right.abs() > MAX_WHEEL_SPEED {
            return Err(Error::Rejected("ekf predict: wheel speed above 1000 m/s"));
        }
        if t < self.t {
            return Err(Error::Rejected("ekf predict: time went backwards"));
        }
        let u = Input {
            v_left,
            v_right,
            dt,
        };
        let (x, p) = self.propagate(&self.x, &self.p, &u);
        if !all_finite(&x, &p) {
            return Err(Error::Rejected("ekf predict: the state overflowed"));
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
    /// use furrow_control::estimator::ekf::{Ekf, EkfParams, UpdateOutcome};
    /// use furrow_control::geometry::Pose2;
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
    /// use furrow_control::estimator::ekf::{Ekf, EkfParams};
    /// use furrow_control::geometry::Pose2;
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
    /// use furrow_control::estimator::ekf::{Ekf, EkfParams};
    /// use furrow_control::geometry::Pose2;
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
