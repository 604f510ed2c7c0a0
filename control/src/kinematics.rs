//! Differential-drive kinematics: the error transform of eq. (5), the wheel mapping, and
//! actuator limits that keep the commanded curvature.

use crate::angle::wrap;
use crate::geometry::{Pose2, TrackingError, Twist};

/// The tracking error in the robot frame, eq. (5):
///
/// ```text
/// x_e =  cosθ·(x_r − x) + sinθ·(y_r − y)
/// y_e = −sinθ·(x_r − x) + cosθ·(y_r − y)
/// θ_e = wrap(θ_r − θ)
/// ```
///
/// ```
/// use furrow_control::{geometry::Pose2, kinematics::tracking_error};
/// // Reference 1 m ahead of a robot heading north: x_e = 1, y_e = 0.
/// let robot = Pose2 { x: 0.0, y: 0.0, theta: std::f64::consts::FRAC_PI_2 };
/// let reference = Pose2 { x: 0.0, y: 1.0, theta: std::f64::consts::FRAC_PI_2 };
/// let e = tracking_error(robot, reference);
/// assert!((e.x_e - 1.0).abs() < 1e-12 && e.y_e.abs() < 1e-12 && e.theta_e == 0.0);
/// ```
#[inline]
pub fn tracking_error(robot: Pose2, reference: Pose2) -> TrackingError {
    let (s, c) = robot.theta.sin_cos();
    let dx = reference.x - robot.x;
    let dy = reference.y - robot.y;
    TrackingError {
        x_e: c * dx + s * dy,
        y_e: -s * dx + c * dy,
        theta_e: wrap(reference.theta - robot.theta),
    }
}

/// Wheel surface speeds `(v_l, v_r) = (v − ω·b/2, v + ω·b/2)` for track width `b` (eq. 2 with
/// the differential-drive constraint).
#[inline]
pub fn wheel_speeds(cmd: Twist, track_width: f64) -> (f64, f64) {
    let half = 0.5 * cmd.omega * track_width;
    (cmd.v - half, cmd.v + half)
}

/// The body twist from wheel surface speeds: `v = (v_l + v_r)/2`, `ω = (v_r − v_l)/b`.
#[inline]
pub fn twist_from_wheels(v_left: f64, v_right: f64, track_width: f64) -> Twist {
    Twist {
        v: 0.5 * (v_left + v_right),
        omega: (v_right - v_left) / track_width,
    }
}

/// Actuator limits of a differential-drive robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Track width `b` (m).
    pub track_width: f64,
    /// Per-wheel surface speed limit (m/s); `None` = unlimited (the paper's simulations).
    pub max_wheel_speed: Option<f64>,
    /// Per-wheel acceleration limit (m/s²); `None` = unlimited.
    pub max_wheel_accel: Option<f64>,
}

impl Limits {
    /// The limits of a `[robot]`.
    pub fn of(robot: &crate::config::RobotConfig) -> Self {
        Limits {
            track_width: robot.track_width_m,
            max_wheel_speed: robot.max_wheel_speed_mps,
            max_wheel_accel: robot.max_wheel_accel_mps2,
        }
    }

