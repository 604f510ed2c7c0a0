//! GPS fix intervals: what the ground did between two consecutive fixes, next to what the
//! robot's heading and wheels did over the same interval. The slip and calibration fits work on
//! these.
//!
//! For consecutive fixes at epochs `t₀ < t₁` (`valid_ns`, `h = t₁ − t₀`) with quality > 0:
//! - ground speed `V` and course `χ` are the receiver's (the chord between the two epochs);
//! - `θ_mid` is the pose heading interpolated at `(t₀ + t₁)/2`; for motion on an arc with
//!   constant `v, ω, β` the chord points along `θ_mid + β`, so the side-slip angle is
//!   `β = wrap(χ − θ_mid)`;
//! - the yaw rate is the mean over the interval, `ω = (θ(t₁) − θ(t₀))/h` (heading unwrapped),
//!   and `v_mid` the pose's speed at the mid time;
//! - the wheel surface speeds `v_l, v_r` are the means of the encoder speeds logged in
//!   `(t₀, t₁]`.

use crate::error::Error;
use crate::frame::{f64s, u64s};
use crate::read::Log;
use furrow_control::angle::wrap;
use furrow_control::msg::topic;

/// One interval between two fixes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Mid time (ns).
    pub mid_ns: u64,
    pub h_s: f64,
    pub speed: f64,
    pub course: f64,
    pub theta_mid: f64,
    pub omega: f64,
    /// Ground speed along the arc: the chord speed `V` divided by `sinc(Δθ/2)`, `Δθ = ω·h`
    /// (a chord of an arc turning by `Δθ` is `sinc(Δθ/2)` times its length; exact for constant
    /// `v` and `ω` over the interval).
    pub arc_speed: f64,
    /// Pose speed `v` interpolated at the mid time (less noisy than the GPS speed).
    pub v_mid: f64,
    pub v_left: f64,
    pub v_right: f64,
}

/// Linear interpolation of `y` (at sorted `t`) at `x`; `None` outside `[t₀, t_last]`.
fn interp(t: &[f64], y: &[f64], x: f64) -> Option<f64> {
    if t.is_empty() || x < t[0] || x > t[t.len() - 1] {
        return None;
    }
    let i = t.partition_point(|&v| v <= x);
    if i == 0 {
        return Some(y[0]);
    }
    if i >= t.len() {
        return Some(y[t.len() - 1]);
    }
    let (t0, t1) = (t[i - 1], t[i]);
    if t1 == t0 {
        return Some(y[i - 1]);
    }
    Some(y[i - 1] + (x - t0) / (t1 - t0) * (y[i] - y[i - 1]))
}

/// `sin(x)/x`, 1 at 0 (series below 1e−4).
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// Heading unwrapped into a continuous angle.
fn unwrap(theta: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(theta.len());
    let mut acc = 0.0;
    for (i, &th) in theta.iter().enumerate() {
        if i == 0 {
            acc = th;
        } else {
            acc += wrap(th - theta[i - 1]);
        }
        out.push(acc);
    }
    out
}

/// The intervals of `log`: fixes from `/gps`, heading from `/pose/truth` (else `/pose`), wheels
/// from `/wheels`. Empty when a channel is missing. Times are relative to the first fix to keep
/// the interpolation in f64 precision.
pub fn intervals(log: &Log) -> Result<Vec<Interval>, Error> {
    let name = log.path.display();
    let ctx = |e: Error| e.within(name.to_string());
    let (Some(gps), Some(wheels)) = (log.channel(topic::GPS), log.channel(topic::WHEELS)) else {
        return Ok(Vec::new());
    };
    let (pose_topic, pose) = match (log.channel(topic::POSE_TRUTH), log.channel(topic::POSE)) {
        (Some(p), _) => (topic::POSE_TRUTH, p),
        (None, Some(p)) => (topic::POSE, p),
        _ => return Ok(Vec::new()),
    };
    let g = topic::GPS;
    let gt = u64s(gps, g, "valid_ns").map_err(ctx)?;
    let gs = f64s(gps, g, "speed_mps").map_err(ctx)?;
    let gc = f64s(gps, g, "course_rad").map_err(ctx)?;
    let gq = f64s(gps, g, "quality").map_err(ctx)?;
    let pt = u64s(pose, pose_topic, "valid_ns").map_err(ctx)?;
    let pth = unwrap(&f64s(pose, pose_topic, "theta").map_err(ctx)?);
    let pv = f64s(pose, pose_topic, "v").map_err(ctx)?;
    let w = topic::WHEELS;
    let wt = u64s(wheels, w, "valid_ns").map_err(ctx)?;
    let wl = f64s(wheels, w, "left_mps").map_err(ctx)?;
    let wr = f64s(wheels, w, "right_mps").map_err(ctx)?;
    let Some(&t_ref) = gt.first() else {
        return Ok(Vec::new());
    };
    let rel = |ns: u64| (ns as i128 - t_ref as i128) as f64 * 1e-9;
    let ptf: Vec<f64> = pt.iter().map(|&v| rel(v)).collect();
    let mut out = Vec::new();
    let mut wi = 0usize;
    for k in 1..gt.len() {
        if gq[k] <= 0.0 || gq[k - 1] <= 0.0 || gt[k] <= gt[k - 1] {
            continue;
        }
        let (t0, t1) = (rel(gt[k - 1]), rel(gt[k]));
        let h = t1 - t0;
        let mid = 0.5 * (t0 + t1);
        let (Some(th0), Some(th1), Some(thm), Some(vm)) = (
            interp(&ptf, &pth, t0),
            interp(&ptf, &pth, t1),
            interp(&ptf, &pth, mid),
            interp(&ptf, &pv, mid),
        ) else {
            continue;
        };
        // Wheel samples in (t0, t1].
        while wi < wt.len() && wt[wi] <= gt[k - 1] {
            wi += 1;
        }
        let mut j = wi;
        let (mut sl, mut sr, mut m) = (0.0, 0.0, 0usize);
        while j < wt.len() && wt[j] <= gt[k] {
            sl += wl[j];
            sr += wr[j];
            m += 1;
            j += 1;
        }
        if m == 0 {
            continue;
        }
        out.push(Interval {
            mid_ns: gt[k - 1] + (gt[k] - gt[k - 1]) / 2,
            h_s: h,
            speed: gs[k],
            course: gc[k],
            theta_mid: thm,
            omega: (th1 - th0) / h,
            arc_speed: gs[k] / sinc(0.5 * (th1 - th0)),
            v_mid: vm,
            v_left: sl / m as f64,
            v_right: sr / m as f64,
        });
    }
    Ok(out)
}
