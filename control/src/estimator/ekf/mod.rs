//! Extended Kalman filter for the pose of a differential-drive robot and the slip of its
//! wheels: wheel odometry (and a gyro, if there is one) predicts, GPS positions (and optionally
//! a heading) correct, late fixes are applied at their epoch, and a run of rejected fixes that
//! agree with each other re-anchors the filter instead of losing the robot.
//!
//! # Model
//!
//! State `x = [x, y, θ, s_l, s_r, k_β, b_g]ᵀ`: the pose (local ENU metres, heading
//! counter-clockwise from east), the longitudinal slip of each wheel, the side-slip gain and the
//! gyro bias; covariance `P`.
//!
//! **Prediction** from the measured wheel surface speeds `v_l, v_r` (and gyro rate `ω_g`) held
//! constant over `Δ` (eq. 2 of Xue, Dong & Yan 2018 with the wheel mapping `v_l = v − ω·b/2`,
//! `v_r = v + ω·b/2`, and the slip model of the plant: a wheel rolling at `v_i` moves the
//! ground at `(1 − s_i)·v_i`, and the velocity points `β` off the heading in turns):
//!
//! ```text
//! v = ((1−s_l)·v_l + (1−s_r)·v_r)/2
//! ω = ((1−s_r)·v_r − (1−s_l)·v_l)/b          (wheels)    or   ω = ω_g − b_g   (gyro)
//! β = −k_β·|v|·ω                              (side slip grows with the lateral acceleration)
//! φ = ω·Δ,  ψ = θ + β
//! x' = x + v·Δ·f(ψ, φ),   f = (sin(ψ+φ) − sin ψ)/φ      (→ cos ψ as φ → 0)
//! y' = y + v·Δ·g(ψ, φ),   g = −(cos(ψ+φ) − cos ψ)/φ     (→ sin ψ as φ → 0)
//! θ' = wrap(θ + φ),   s_l, s_r, k_β, b_g: random walks
//! ```
//!
//! Why the slip is in the state: on wet ground the wheels roll 5 % further than the robot
//! moves, more than the wheel noise covers; a filter without it becomes over-confident, its
//! gate rejects the fixes that would correct it, and the robot is lost. With `s_l, s_r` the
//! fixes measure the slip (along-track drift gives their mean, heading drift their difference)
//! and the prediction follows the ground. `k_β` is observable when the turn rate changes (on a
//! straight `β = 0` anchors `θ`); in a steady turn the fixes see the course `θ + β`, which is
//! what a path follower needs. `b_g` is observable when a gyro drives the heading.
//!
//! which is the exact arc for constant `(v, ω)`; for `|φ| < 10⁻³` `f`, `g` and their
//! derivatives are evaluated from their Taylor series (truncation below 10⁻¹⁰ relative), which
//! is the straight-line limit without the cancellation of the closed form.
//!
//! Jacobians ([`motion`]): with `(Δx, Δy)` the displacement and `M = ∂(Δx, Δy, Δθ)/∂(v, ω, β)`
//! (`∂/∂β` of the displacement is its rotation `(−Δy, Δx)`, as `∂/∂θ`),
//!
//! ```text
//! F = I + [ ∂(Δx,Δy,Δθ)/∂x ; 0 ],   ∂(Δx,Δy,Δθ)/∂x = M·∂(v,ω,β)/∂x + e_θ-column (−Δy, Δx, 0)
//! G = [ M·∂(v,ω,β)/∂u ; 0 ]
//! ```
//!
//! with the chain rule through `β = −k_β·|v|·ω` (zero where the clamp at 0.5 rad binds). The
//! hand derivation is checked against central differences in the tests.
//!
//! **Process noise.** Each wheel speed sample has an independent error of standard deviation
//! `σ_i = wheel_speed_noise_mps + wheel_speed_noise_frac·|v_i|` (the sample's mean over its
//! interval, so the noise is white from sample to sample), the gyro sample `σ_g`, plus random
//! walks: the heading `q_θ` (what the model still misses), the slips (a common part `q_c`,
//! which wet ground changes quickly, and a difference `q_d`, which becomes a yaw-rate error
//! `Δs·v/b` and so walks slowly), the side-slip gain `q_k` and the gyro bias `q_b` (each per
//! √s):
//!
//! ```text
//! Q_s = q_c²·[1 1; 1 1] + q_d²·[1 −1; −1 1]
//! P' = F·P·Fᵀ + G·diag(σ_l², σ_r², σ_g²)·Gᵀ + blockdiag(0, 0, q_θ², Q_s, q_k², q_b²)·Δ
//! ```
//!
//! With `estimate_slip = false` the slip states start and stay at 0 with zero variance, and the
//! filter is exactly the pose-only filter `[x, y, θ]` (their rows and columns of `P` stay 0).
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
//! **Fading memory.** When the ground changes (a wet patch: slip ×3) the model lags behind
//! the robot and the innovations grow before the slip states catch up; a gate on the old `P`
//! would reject exactly the fixes that carry the change. So each fix's `d²` feeds a running
//! mean `d̄²` (weight 0.3, each `d²` capped at 100), and a fix that fails the gate is tried
//! again, when `d̄²` of the fixes before it exceeds 2 (the mean of χ² with 2 degrees of
//! freedom: a trend), with `P` scaled by `f = clamp(max(d̄²/2, 2·d²/gate), 1, 10)` (enough to
//! bring this fix well inside the gate, since a step of slip grows each innovation faster than
//! the mean follows) if its `d²` is at most 4 times the gate (twice the gate radius; beyond, it is a
//! lost filter or a jumped receiver, left to re-anchoring): if it passes, it is applied with the scaled `P` (counted in
//! [`EkfStatus::inflations`]); if not, nothing changes. A single outlier barely moves `d̄²`,
//! and a receiver jump of metres stays outside even the scaled gate (σ × 3.2).
//!
//! **Which fixes teach the slip.** Fixes with `σ` above `slip_learning_max_sigma_m` (5 cm:
//! coarser than RTK-fixed) correct the pose with the slip's uncertainty in their gain, but not
//! the slip states (their rows of `K` are zero, a Schmidt consider update; the Joseph form keeps
//! `P` right for that gain): a float solution's error wanders, and learnt as slip it would send
//! odometry off between fixes.
//!
//! **Re-anchoring.** A gate that only ever rejects cannot recover: once the estimate is off by
//! more than its covariance admits, every good fix is rejected and the robot is lost. So when
//! fixes have been rejected for `reanchor_after_s` without one accepted, and the last
//! [`COHERENT_FIXES`] of them agree with each other (their innovations within `6σ + 5 cm` of
//! one another: one receiver position, not scattered outliers), the filter re-anchors at the
//! newest: the position variance becomes `|ν|² + σ²` per axis and uncorrelated, the heading and
//! slip variances go back to at least their priors, and the fix is applied without the gate.
//! Re-anchorings are counted ([`EkfStatus::reanchors`]) and replayed like any measurement when
//! a later fix re-propagates through them.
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
mod motion;
pub(crate) use motion::MAX_SIDE_SLIP_RAD;
mod outcome;
mod params;
#[cfg(test)]
mod slip_tests;
#[cfg(test)]
mod tests;

