//! Each wheel's ground speed over its encoder speed, and the true track width.
//!
//! The plant (`hw-io`'s `diff_drive`) rolls each wheel over the ground at `k·v_enc`, where
//! `v_enc = r·ω_w` is what the encoder reports and `k = m_r·(1 − s)` folds the true rolling
//! radius (`m_r` times the configured one) and the slip ratio `s` together; the body then moves
//! at `v = (k_l·v_l + k_r·v_r)/2` and turns at `ω = (k_r·v_r − k_l·v_l)/(m_b·b)`.
//!
//! Per GPS interval (see [`crate::fits::gps_intervals`]) moving forwards, the ground speed
//! along the velocity is the receiver's chord speed corrected to the arc, `V_arc`, and `ω` the
//! interval's mean yaw rate. Two least-squares fits:
//!
//! 1. `V_arc = a_l·v_l + a_r·v_r` (no intercept): `k_l = 2a_l`, `k_r = 2a_r`. The two columns
//!    separate only if the run drives at more than one curvature (passes and turns, not a
//!    single circle): the fit is kept only where it resolves the wheels' difference and the
//!    Bayesian information criterion prefers it to one common scale, `V_arc = κ·(v_l + v_r)/2`
//!    (see [`Wheels::per_wheel`]; a single curvature's collinear columns would otherwise turn
//!    noise into a slip difference the plant does not have);
//! 2. `ω = β_r·v_r − β_l·v_l` (no intercept), where `β = k/(m_b·b)`: then
//!    `m_b = (k_l + k_r)/((β_l + β_r)·b)`, its standard error by first-order propagation of
//!    both fits' covariances (the two fits' residuals are independent).
//!
//! On a single curvature (one circle) `v_l/v_r` is constant: the columns are nearly collinear,
//! a differential slip and a track error turn the robot alike, and the standard errors say so
//! (they grow large) rather than the fit picking one.
//!
//! A radius error and an equal slip on both wheels move the ground the same way: from GPS and
//! encoders they are one number `k`, and the identified plant states it as slip
//! ([`Wheels::plant_slip`]).

use super::estimate::Estimate;
use crate::error::Error;
use crate::fits::gps_intervals::Interval;
use crate::fits::lsq::{fit, LinearFit};
use serde::Serialize;

/// `wheels` of the identification.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Wheels {
    /// Ground speed over encoder speed of each wheel, `m_r·(1 − s)`.
    pub ground_scale_left: Estimate,
    pub ground_scale_right: Estimate,
    /// Whether the data tell the wheels apart: the two-wheel fit resolves their difference
    /// `k_r − k_l` to within [`RESOLVED`] (95 %), and the Bayesian information criterion
    /// (`n·ln(RSS/n) + p·ln n`, lower is better) prefers it to one common scale
    /// `V = κ·(v_l + v_r)/2`. When they do not, both wheels get `κ`.
    pub per_wheel: bool,
    /// The two-wheel fit's `k_r − k_l` with its 95 % half-width.
    pub difference: f64,
    pub difference_ci95: f64,
    pub bic_per_wheel: f64,
    pub bic_common: f64,
}

/// Widest 95 % interval of `k_r − k_l` that counts as telling the wheels apart: one percent of
/// ground speed, a yaw bias of 0.017 rad/s at 1 m/s on a 0.6 m track. A single curvature's
/// nearly collinear columns give intervals of several percent, and there the criterion alone
/// can be swayed by a systematic error (the receiver's timing against the encoders') that one
/// more coefficient absorbs.
pub const RESOLVED: f64 = 0.01;

impl Wheels {
    /// The plant's `(wheel_radius_multiplier, slip_ratio_left, slip_ratio_right)` that rolls
    /// as identified: slip where a wheel rolls short (`k < 1`), a larger radius where one
    /// rolls long, so that both slips stay in `[0, 1)`.
    pub fn plant_slip(&self) -> (f64, f64, f64) {
        let (kl, kr) = (self.ground_scale_left.value, self.ground_scale_right.value);
        let m = kl.max(kr).max(1.0);
        (m, 1.0 - kl / m, 1.0 - kr / m)
    }
}

/// The intervals moving forwards at speed, and their wheel speeds.
struct Data {
    vl: Vec<f64>,
    vr: Vec<f64>,
    v: Vec<f64>,
    omega: Vec<f64>,
}

