//! Lateral slip: the side-slip angle against lateral acceleration.
//!
//! Per GPS interval ([`super::gps_intervals`]) at speed (`V, |v| ≥ min_speed`):
//! `β = wrap(χ − θ_mid)` (`wrap(χ − θ_mid − π)` when reversing, `v < 0`), fitted as `β = c₀ + c₁·a`, `a = |v|·ω` (m/s², the lateral
//! acceleration with the sign of the turn; `v` the pose's speed at the mid time, not the GPS
//! speed, whose noise would bias `c₁` towards 0). The simulated plant skids with
//! `β = −clamp(k·g·|v|·ω, ±0.5)`, so `c₁ = −k·g` and `side_slip_gain = −c₁`; `c₀` absorbs a
//! constant heading bias (a misaligned heading sensor).

use super::gps_intervals::Interval;
use super::lsq::{fit, LinearFit};
use crate::error::Error;
use furrow_control::angle::wrap;
use serde::Serialize;

/// `fits.lateral_slip` in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LateralSlip {
    /// `β = c₀ + c₁·|v|ω`: terms `1` and `lat_accel`.
    pub fit: LinearFit,
    /// `−c₁` (rad per m/s²): comparable with `plant.side_slip_gain_rad_per_mps2 × ground factor`.
    pub side_slip_gain_rad_per_mps2: f64,
    pub side_slip_gain_std_error: f64,
    /// Intervals used, and the speed threshold.
    pub min_speed_mps: f64,
}

/// The points `(|v|·ω, β)` the fit uses.
pub fn points(iv: &[Interval], min_speed: f64) -> (Vec<f64>, Vec<f64>) {
    iv.iter()
        .filter(|i| i.speed >= min_speed && i.v_mid.abs() >= min_speed)
        .map(|i| {
            // Reversing, the velocity points along θ + π + β.
            let back = if i.v_mid < 0.0 {
                std::f64::consts::PI
            } else {
                0.0
            };
            (i.v_mid.abs() * i.omega, wrap(i.course - i.theta_mid - back))
        })
        .unzip()
}

/// Fits the side slip; errors say why it cannot (too few points, no turning).
pub fn lateral_slip(iv: &[Interval], min_speed: f64) -> Result<LateralSlip, Error> {
    let (a, beta) = points(iv, min_speed);
    let f = fit(&["1", "lat_accel"], &[vec![1.0; a.len()], a], &beta)
        .map_err(|e| e.within("lateral slip"))?;
    Ok(LateralSlip {
        side_slip_gain_rad_per_mps2: -f.coefficients[1],
        side_slip_gain_std_error: f.std_errors[1],
        fit: f,
        min_speed_mps: min_speed,
    })
}
