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
//!    single circle); otherwise the fit says so;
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
use crate::fits::lsq::fit;
use serde::Serialize;

/// `wheels` of the identification.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Wheels {
    /// Ground speed over encoder speed of each wheel, `m_r·(1 − s)`.
    pub ground_scale_left: Estimate,
    pub ground_scale_right: Estimate,
    /// True track over `robot.track_width_m`.
    pub track_width_multiplier: Estimate,
}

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

/// Fits the ground scales and the track multiplier; `track_width` is the configured `b`.
pub fn wheels(iv: &[Interval], track_width: f64, min_speed: f64) -> Result<Wheels, Error> {
    let use_: Vec<&Interval> = iv
        .iter()
        .filter(|i| i.speed >= min_speed && i.v_mid >= min_speed)
        .collect();
    let vl: Vec<f64> = use_.iter().map(|i| i.v_left).collect();
    let vr: Vec<f64> = use_.iter().map(|i| i.v_right).collect();
    let v: Vec<f64> = use_.iter().map(|i| i.arc_speed).collect();
    let sf = fit(&["v_left", "v_right"], &[vl.clone(), vr.clone()], &v)
        .map_err(|e| e.within("wheel ground scales"))?;
    let (kl, kr) = (2.0 * sf.coefficients[0], 2.0 * sf.coefficients[1]);
    let neg_vl: Vec<f64> = vl.iter().map(|v| -v).collect();
    let w: Vec<f64> = use_.iter().map(|i| i.omega).collect();
    let wf = fit(&["minus_v_left", "v_right"], &[neg_vl, vr], &w).map_err(|e| {
        Error::Fit(format!(
            "track width: {e} (the run must turn both ways or at more than one curvature)"
        ))
    })?;
    let (sa, sb) = (&sf.covariance, &wf.covariance);
    // S = k_l + k_r = 2(a_l + a_r); T = β_l + β_r; m_b = S/(T·b).
    let s_sum = kl + kr;
    let var_s = 4.0 * (sa[0][0] + sa[1][1] + 2.0 * sa[0][1]);
    let t_sum = wf.coefficients[0] + wf.coefficients[1];
    let var_t = sb[0][0] + sb[1][1] + 2.0 * sb[0][1];
    let mb = s_sum / (t_sum * track_width);
    let se_mb = mb.abs() * (var_s / (s_sum * s_sum) + var_t / (t_sum * t_sum)).sqrt();
    let n = use_.len();
    Ok(Wheels {
        ground_scale_left: Estimate::new(kl, 2.0 * sf.std_errors[0], n),
        ground_scale_right: Estimate::new(kr, 2.0 * sf.std_errors[1], n),
        track_width_multiplier: Estimate::new(mb, se_mb, n),
    })
}