    /// Applies the limits to the requested command, given the previous applied command and the
    /// control period `dt`. Returns the command and whether a limit changed it.
    ///
    /// Both limits scale `(v, ω)` by one factor λ ∈ [0, 1], so the curvature `κ = ω/v` the law
    /// asked for is kept: a robot told to turn on a 7 m circle at a speed it cannot reach turns
    /// on the same circle, slower (scaling each wheel separately would straighten the turn).
    /// - speed: λ = min(1, w_max / max(|v_l|, |v_r|));
    /// - acceleration: the largest λ with |λ·v_i − v_i,prev| ≤ a_max·dt for both wheels. When no
    ///   such λ exists (the curvature itself changes faster than the wheels can follow), each
    ///   wheel moves toward its target by a_max·dt: curvature cannot be kept then.
    ///
    /// Allocation-free; finite inputs give finite outputs.
    pub fn apply(&self, requested: Twist, previous: Twist, dt: f64) -> (Twist, bool) {
        let b = self.track_width;
        let (mut tl, mut tr) = wheel_speeds(requested, b);
        if let Some(w_max) = self.max_wheel_speed {
            let peak = tl.abs().max(tr.abs());
            if peak > w_max {
                let k = w_max / peak;
                tl *= k;
                tr *= k;
            }
        }
        if let Some(a_max) = self.max_wheel_accel {
            let d = a_max * dt.max(0.0);
            let (pl, pr) = wheel_speeds(previous, b);
            let (lo_l, hi_l) = scale_interval(tl, pl, d);
            let (lo_r, hi_r) = scale_interval(tr, pr, d);
            let lo = lo_l.max(lo_r).max(0.0);
            let hi = hi_l.min(hi_r).min(1.0);
            if lo <= hi {
                tl *= hi;
                tr *= hi;
            } else {
                tl = pl + (tl - pl).clamp(-d, d);
                tr = pr + (tr - pr).clamp(-d, d);
            }
        }
        let out = twist_from_wheels(tl, tr, b);
        // Relative tolerance: the round trip through wheel speeds changes the last bits.
        let tol = 1e-12 * (1.0 + requested.v.abs() + requested.omega.abs());
        let saturated =
            (out.v - requested.v).abs() > tol || (out.omega - requested.omega).abs() > tol;
        (if saturated { out } else { requested }, saturated)
    }
}