pub use gps_quality::{gps_sigma, typical_gps_sigma_m};
pub use outcome::{EkfStatus, Slip, UpdateOutcome};
pub use params::EkfParams;

use crate::angle::wrap;
use crate::error::Error;
use crate::geometry::{Pose2, Twist};
use motion::{motion, twist, Cov, Input, State, BG, KB, N, NU, SL, SR, TH, X, Y};
use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector2};

/// Capacity of the history: covers GPS latencies up to `HISTORY` prediction periods
/// (5.1 s at 100 Hz).
pub const HISTORY: usize = 512;

/// χ² quantile with 2 degrees of freedom for 99.9 %: `−2·ln(0.001)`.
pub const CHI2_2DOF_999: f64 = 13.815_510_557_964_274;

/// Rejected fixes that must agree with each other before the filter re-anchors on them.
pub const COHERENT_FIXES: usize = 3;

/// Weight of the newest fix in the running mean of `d²`: about the last 3 fixes.
const NIS_AVG_WEIGHT: f64 = 0.3;
/// One fix moves the running mean of `d²` by at most `NIS_AVG_WEIGHT` of this.
const NIS_CAP: f64 = 100.0;
/// Largest factor `P` is scaled by to explain a fix (σ × 3.2).
const MAX_INFLATION: f64 = 10.0;
/// Fixes whose `d²` exceeds the gate by more than this factor are not explained by scaling:
/// an innovation of twice the gate radius and more is a lost filter or a jumped receiver, and
/// the gain of a scaled `P` would pour it into the slip states.
const MAX_INFLATED_NIS: f64 = 4.0;