fn data(iv: &[Interval], min_speed: f64) -> Data {
    let use_: Vec<&Interval> = iv
        .iter()
        .filter(|i| i.speed >= min_speed && i.v_mid >= min_speed)
        .collect();
    Data {
        vl: use_.iter().map(|i| i.v_left).collect(),
        vr: use_.iter().map(|i| i.v_right).collect(),
        v: use_.iter().map(|i| i.arc_speed).collect(),
        omega: use_.iter().map(|i| i.omega).collect(),
    }
}

/// Fit 1, `V_arc = a_l·v_l + a_r·v_r`.
fn speed_fit(d: &Data) -> Result<LinearFit, Error> {
    fit(&["v_left", "v_right"], &[d.vl.clone(), d.vr.clone()], &d.v)
        .map_err(|e| e.within("wheel ground scales"))
}

/// Fits the ground scales (fit 1), per wheel where the data tell the wheels apart.
pub fn wheels(iv: &[Interval], min_speed: f64) -> Result<Wheels, Error> {
    let d = data(iv, min_speed);
    let mean: Vec<f64> = d.vl.iter().zip(&d.vr).map(|(l, r)| 0.5 * (l + r)).collect();
    let cf =
        fit(&["mean_wheel_speed"], &[mean], &d.v).map_err(|e| e.within("wheel ground scale"))?;
    let n = d.v.len();
    let common = Estimate::new(cf.coefficients[0], cf.std_errors[0], n);
    let bic = |rms: f64, p: f64| {
        let nf = n as f64;
        nf * (rms * rms).max(f64::MIN_POSITIVE).ln() + p * nf.ln()
    };
    let bic_common = bic(cf.residual_rms, 1.0);
    // Exactly collinear wheels (one curvature, no corrections) have no two-wheel fit; the
    // common scale stands.
    let Ok(sf) = speed_fit(&d) else {
        return Ok(Wheels {
            ground_scale_left: common,
            ground_scale_right: common,
            per_wheel: false,
            difference: f64::NAN,
            difference_ci95: f64::INFINITY,
            bic_per_wheel: f64::NAN,
            bic_common,
        });
    };
    let bic_per_wheel = bic(sf.residual_rms, 2.0);
    let c = &sf.covariance;
    let difference = 2.0 * (sf.coefficients[1] - sf.coefficients[0]);
    let difference_ci95 = 1.96 * 2.0 * (c[0][0] + c[1][1] - 2.0 * c[0][1]).max(0.0).sqrt();
    let per_wheel = bic_per_wheel < bic_common && difference_ci95 <= RESOLVED;
    let (l, r) = if per_wheel {
        (
            Estimate::new(2.0 * sf.coefficients[0], 2.0 * sf.std_errors[0], n),
            Estimate::new(2.0 * sf.coefficients[1], 2.0 * sf.std_errors[1], n),
        )
    } else {
        (common, common)
    };
    Ok(Wheels {
        ground_scale_left: l,
        ground_scale_right: r,
        per_wheel,
        difference,
        difference_ci95,
        bic_per_wheel,
        bic_common,
    })
}

/// Fits the track multiplier (fits 1 and 2); `track_width` is the configured `b`. The yaw
/// rate must not come from the wheel odometry (see [`super::identify`]).
pub fn track(iv: &[Interval], track_width: f64, min_speed: f64) -> Result<Estimate, Error> {
    let d = data(iv, min_speed);
    let sf = speed_fit(&d)?;
    let neg_vl: Vec<f64> = d.vl.iter().map(|v| -v).collect();
    let wf = fit(
        &["minus_v_left", "v_right"],
        &[neg_vl, d.vr.clone()],
        &d.omega,
    )
    .map_err(|e| {
        Error::Fit(format!(
            "track width: {e} (the run must turn both ways or at more than one curvature)"
        ))
    })?;
    let (sa, sb) = (&sf.covariance, &wf.covariance);
    // S = k_l + k_r = 2(a_l + a_r); T = β_l + β_r; m_b = S/(T·b).
    let s_sum = 2.0 * (sf.coefficients[0] + sf.coefficients[1]);
    let var_s = 4.0 * (sa[0][0] + sa[1][1] + 2.0 * sa[0][1]);
    let t_sum = wf.coefficients[0] + wf.coefficients[1];
    let var_t = sb[0][0] + sb[1][1] + 2.0 * sb[0][1];
    if !(t_sum.abs() > 0.0) {
        return Err(Error::Fit(
            "track width: the yaw rate does not follow the wheel speeds (β_l + β_r = 0)".into(),
        ));
    }
    let mb = s_sum / (t_sum * track_width);
    let se_mb = mb.abs() * (var_s / (s_sum * s_sum) + var_t / (t_sum * t_sum)).sqrt();
    Ok(Estimate::new(mb, se_mb, d.v.len()))
}
