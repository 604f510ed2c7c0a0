//! Longitudinal slip of each wheel: `slip = 1 − v_ground / (r·ω_wheel)`.
//!
//! Per GPS interval at speed: the ground speed along the heading `u = V_arc·cos(χ − θ_mid)`
//! (`V_arc`: the GPS speed corrected from chord to arc, see [`super::gps_intervals`]), and each
//! wheel's ground speed from the body motion, `u_l = u − ω·b/2`, `u_r = u + ω·b/2`; the encoder
//! gives `r·ω_wheel` (the logged surface speeds). Then `slip_l = 1 − u_l/v_l` (same for the
//! right), over intervals where the wheel turns (`|v_l| ≥ min_speed`). Two fits per wheel:
//! the mean slip ratio (intercept only: its standard error is the standard error of the mean),
//! and `slip = c₀ + c₁·accel + c₂·speed` with the acceleration from consecutive intervals'
//! speeds (central differences). The simulated plant has a constant ratio
//! (`(1 − s·g)·r·ω`): `c₀ = s·g`, `c₁ = c₂ = 0`.

use super::gps_intervals::Interval;
use super::lsq::{fit, LinearFit};
use crate::error::Error;
use serde::Serialize;

/// One wheel's slip fits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WheelSlip {
    /// Mean slip ratio and its standard error (`fit` with the single term `1`).
    pub mean: LinearFit,
    /// `slip = c₀ + c₁·accel + c₂·speed`; `null` when the run's speed and acceleration barely
    /// vary (the regressors cannot be separated from the intercept).
    pub vs_accel_speed: Option<LinearFit>,
    pub vs_accel_speed_error: Option<String>,
}

/// `fits.longitudinal_slip` in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LongitudinalSlip {
    pub left: WheelSlip,
    pub right: WheelSlip,
    pub min_speed_mps: f64,
}

fn wheel(
    which: &str,
    slip: Vec<f64>,
    accel: Vec<f64>,
    speed: Vec<f64>,
) -> Result<WheelSlip, Error> {
    let n = slip.len();
    let mean = fit(&["1"], &[vec![1.0; n]], &slip)
        .map_err(|e| e.within(format!("longitudinal slip ({which} wheel)")))?;
    let full = fit(
        &["1", "accel", "speed"],
        &[vec![1.0; n], accel, speed],
        &slip,
    );
    Ok(match full {
        Ok(f) => WheelSlip {
            mean,
            vs_accel_speed: Some(f),
            vs_accel_speed_error: None,
        },
        Err(e) => WheelSlip {
            mean,
            vs_accel_speed: None,
            vs_accel_speed_error: Some(e.to_string()),
        },
    })
}

/// Fits both wheels; `track_width` is the configured `b`.
pub fn longitudinal_slip(
    iv: &[Interval],
    track_width: f64,
    min_speed: f64,
) -> Result<LongitudinalSlip, Error> {
    let mut l = (Vec::new(), Vec::new(), Vec::new());
    let mut r = (Vec::new(), Vec::new(), Vec::new());
    for k in 1..iv.len().saturating_sub(1) {
        let i = &iv[k];
        let dt = (iv[k + 1].mid_ns as f64 - iv[k - 1].mid_ns as f64) * 1e-9;
        if !(dt > 0.0) || i.speed < min_speed {
            continue;
        }
        let accel = (iv[k + 1].speed - iv[k - 1].speed) / dt;
        let u = i.arc_speed * (i.course - i.theta_mid).cos();
        let half = 0.5 * i.omega * track_width;
        if i.v_left.abs() >= min_speed {
            l.0.push(1.0 - (u - half) / i.v_left);
            l.1.push(accel);
            l.2.push(u);
        }
        if i.v_right.abs() >= min_speed {
            r.0.push(1.0 - (u + half) / i.v_right);
            r.1.push(accel);
            r.2.push(u);
        }
    }
    Ok(LongitudinalSlip {
        left: wheel("left", l.0, l.1, l.2)?,
        right: wheel("right", r.0, r.1, r.2)?,
        min_speed_mps: min_speed,
    })
}