/// The interval of λ with |λ·target − prev| ≤ d (possibly empty: lo > hi).
#[inline]
fn scale_interval(target: f64, prev: f64, d: f64) -> (f64, f64) {
    if target > 0.0 {
        ((prev - d) / target, (prev + d) / target)
    } else if target < 0.0 {
        ((prev + d) / target, (prev - d) / target)
    } else if prev.abs() <= d {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (1.0, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn error_transform_matches_hand_computation() {
        // Robot at (1, 2) heading 30°, reference at (3, 5) heading 100°.
        // Δ = (2, 3); cos30 = 0.8660254, sin30 = 0.5.
        // x_e = 0.8660254·2 + 0.5·3 = 3.2320508; y_e = −0.5·2 + 0.8660254·3 = 1.5980762.
        let robot = Pose2 {
            x: 1.0,
            y: 2.0,
            theta: 30f64.to_radians(),
        };
        let reference = Pose2 {
            x: 3.0,
            y: 5.0,
            theta: 100f64.to_radians(),
        };
        let e = tracking_error(robot, reference);
        assert!((e.x_e - 3.232_050_807_568_877).abs() < 1e-12);
        assert!((e.y_e - 1.598_076_211_353_316).abs() < 1e-12);
        assert!((e.theta_e - 70f64.to_radians()).abs() < 1e-12);
        // Wrapping: 170° − (−170°) = 340° is an error of −20°.
        let e = tracking_error(
            Pose2 {
                theta: (-170f64).to_radians(),
                ..robot
            },
            Pose2 {
                theta: 170f64.to_radians(),
                ..reference
            },
        );
        assert!((e.theta_e + 20f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn wheel_mapping_by_hand() {
        // v = 1, ω = 0.5, b = 0.6: v_l = 1 − 0.15 = 0.85, v_r = 1.15.
        let (l, r) = wheel_speeds(Twist { v: 1.0, omega: 0.5 }, 0.6);
        assert!((l - 0.85).abs() < 1e-15 && (r - 1.15).abs() < 1e-15);
        let t = twist_from_wheels(l, r, 0.6);
        assert!((t.v - 1.0).abs() < 1e-15 && (t.omega - 0.5).abs() < 1e-14);
        // Turning on the spot.
        let (l, r) = wheel_speeds(
            Twist {
                v: 0.0,
                omega: FRAC_PI_2,
            },
            1.0,
        );
        assert!((l + FRAC_PI_2 / 2.0).abs() < 1e-15 && (r - FRAC_PI_2 / 2.0).abs() < 1e-15);
    }

    #[test]
    fn speed_limit_keeps_curvature() {
        // The paper's k3·x_e with x_e = 0.5 asks for 25 m/s; with ω = 1 and b = 0.6 the right
        // wheel would be 25.3 m/s. Scaled to 2 m/s: λ = 2/25.3, v = 1.976…, ω = 0.0790…
        let lim = Limits {
            track_width: 0.6,
            max_wheel_speed: Some(2.0),
            max_wheel_accel: None,
        };
        let req = Twist {
            v: 25.0,
            omega: 1.0,
        };
        let (out, sat) = lim.apply(req, Twist::default(), 0.01);
        assert!(sat);
        let lambda = 2.0 / 25.3;
        assert!((out.v - 25.0 * lambda).abs() < 1e-12);
        assert!((out.omega - lambda).abs() < 1e-12);
        assert!(
            (out.omega / out.v - req.omega / req.v).abs() < 1e-12,
            "curvature kept"
        );
        let (l, r) = wheel_speeds(out, 0.6);
        assert!(l.abs() <= 2.0 + 1e-12 && (r - 2.0).abs() < 1e-12);
        // Within the limits nothing changes and nothing is flagged.
        let (out, sat) = lim.apply(Twist { v: 1.0, omega: 0.5 }, Twist::default(), 0.01);
        assert!(!sat && out == Twist { v: 1.0, omega: 0.5 });
    }

    #[test]
    fn acceleration_limit_scales_and_bounds_wheel_change() {
        // From rest, a = 1 m/s², dt = 0.1: each wheel may change by 0.1 m/s.
        // Request v = 1, ω = 1, b = 0.5: wheels (0.75, 1.25) → λ = 0.1/1.25 = 0.08.
        let lim = Limits {
            track_width: 0.5,
            max_wheel_speed: None,
            max_wheel_accel: Some(1.0),
        };
        let (out, sat) = lim.apply(Twist { v: 1.0, omega: 1.0 }, Twist::default(), 0.1);
        assert!(sat);
        assert!((out.v - 0.08).abs() < 1e-12 && (out.omega - 0.08).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn limits_hold_and_curvature_kept_when_possible(
            v in -30.0..30.0f64, w in -60.0..60.0f64,
            pv in -2.0..2.0f64, pw in -3.0..3.0f64,
            wmax in 0.1..3.0f64, amax in 0.1..10.0f64, dt in 0.001..0.2f64,
        ) {
            let b = 0.6;
            let lim = Limits { track_width: b, max_wheel_speed: Some(wmax), max_wheel_accel: Some(amax) };
            let prev_raw = Twist { v: pv, omega: pw };
            // A previous command is itself within the speed limit.
            let (prev, _) = Limits { max_wheel_accel: None, ..lim }.apply(prev_raw, prev_raw, dt);
            let (out, _) = lim.apply(Twist { v, omega: w }, prev, dt);
            let (l, r) = wheel_speeds(out, b);
            let (pl, pr) = wheel_speeds(prev, b);
            prop_assert!(l.abs() <= wmax + 1e-9 && r.abs() <= wmax + 1e-9);
            prop_assert!((l - pl).abs() <= amax * dt + 1e-9 && (r - pr).abs() <= amax * dt + 1e-9);
            // Speed limit alone: curvature is always kept (cross-multiplied to avoid 0/0).
            let (s, _) = Limits { max_wheel_accel: None, ..lim }.apply(Twist { v, omega: w }, prev, dt);
            prop_assert!((s.omega * v - w * s.v).abs() <= 1e-9 * (1.0 + v.abs() * w.abs()));
        }
    }
}