/// Clock tolerance when matching a fix epoch to a history entry (s).
const T_EPS: f64 = 1e-9;
/// Inputs beyond these are rejected as implausible rather than risking overflow.
const MAX_WHEEL_SPEED: f64 = 1e3;
const MAX_DT: f64 = 10.0;
const MAX_COORD: f64 = 1e8;
const MAX_SIGMA: f64 = 1e6;
/// Slip estimates are kept in this range: a wheel cannot move the ground backwards, and at
/// slip 1 it does not move it at all.
const MAX_SLIP: f64 = 0.9;

#[derive(Debug, Clone, Copy)]
struct GpsMeas {
    t: f64,
    z: Vector2<f64>,
    sigma: f64,
    /// Applied as a re-anchoring (see the module documentation).
    reanchor: bool,
    /// `P` was scaled by this before the update (1 = not; see the module documentation).
    inflate: f64,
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
    x: State,
    p: Cov,
    gps: Option<GpsMeas>,
    heading: Option<HeadingMeas>,
}

impl Default for Entry {
    fn default() -> Self {
        Entry {
            t: 0.0,
            input: Input::default(),
            x: State::zeros(),
            p: Cov::zeros(),
            gps: None,
            heading: None,
        }
    }
}

fn symmetrize(p: &Cov) -> Cov {
    (p + p.transpose()) * 0.5
}

fn all_finite(x: &State, p: &Cov) -> bool {
    x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())
}

/// The current run of rejected fixes: when it started and the newest innovations.
#[derive(Debug, Clone, Copy, Default)]
struct RejectRun {
    start_t: Option<f64>,
    innovations: [Vector2<f64>; COHERENT_FIXES],
    sigmas: [f64; COHERENT_FIXES],
    len: usize,
}

impl RejectRun {
    fn push(&mut self, t: f64, nu: Vector2<f64>, sigma: f64) {
        self.start_t.get_or_insert(t);
        self.innovations.rotate_right(1);
        self.sigmas.rotate_right(1);
        self.innovations[0] = nu;
        self.sigmas[0] = sigma;
        self.len = (self.len + 1).min(COHERENT_FIXES);
    }

    /// The last [`COHERENT_FIXES`] innovations lie within `6σ + 5 cm` of each other.
    fn coherent(&self) -> bool {
        if self.len < COHERENT_FIXES {
            return false;
        }
        let sigma = self.sigmas.iter().fold(0.0f64, |a, &b| a.max(b));
        let tol = 6.0 * sigma + 0.05;
        (0..COHERENT_FIXES).all(|i| {
            (i + 1..COHERENT_FIXES)
                .all(|j| (self.innovations[i] - self.innovations[j]).norm() <= tol)
        })
    }
}

/// The pose-and-slip EKF (see the module documentation for the equations).
#[derive(Debug, Clone)]
pub struct Ekf {
    params: EkfParams,
    x: State,
    p: Cov,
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
    reanchors: u64,
    last_reanchor_t: Option<f64>,
    run: RejectRun,
    /// Running mean of the fixes' `d²` (each capped at [`NIS_CAP`]).
    nis_avg: f64,
    inflations: u64,
}

