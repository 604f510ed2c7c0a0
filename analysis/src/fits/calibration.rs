//! Kinematic calibration: the wheel-radius and track-width multipliers that best explain the
//! GPS motion from wheel odometry.
//!
//! Odometry with radius multiplier `m_r` and track multiplier `m_b` predicts
//! `v = m_r·(v_l + v_r)/2` and `ω = m_r·(v_r − v_l)/(m_b·b)`. Two fits through the origin:
//! `u = c_v·v_odo` with `u = V_arc·cos(χ − θ_mid)` the GPS speed along the heading (`V_arc`:
//! corrected from chord to arc, see [`super::gps_intervals`]), and
//! `ω = c_ω·ω_odo` with `ω` the mean yaw rate of the interval; then `m_r = c_v` and
//! `m_b = c_v/c_ω` (standard error by first-order propagation:
//! `se(m_b) = m_b·√((se_v/c_v)² + (se_ω/c_ω)²)`). Entering `wheel_radius × m_r` and
//! `track_width × m_b` in the config makes odometry agree with the GPS. Equal slip `s` on both
//! wheels gives `m_r = 1 − s`, `m_b = 1`.

use super::gps_intervals::Interval;
use super::lsq::{fit, LinearFit};
use crate::error::Error;
use serde::Serialize;

/// `fits.kinematic_calibration` in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    pub speed_fit: LinearFit,
    pub yaw_rate_fit: LinearFit,
    pub wheel_radius_multiplier: f64,
    pub wheel_radius_multiplier_std_error: f64,
    pub track_width_multiplier: f64,
    pub track_width_multiplier_std_error: f64,
}

/// Fits the multipliers; `track_width` is the configured `b`.
pub fn calibration(
    iv: &[Interval],
    track_width: f64,
    min_speed: f64,
) -> Result<Calibration, Error> {
    let use_: Vec<&Interval> = iv.iter().filter(|i| i.speed >= min_speed).collect();
    let v_odo: Vec<f64> = use_.iter().map(|i| 0.5 * (i.v_left + i.v_right)).collect();
    let w_odo: Vec<f64> = use_
        .iter()
        .map(|i| (i.v_right - i.v_left) / track_width)
        .collect();
    let u: Vec<f64> = use_
        .iter()
        .map(|i| i.arc_speed * (i.course - i.theta_mid).cos())
        .collect();
    let w: Vec<f64> = use_.iter().map(|i| i.omega).collect();
    let sf = fit(&["v_odometry"], &[v_odo], &u).map_err(|e| e.within("calibration (speed)"))?;
    let wf = fit(&["omega_odometry"], &[w_odo], &w)
        .map_err(|e| Error::Fit(format!("calibration (yaw rate): {e} (the run must turn)")))?;
    let (cv, sv) = (sf.coefficients[0], sf.std_errors[0]);
    let (cw, sw) = (wf.coefficients[0], wf.std_errors[0]);
    let mb = cv / cw;
    Ok(Calibration {
        wheel_radius_multiplier: cv,
        wheel_radius_multiplier_std_error: sv,
        track_width_multiplier: mb,
        track_width_multiplier_std_error: mb.abs() * ((sv / cv).powi(2) + (sw / cw).powi(2)).sqrt(),
        speed_fit: sf,
        yaw_rate_fit: wf,
    })
}
