//! The reference speed the wheel limits allow along a path.
//!
//! On curvature `κ` a body speed `v` turns the outer wheel at `g·v·(1 + |κ|·b/2)`
//! ([`Limits::max_speed_on_curvature`]). A reference faster than that cannot be driven, and
//! one just at it leaves the controller nothing to correct with. So the reference speed at arc
//! length `s` is capped by
//!
//! ```text
//! v_max(s) = w_max·(1 − m) / max_i g_i·|1 ∓ κ(s)·b/2|          (m = reference.correction_margin)
//! v_cap(s) = min over s' ∈ [s, s + L] of √(v_max(s')² + 2·a(s')·(s' − s))
//! ```
//!
//! with `a(s') = a_max·(1 − m) / max_i g_i·|1 ∓ κ(s')·b/2|` the deceleration the wheels can
//! give on that curvature and `L = v_nominal² / a(κ = 0)` twice the distance to brake from
//! the nominal speed on a straight (enough for any bend of radius ≥ b/2): the reference starts braking early enough to enter a tighter bend at its
//! cap. The generator then lets the speed rise at most by `a(s)·dt` per period, so every
//! change of the reference speed is one the wheels can follow.

use super::Path;
use crate::kinematics::Limits;

/// Look-ahead samples at most per call (the cost of one period is bounded).
const MAX_SAMPLES: usize = 200;
/// Look-ahead resolution (m): finer than any bend a field robot drives.
const STEP_M: f64 = 0.05;

/// The wheel limits and the margin the reference keeps free for corrections.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedLimit {
    pub limits: Limits,
    /// Fraction of the wheel limits left to the controller, in [0, 1).
    pub margin: f64,
}

impl SpeedLimit {
    /// `v_cap(s)` for travel in the direction of `sign(direction)` from arc length `s`, for a
    /// reference whose nominal speed is `nominal` (m/s, > 0). `f64::INFINITY` without a wheel
    /// speed limit. Allocation-free.
    ///
    /// ```
    /// use furrow_control::kinematics::Limits;
    /// use furrow_control::reference::{Circle, SpeedLimit};
    /// let l = Limits { track_width: 0.6, max_wheel_speed: Some(2.0), max_wheel_accel: Some(2.0), wheel_gain: [1.0, 1.0] };
    /// let c = Circle::new(0.0, 0.0, 3.0, 0.0, true).unwrap();
    /// let cap = SpeedLimit { limits: l, margin: 0.1 }.cap(&c, 5.0, 1.8, 1.0);
    /// assert!((cap - 1.8 / 1.1).abs() < 1e-12); // constant curvature: the closed form
    /// ```
    pub fn cap(&self, path: &dyn Path, s: f64, nominal: f64, direction: f64) -> f64 {
        let m = self.margin;
        let v_at = |s: f64| {
            self.limits
                .max_speed_on_curvature(path.curvature(s), m)
                .unwrap_or(f64::INFINITY)
        };
        let mut cap = v_at(s);
        if !cap.is_finite() {
            return cap;
        }
        // The braking distance from the nominal speed at the straight-line deceleration,
        // doubled: a bend decelerates at a_straight/(1 + |κ|·b/2), at least half of it for any
        // radius ≥ b/2 (a robot that does not pivot).
        let Some(a_straight) = self.limits.max_accel_on_curvature(0.0, m) else {
            return cap;
        };
        let reach = nominal * nominal / a_straight;
        if !(reach.is_finite() && reach > 0.0) {
            return cap;
        }
        let n = ((reach / STEP_M).ceil() as usize).clamp(1, MAX_SAMPLES);
        let ds = reach / n as f64;
        let dir = if direction < 0.0 { -1.0 } else { 1.0 };
        for k in 1..=n {
            let d = ds * k as f64;
            let k = path.curvature(s + dir * d);
            let v = self
                .limits
                .max_speed_on_curvature(k, m)
                .unwrap_or(f64::INFINITY);
            let a = self
                .limits
                .max_accel_on_curvature(k, m)
                .unwrap_or(f64::INFINITY);
            cap = cap.min((v * v + 2.0 * a * d).sqrt());
        }
        cap
    }

    /// The acceleration the reference may take at arc length `s` (m/s²; ∞ without a limit).
    pub fn accel(&self, path: &dyn Path, s: f64) -> f64 {
        self.limits
            .max_accel_on_curvature(path.curvature(s), self.margin)
            .unwrap_or(f64::INFINITY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{polyline, Line};

    fn lim() -> SpeedLimit {
        SpeedLimit {
            limits: Limits {
                track_width: 0.6,
                max_wheel_speed: Some(2.0),
                max_wheel_accel: Some(2.0),
                wheel_gain: [1.0, 1.0],
            },
            margin: 0.1,
        }
    }

    /// Before a bend the cap follows the braking parabola: on a straight line leading into a
    /// tight turn, the cap at distance d before the turn is at most √(v_turn² + 2·a·d) with
    /// a = 2·0.9 m/s² (straight wheels), and far from the bend it is the straight cap 1.8 m/s.
    #[test]
    fn brakes_before_a_bend() {
        // Straight 10 m east into a hairpin of about 1 m radius, smoothed by the spline.
        let p = polyline(
            &[
                (0.0, 0.0),
                (10.0, 0.0),
                (11.0, 1.0),
                (10.0, 2.0),
                (0.0, 2.0),
            ],
            false,
        )
        .unwrap();
        let sl = lim();
        // Tightest curvature of the spline near the corner.
        let (s_k, k_max) = (0..2400)
            .map(|i| {
                let s = 0.01 * i as f64;
                (s, p.at(s).curvature.abs())
            })
            .fold((0.0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        let v_turn = sl.limits.max_speed_on_curvature(k_max, 0.1).unwrap();
        // Below 1.4 m/s, so the braking parabola at 0.2 m (√(1.4² + 0.72) = 1.63) is under
        // the straight cap 1.8 and the check below fails without the look-ahead.
        assert!(v_turn < 1.4, "the hairpin binds: {v_turn}");
        for d in [0.2, 0.5, 1.0] {
            let cap = sl.cap(&p, s_k - d, 3.0, 1.0);
            assert!(
                cap <= (v_turn * v_turn + 2.0 * 1.8 * d).sqrt() + 1e-9,
                "d = {d}: {cap}"
            );
        }
        let l = Line::new(0.0, 0.0, 100.0, 0.0).unwrap();
        assert!((sl.cap(&l, 10.0, 3.0, 1.0) - 1.8).abs() < 1e-12);
    }
}