impl Ekf {
    /// A filter at `initial` with covariance `diag(σ_p², σ_p², σ_θ², σ_s², σ_s², σ_k², σ_b²)`
    /// from `params` (slip variances 0 without `estimate_slip`), valid at time `t0` (s, the
    /// clock of `predict` and of the fix epochs).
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
        let mut x = State::zeros();
        x[X] = initial.x;
        x[Y] = initial.y;
        x[TH] = wrap(initial.theta);
        let p = Cov::from_diagonal(&params.prior_variances());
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
            reanchors: 0,
            last_reanchor_t: None,
            run: RejectRun::default(),
            nis_avg: 2.0,
            inflations: 0,
        })
    }

    /// Sets the slip states (a restart carries over what the previous filter had learnt); their
    /// covariance stays the prior's. Ignored without `estimate_slip`, whose slip is held at 0.
    pub fn set_slip(&mut self, left: f64, right: f64, side_slip_gain: f64) {
        if self.params.estimate_slip {
            self.x[SL] = left;
            self.x[SR] = right;
            self.x[KB] = side_slip_gain;
            self.history[self.newest].x = self.x;
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &EkfParams {
        &self.params
    }

    /// The current estimate.
    pub fn pose(&self) -> Pose2 {
        Pose2 {
            x: self.x[X],
            y: self.x[Y],
            theta: self.x[TH],
        }
    }

    /// The current covariance of `[x, y, θ]`.
    pub fn covariance(&self) -> Matrix3<f64> {
        self.p.fixed_view::<3, 3>(0, 0).into_owned()
    }

    /// The slip estimate, with the side-slip angle of the last prediction's twist.
    pub fn slip(&self) -> Slip {
        let beta = (-self.x[KB] * self.twist.v.abs() * self.twist.omega)
            .clamp(-motion::MAX_SIDE_SLIP_RAD, motion::MAX_SIDE_SLIP_RAD);
        Slip {
            left: self.x[SL],
            right: self.x[SR],
            side_slip_gain: self.x[KB],
            side_slip_rad: beta,
            gyro_bias_radps: self.x[BG],
            left_std: self.p[(SL, SL)].max(0.0).sqrt(),
            right_std: self.p[(SR, SR)].max(0.0).sqrt(),
        }
    }

    /// Ground speed and yaw rate of the last prediction (slip applied).
    pub fn twist(&self) -> Twist {
        self.twist
    }

    /// Time of the last prediction (or `t0`).
    pub fn time(&self) -> f64 {
        self.t
    }

    fn propagate(&self, x: &State, p: &Cov, u: &Input) -> (State, Cov) {
        let b = self.params.track_width_m;
        let (d, js, ji) = motion(x, u, u.dt, b);
        let mut xn = *x;
        xn[X] += d[0];
        xn[Y] += d[1];
        xn[TH] = wrap(x[TH] + d[2]);
        let mut f = Cov::identity();
        let top = f.fixed_view::<3, N>(0, 0) + js;
        f.fixed_view_mut::<3, N>(0, 0).copy_from(&top);
        let mut g = SMatrix::<f64, N, NU>::zeros();
        g.fixed_view_mut::<3, NU>(0, 0).copy_from(&ji);
        let pr = &self.params;
        let sl = pr.wheel_speed_noise_mps + pr.wheel_speed_noise_frac * u.v_left.abs();
        let sr = pr.wheel_speed_noise_mps + pr.wheel_speed_noise_frac * u.v_right.abs();
        let sg = if u.has_gyro { pr.gyro_noise_radps } else { 0.0 };
        let qu = SVector::<f64, NU>::new(sl * sl, sr * sr, sg * sg);
        let mut pn = f * p * f.transpose() + g * SMatrix::from_diagonal(&qu) * g.transpose();
        pn += pr.random_walks(u.has_gyro) * u.dt;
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
        self.predict_with(t, v_left, v_right, None, dt)
    }

    /// As [`predict`](Self::predict), with the heading driven by a gyro's yaw rate
    /// `gyro_radps` (rad/s, its bias estimated) when given, else by the wheels.
    pub fn predict_with(
        &mut self,
        t: f64,
        v_left: f64,
        v_right: f64,
        gyro_radps: Option<f64>,
        dt: f64,
    ) -> Result<(), Error> {
        let gyro = gyro_radps.unwrap_or(0.0);
        if !(t.is_finite()
            && v_left.is_finite()
            && v_right.is_finite()
            && dt.is_finite()
            && gyro.is_finite())
        {
            return Err(Error::Rejected("ekf predict: non-finite argument"));
        }
        if !(0.0..=MAX_DT).contains(&dt) {
            return Err(Error::Rejected("ekf predict: dt must be in [0, 10] s"));
        }
        if v_left.abs() > MAX_WHEEL_SPEED
            || v_right.abs() > MAX_WHEEL_SPEED
            || gyro.abs() > MAX_WHEEL_SPEED
        {
            return Err(Error::Rejected("ekf predict: wheel speed above 1000 m/s"));
        }
        if t < self.t {
            return Err(Error::Rejected("ekf predict: time went backwards"));
        }
        let u = Input {
            v_left,
            v_right,
            gyro,
            has_gyro: gyro_radps.is_some(),
            dt,
        };
        let (x, p) = self.propagate(&self.x, &self.p, &u);
        if !all_finite(&x, &p) {
            return Err(Error::Rejected("ekf predict: the state overflowed"));
        }
        self.x = x;
        self.p = p;
        self.t = t;
        let tw = twist(&self.x, &u, self.params.track_width_m);
        self.twist = Twist {
            v: tw.v,
            omega: tw.w,
        };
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

    /// The state bridged from entry `e`'s time to `t` (`δ = t − t_e`, within the entry's own
    /// interval) with its wheel speeds, and the Jacobian of `(x, y, θ)` there.
    fn bridge(&self, x: &State, e: &Entry, t: f64) -> (SVector<f64, 3>, SMatrix<f64, 3, N>) {
        let (d, mut js, _) = motion(x, &e.input, t - e.t, self.params.track_width_m);
        js[(0, X)] += 1.0;
        js[(1, Y)] += 1.0;
        js[(2, TH)] += 1.0;
        (
            SVector::<f64, 3>::new(x[X] + d[0], x[Y] + d[1], x[TH] + d[2]),
            js,
        )
    }

    /// Applies a correction `K = P·Hᵀ·S⁻¹` in Joseph form; `false` if it would be non-finite.
    /// With `consider_slip` the slip rows of `K` are zero (a Schmidt consider update: the
    /// slip's uncertainty widens the gain of the pose, its estimate is kept); the Joseph form
    /// keeps `P` right for that gain.
    fn correct<const M: usize>(
        x: &mut State,
        p: &mut Cov,
        nu: &SVector<f64, M>,
        h: &SMatrix<f64, M, N>,
        r: &SMatrix<f64, M, M>,
        s_inv: &SMatrix<f64, M, M>,
        consider_slip: bool,
    ) -> bool {
        let mut k = *p * h.transpose() * s_inv;
        if consider_slip {
            for i in [SL, SR, KB] {
                k.row_mut(i).fill(0.0);
            }
        }
        let ikh = Cov::identity() - k * h;
        let mut xn = *x + k * nu;
        let pn = symmetrize(&(ikh * *p * ikh.transpose() + k * r * k.transpose()));
        if !all_finite(&xn, &pn) {
            return false;
        }
        xn[TH] = wrap(xn[TH]);
        xn[SL] = xn[SL].clamp(-MAX_SLIP, MAX_SLIP);
        xn[SR] = xn[SR].clamp(-MAX_SLIP, MAX_SLIP);
        *x = xn;
        *p = pn;
        true
    }

    /// Resets the position block to the fix's innovation and the heading and slip variances
    /// to at least their priors (the re-anchoring of the module documentation).
    fn reanchor_covariance(&self, p: &mut Cov, nu: &Vector2<f64>, sigma: f64) {
        let prior = self.params.prior_variances();
        let pos = nu.norm_squared() + sigma * sigma;
        for i in [X, Y, TH, SL, SR, KB] {
            let keep = if i == X || i == Y {
                pos
            } else {
                p[(i, i)].max(prior[i])
            };
            for j in 0..N {
                p[(i, j)] = 0.0;
                p[(j, i)] = 0.0;
            }
            p[(i, i)] = keep;
        }
    }

    fn apply_gps(
        &self,
        x: &mut State,
        p: &mut Cov,
        e: &Entry,
        m: &GpsMeas,
        gate: bool,
    ) -> (UpdateOutcome, Vector2<f64>) {
        let (z, j) = self.bridge(x, e, m.t);
        let nu = m.z - Vector2::new(z[0], z[1]);
        if m.reanchor {
            self.reanchor_covariance(p, &nu, m.sigma);
        }
        if m.inflate > 1.0 {
            *p *= m.inflate;
        }
        let h: SMatrix<f64, 2, N> = j.fixed_view::<2, N>(0, 0).into_owned();
        let r = Matrix2::identity() * (m.sigma * m.sigma);
        let s = h * *p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return (UpdateOutcome::Invalid, nu);
        };
        let nis = (nu.transpose() * s_inv * nu)[0];
        if !nis.is_finite() {
            return (UpdateOutcome::Invalid, nu);
        }
        if gate && !m.reanchor && nis > self.params.gate_chi2 {
            return (UpdateOutcome::Outlier { nis }, nu);
        }
        // Fixes coarser than RTK correct the pose, not the slip: their errors wander (a float
        // solution drifts by decimetres over minutes), and learnt as slip they would make
        // odometry drive the pose off between fixes. A re-anchoring learns from any fix.
        let consider = !m.reanchor && m.sigma > self.params.slip_learning_max_sigma_m;
        if !Self::correct(x, p, &nu, &h, &r, &s_inv, consider) {
            return (UpdateOutcome::Invalid, nu);
        }
        (UpdateOutcome::Accepted { nis }, nu)
    }

    fn apply_heading(
        &self,
        x: &mut State,
        p: &mut Cov,
        e: &Entry,
        m: &HeadingMeas,
        gate: bool,
    ) -> UpdateOutcome {
        let (z, j) = self.bridge(x, e, m.t);
        let nu = SVector::<f64, 1>::new(wrap(m.z - z[2]));
        let h: SMatrix<f64, 1, N> = j.fixed_view::<1, N>(2, 0).into_owned();
        let r = SMatrix::<f64, 1, 1>::new(m.sigma * m.sigma);
        let s = (h * *p * h.transpose())[0] + r[0];
        let nis = nu[0] * nu[0] / s;
        if !nis.is_finite() || s <= 0.0 {
            return UpdateOutcome::Invalid;
        }
        if gate && nis > self.params.gate_chi2 {
            return UpdateOutcome::Outlier { nis };
        }
        if !Self::correct(
            x,
            p,
            &nu,
            &h,
            &r,
            &SMatrix::<f64, 1, 1>::new(1.0 / s),
            false,
        ) {
            return UpdateOutcome::Invalid;
        }
        UpdateOutcome::Accepted { nis }
    }

    /// Applies the stored measurements of the entry of age `i` to `(x, p)` = its prior, in the
    /// order GPS then heading.
    fn apply_stored(&self, i: usize, x: &mut State, p: &mut Cov) {
        let e = self.history[self.idx(i)];
        if let Some(m) = &e.gps {
            self.apply_gps(x, p, &e, m, false);
        }
        if let Some(m) = &e.heading {
            self.apply_heading(x, p, &e, m, false);
        }
    }

    /// Re-propagates from the entry of age `i` (whose posterior is `(x, p)`) to now.
    fn repropagate(&mut self, i: usize, mut x: State, mut p: Cov) {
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
    /// A fix that fails the gate after a coherent run of rejections of `reanchor_after_s`
    /// re-anchors the filter and is returned as [`UpdateOutcome::Reanchored`].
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
        let mut m = GpsMeas {
            t: t_fix,
            z: Vector2::new(east, north),
            sigma: sigma_m,
            reanchor: false,
            inflate: 1.0,
        };
        let (mut x, mut p) = (e.x, e.p);
        let (mut outcome, nu) = self.apply_gps(&mut x, &mut p, &e, &m, true);
        let raw_nis = match outcome {
            UpdateOutcome::Accepted { nis } | UpdateOutcome::Outlier { nis } => Some(nis),
            _ => None,
        };
        let inflatable = match outcome {
            UpdateOutcome::Outlier { nis } if nis <= MAX_INFLATED_NIS * self.params.gate_chi2 => {
                Some(nis)
            }
            _ => None,
        };
        if let Some(nis) = inflatable {
            // Fading memory: innovations that have been too large on average mean the model
            // has fallen behind the ground (a slip step); scale P until they are explained. The
            // mean is of the fixes before this one: one large innovation alone is no trend.
            let trend = self.nis_avg / 2.0;
            let f = if trend > 1.0 {
                trend
                    .max(2.0 * nis / self.params.gate_chi2)
                    .clamp(1.0, MAX_INFLATION)
            } else {
                1.0
            };
            if f > 1.0 {
                let inflated = GpsMeas { inflate: f, ..m };
                let (mut xi, mut pi) = (e.x, e.p);
                let (o, _) = self.apply_gps(&mut xi, &mut pi, &e, &inflated, true);
                if o.is_accepted() {
                    (m, x, p, outcome) = (inflated, xi, pi, o);
                    self.inflations += 1;
                }
            }
        }
        if let Some(nis) = raw_nis {
            self.nis_avg += NIS_AVG_WEIGHT * (nis.min(NIS_CAP) - self.nis_avg);
        }
        if let UpdateOutcome::Outlier { .. } = outcome {
            self.rejected_fixes += 1;
            self.run.push(t_fix, nu, sigma_m);
            let long = self
                .run
                .start_t
                .is_some_and(|t0| t_fix - t0 >= self.params.reanchor_after_s);
            if !(long && self.run.coherent()) {
                return outcome;
            }
            m.reanchor = true;
            let (o, _) = self.apply_gps(&mut x, &mut p, &e, &m, false);
            if !o.is_accepted() {
                self.dropped_fixes += 1;
                return o;
            }
            self.reanchors += 1;
            self.last_reanchor_t = Some(t_fix);
            outcome = UpdateOutcome::Reanchored;
        } else if !outcome.is_accepted() {
            self.dropped_fixes += 1;
            return outcome;
        }
        self.run = RejectRun::default();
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
            reanchors: self.reanchors,
            inflations: self.inflations,
            reanchored: self
                .last_reanchor_t
                .is_some_and(|t| t_now - t <= self.params.gps_timeout_s),
        }
    }
}
