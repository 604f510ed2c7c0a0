//! Differential-drive kinematics: the error transform of eq. (5), the wheel mapping, and
//! actuator limits that keep either the commanded curvature or the commanded yaw rate.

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

/// Which part of a command the limits give up first when it does not fit the wheels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Priority {
    /// Scale `(v, ω)` by one factor, keeping the curvature `κ = ω/v`: for laws that command a
    /// curvature (pure pursuit, Stanley), whose `v` is only the reference speed.
    #[default]
    Curvature,
    /// Keep ω (clamped only if ω alone does not fit) and take the whole reduction from `v`:
    /// for laws with an along-track term, where `v` enters the error dynamics (7) only
    /// through `ẋ_e` (see [`Limits::apply_keeping_yaw_rate`]).
    YawRate,
}

/// Actuator limits of a differential-drive robot.
///
/// The limits bind the wheel *surface* speeds. A command is in ground speeds; wheel `i` must
/// turn at `g_i·v_i` for a ground speed `v_i`, with `g_i` the ground-to-wheel gain
/// ([`Limits::wheel_gain`]): 1 for a controller that commands ground speeds as wheel speeds,
/// `1/(1 − s_i)` for one that compensates a longitudinal slip `s_i`. Every limit below is
/// therefore `g_i·|v_i| ≤ w_max` and `g_i·|Δv_i| ≤ a_max·dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Track width `b` (m).
    pub track_width: f64,
    /// Per-wheel surface speed limit (m/s); `None` = unlimited (the paper's simulations).
    pub max_wheel_speed: Option<f64>,
    /// Per-wheel acceleration limit (m/s²); `None` = unlimited.
    pub max_wheel_accel: Option<f64>,
    /// Ground-to-wheel gain `[g_left, g_right]` (≥ 1 with slip compensation; 1.0 = none).
    pub wheel_gain: [f64; 2],
}

/// The interval a ground wheel speed may take this period: speed limit `w` and the
/// acceleration step `d` around the previous `p` (both already divided by the wheel's gain).
/// When the previous speed lies outside the speed limit by more than one step, the interval
/// is the one reachable point toward it (acceleration is physics; the speed limit follows).
#[inline]
fn wheel_interval(w: f64, d: f64, p: f64) -> (f64, f64) {
    let lo = (-w).max(p - d);
    let hi = w.min(p + d);
    if lo <= hi {
        (lo, hi)
    } else if p > 0.0 {
        (lo, lo)
    } else {
        (hi, hi)
    }
}

impl Limits {
    /// The limits of a `[robot]`, for a controller without slip compensation (gains 1).
    pub fn of(robot: &crate::config::RobotConfig) -> Self {
        Limits {
            track_width: robot.track_width_m,
            max_wheel_speed: robot.max_wheel_speed_mps,
            max_wheel_accel: robot.max_wheel_accel_mps2,
            wheel_gain: [1.0, 1.0],
        }
    }

    /// The same limits for a controller whose wheel commands are `g_i` times the ground
    /// speeds (e.g. `g_i = 1/(1 − s_i)` to compensate slip `s_i`).
    pub fn with_wheel_gain(self, left: f64, right: f64) -> Self {
        Limits {
            wheel_gain: [left, right],
            ..self
        }
    }

    /// Per wheel, the ground-speed limit `w_max/g_i` and the step `a_max·dt/g_i`
    /// (∞ where a limit is absent).
    #[inline]
    fn per_wheel(&self, dt: f64) -> [(f64, f64); 2] {
        let w = self.max_wheel_speed.unwrap_or(f64::INFINITY);
        let d = self
            .max_wheel_accel
            .map_or(f64::INFINITY, |a| a * dt.max(0.0));
        self.wheel_gain.map(|g| (w / g, d / g))
    }

    /// The largest wheel gain times the wheel-to-body ratio on curvature `κ`:
    /// `max_i g_i·|1 ∓ κ·b/2|`, so that a body speed `v` on `κ` turns the faster wheel at
    /// this times `v`.
    #[inline]
    fn wheel_ratio(&self, curvature: f64) -> f64 {
        let half = 0.5 * curvature * self.track_width;
        (self.wheel_gain[0] * (1.0 - half).abs()).max(self.wheel_gain[1] * (1.0 + half).abs())
    }

    /// The largest forward speed on curvature `κ` (1/m) that leaves a fraction `margin` of the
    /// wheel speed limit for corrections:
    ///
    /// ```text
    /// v_max(κ) = w_max·(1 − margin) / max_i g_i·|1 ∓ κ·b/2|     (= w_max·(1 − m)/(1 + |κ|·b/2) for g = 1)
    /// ```
    ///
    /// `None` without a speed limit.
    ///
    /// ```
    /// use furrow_control::kinematics::Limits;
    /// let l = Limits { track_width: 0.6, max_wheel_speed: Some(2.0), max_wheel_accel: None, wheel_gain: [1.0, 1.0] };
    /// // A 3 m circle: the outer wheel runs 1 + 0.3/3 = 1.1 times the body speed.
    /// assert!((l.max_speed_on_curvature(1.0 / 3.0, 0.1).unwrap() - 1.8 / 1.1).abs() < 1e-12);
    /// ```
    pub fn max_speed_on_curvature(&self, curvature: f64, margin: f64) -> Option<f64> {
        self.max_wheel_speed
            .map(|w| w * (1.0 - margin) / self.wheel_ratio(curvature))
    }

    /// As [`Self::max_speed_on_curvature`] for the acceleration: the body acceleration on
    /// curvature `κ` that keeps every wheel within `(1 − margin)·a_max`.
    pub fn max_accel_on_curvature(&self, curvature: f64, margin: f64) -> Option<f64> {
        self.max_wheel_accel
            .map(|a| a * (1.0 - margin) / self.wheel_ratio(curvature))
    }

    /// [`Self::apply`] or [`Self::apply_keeping_yaw_rate`], as `priority` says.
    #[inline]
    pub fn apply_with(
        &self,
        priority: Priority,
        requested: Twist,
        previous: Twist,
        dt: f64,
    ) -> (Twist, bool) {
        match priority {
            Priority::Curvature => self.apply(requested, previous, dt),
            Priority::YawRate => self.apply_keeping_yaw_rate(requested, previous, dt),
        }
    }

    /// Applies the limits to the requested command, given the previous applied command and the
    /// control period `dt`. Returns the command and whether a limit changed it.
    ///
    /// Both limits scale `(v, ω)` by one factor λ ∈ [0, 1], so the curvature `κ = ω/v` the law
    /// asked for is kept: a robot told to turn on a 7 m circle at a speed it cannot reach turns
    /// on the same circle, slower (scaling each wheel separately would straighten the turn).
    /// - speed: λ = min(1, w_max / max(g_l·|v_l|, g_r·|v_r|));
    /// - acceleration: the largest λ with g_i·|λ·v_i − v_i,prev| ≤ a_max·dt for both wheels.
    ///   When no such λ exists (the curvature itself changes faster than the wheels can
    ///   follow), each wheel moves toward its target by a_max·dt/g_i: curvature cannot be kept
    ///   then.
    ///
    /// Allocation-free; finite inputs give finite outputs.
    pub fn apply(&self, requested: Twist, previous: Twist, dt: f64) -> (Twist, bool) {
        let b = self.track_width;
        let [gl, gr] = self.wheel_gain;
        let (mut tl, mut tr) = wheel_speeds(requested, b);
        if let Some(w_max) = self.max_wheel_speed {
            let peak = (gl * tl.abs()).max(gr * tr.abs());
            if peak > w_max {
                let k = w_max / peak;
                tl *= k;
                tr *= k;
            }
        }
        if self.max_wheel_accel.is_some() {
            let [(_, dl), (_, dr)] = self.per_wheel(dt);
            let (pl, pr) = wheel_speeds(previous, b);
            let (lo_l, hi_l) = scale_interval(tl, pl, dl);
            let (lo_r, hi_r) = scale_interval(tr, pr, dr);
            let lo = lo_l.max(lo_r).max(0.0);
            let hi = hi_l.min(hi_r).min(1.0);
            if lo <= hi {
                tl *= hi;
                tr *= hi;
            } else {
                tl = pl + (tl - pl).clamp(-dl, dl);
                tr = pr + (tr - pr).clamp(-dr, dr);
            }
        }
        self.finish(requested, twist_from_wheels(tl, tr, b))
    }

    /// Applies the limits keeping the law's yaw rate ω and taking the reduction from `v`.
    ///
    /// Why this is the right saturation for a law with an along-track term (`k3·x_e`,
    /// `Kx·x_e`): in the error dynamics (7)
    ///
    /// ```text
    /// ẋ_e = ω·y_e − v + v_r·cosθ_e,   ẏ_e = −ω·x_e + v_r·sinθ_e,   θ̇_e = ω_r − ω
    /// ```
    ///
    /// the robot's `v` appears only in `ẋ_e`. Replacing the law's `v` by any `v' ≠ v` while
    /// keeping its ω leaves `θ̇_e` and `ẏ_e` exactly as the law designed them, so the
    /// convergence of the heading and the lateral error (the sliding surface `s`, whose `ṡ`
    /// contains no `v`) is untouched; only `x_e` — the schedule — loses, by
    /// `ẋ_e' − ẋ_e = v − v'`. Scaling `(v, ω)` together instead also scales ω, which changes
    /// `θ̇_e` and breaks the reaching law exactly when the command saturates.
    ///
    /// With `h = ω·b/2` the wheels are `v_l = v − h`, `v_r = v + h`. Each ground wheel speed
    /// may lie in `I_i = [−w_i, w_i] ∩ [p_i − d_i, p_i + d_i]` (`w_i = w_max/g_i`,
    /// `d_i = a_max·dt/g_i`, `p_i` the previous wheel speed). A wheel difference `2h` is
    /// reachable iff `2h ∈ [lo(I_r) − hi(I_l), hi(I_r) − lo(I_l)]`: then ω is kept exactly,
    /// otherwise it is clamped into that range (ω alone does not fit). Then `v_l` is the value
    /// of `I_l ∩ (I_r − 2h)` nearest to the law's `v − h`.
    ///
    /// Allocation-free; finite inputs give finite outputs.
    pub fn apply_keeping_yaw_rate(
        &self,
        requested: Twist,
        previous: Twist,
        dt: f64,
    ) -> (Twist, bool) {
        let b = self.track_width;
        let [(wl, dl), (wr, dr)] = self.per_wheel(dt);
        let (pl, pr) = wheel_speeds(previous, b);
        let (l_lo, l_hi) = wheel_interval(wl, dl, pl);
        let (r_lo, r_hi) = wheel_interval(wr, dr, pr);
        // max/min rather than clamp: no panic on bounds that rounding leaves crossed.
        let asked = requested.omega * b;
        let two_h = asked.max(r_lo - l_hi).min(r_hi - l_lo);
        let h = 0.5 * two_h;
        let vl = (requested.v - h)
            .max(l_lo.max(r_lo - two_h))
            .min(l_hi.min(r_hi - two_h));
        let out = Twist {
            v: vl + h,
            // Kept bit for bit when it fits (ω·b/b may differ in the last bit).
            omega: if two_h == asked {
                requested.omega
            } else {
                two_h / b
            },
        };
        self.finish(requested, out)
    }

    /// The request itself when the limits changed nothing (beyond the last bits of the round
    /// trip through wheel speeds), else `out`; and whether they changed it.
    #[inline]
    fn finish(&self, requested: Twist, out: Twist) -> (Twist, bool) {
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
            wheel_gain: [1.0, 1.0],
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
            wheel_gain: [1.0, 1.0],
        };
        let (out, sat) = lim.apply(Twist { v: 1.0, omega: 1.0 }, Twist::default(), 0.1);
        assert!(sat);
        assert!((out.v - 0.08).abs() < 1e-12 && (out.omega - 0.08).abs() < 1e-12);
    }

    #[test]
    fn yaw_rate_priority_by_hand() {
        // The paper's k3·x_e asks for v = 25 m/s with ω = 1 rad/s, b = 0.6, w_max = 2:
        // ω·b/2 = 0.3 fits, so ω stays 1 and v = 2 − 0.3 = 1.7 (the right wheel at the limit),
        // where keeping curvature would have cut ω to 0.079 rad/s.
        let lim = Limits {
            track_width: 0.6,
            max_wheel_speed: Some(2.0),
            max_wheel_accel: None,
            wheel_gain: [1.0, 1.0],
        };
        let (out, sat) = lim.apply_keeping_yaw_rate(
            Twist {
                v: 25.0,
                omega: 1.0,
            },
            Twist::default(),
            0.01,
        );
        assert!(
            sat && out.omega == 1.0 && (out.v - 1.7).abs() < 1e-12,
            "{out:?}"
        );
        // ω alone too large: 10 rad/s needs 3 m/s per wheel; clamped to 2·2/0.6, v = 0.
        let (out, _) = lim.apply_keeping_yaw_rate(
            Twist {
                v: 1.0,
                omega: 10.0,
            },
            Twist::default(),
            0.01,
        );
        assert!(
            (out.omega - 4.0 / 0.6).abs() < 1e-12 && out.v.abs() < 1e-12,
            "{out:?}"
        );
        // A slip-compensating gain 1/(1 − 0.05) on the right wheel: its ground speed may reach
        // 2·0.95 = 1.9 m/s, so v = 1.9 − 0.3 = 1.6.
        let g = lim.with_wheel_gain(1.0, 1.0 / 0.95);
        let (out, _) = g.apply_keeping_yaw_rate(
            Twist {
                v: 25.0,
                omega: 1.0,
            },
            Twist::default(),
            0.01,
        );
        assert!(out.omega == 1.0 && (out.v - 1.6).abs() < 1e-12, "{out:?}");
        let (out, _) = g.apply(
            Twist {
                v: 25.0,
                omega: 1.0,
            },
            Twist::default(),
            0.01,
        );
        let (_, r) = wheel_speeds(out, 0.6);
        assert!(
            (r / 0.95 - 2.0).abs() < 1e-12,
            "curvature-keeping with the gain: {out:?}"
        );
    }

    /// The speed cap against its closed form on a circle of radius R (g = 1): the outer wheel
    /// turns at v·(1 + b/(2R)), so v_max = w·(1 − m)/(1 + b/(2R)); and at that speed the outer
    /// wheel is exactly at w·(1 − m), for either turning direction.
    #[test]
    fn speed_cap_on_a_circle_is_the_closed_form() {
        let lim = Limits {
            track_width: 0.6,
            max_wheel_speed: Some(2.0),
            max_wheel_accel: Some(2.0),
            wheel_gain: [1.0, 1.0],
        };
        for r in [0.5, 3.0, 7.0, 100.0] {
            for sign in [1.0, -1.0] {
                let k = sign / r;
                let v = lim.max_speed_on_curvature(k, 0.1).unwrap();
                assert!((v - 1.8 / (1.0 + 0.3 / r)).abs() < 1e-12, "R = {r}");
                let (l, rw) = wheel_speeds(Twist { v, omega: k * v }, 0.6);
                assert!((l.abs().max(rw.abs()) - 1.8).abs() < 1e-12);
                let a = lim.max_accel_on_curvature(k, 0.1).unwrap();
                assert!((a - 1.8 / (1.0 + 0.3 / r)).abs() < 1e-12);
            }
        }
        // A radius below b/2: the inner wheel runs backwards, the outer still sets the cap.
        let v = lim.max_speed_on_curvature(1.0 / 0.2, 0.0).unwrap();
        assert!((v - 2.0 / 2.5).abs() < 1e-12);
        assert_eq!(
            Limits {
                max_wheel_speed: None,
                ..lim
            }
            .max_speed_on_curvature(1.0, 0.1),
            None
        );
    }

    proptest! {
        #[test]
        fn limits_hold_and_curvature_kept_when_possible(
            v in -30.0..30.0f64, w in -60.0..60.0f64,
            pv in -2.0..2.0f64, pw in -3.0..3.0f64,
            wmax in 0.1..3.0f64, amax in 0.1..10.0f64, dt in 0.001..0.2f64,
        ) {
            let b = 0.6;
            let lim = Limits { track_width: b, max_wheel_speed: Some(wmax), max_wheel_accel: Some(amax), wheel_gain: [1.0, 1.0] };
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

        /// Yaw-rate priority: the output never exceeds the wheel limits (surface speeds g_i·v_i
        /// and their change), and when some v makes the law's ω fit — found here by a scan
        /// over v, independently of the interval algebra — ω is kept exactly; when the whole
        /// request fits it is returned unchanged.
        #[test]
        fn yaw_rate_priority_holds_limits_and_keeps_omega(
            v in -30.0..30.0f64, w in -12.0..12.0f64,
            pv in -2.0..2.0f64, pw in -4.0..4.0f64,
            wmax in 0.5..3.0f64, amax in 0.1..10.0f64, dt in 0.001..0.2f64,
            gl in 1.0..1.25f64, gr in 1.0..1.25f64,
        ) {
            let b = 0.6;
            let lim = Limits { track_width: b, max_wheel_speed: Some(wmax), max_wheel_accel: Some(amax), wheel_gain: [gl, gr] };
            let prev_raw = Twist { v: pv, omega: pw };
            let (prev, _) = Limits { max_wheel_accel: None, ..lim }.apply(prev_raw, prev_raw, dt);
            let req = Twist { v, omega: w };
            let (out, sat) = lim.apply_keeping_yaw_rate(req, prev, dt);
            let (l, r) = wheel_speeds(out, b);
            let (pl, pr) = wheel_speeds(prev, b);
            let tol = 1e-9;
            prop_assert!(gl * l.abs() <= wmax + tol && gr * r.abs() <= wmax + tol, "{out:?}");
            prop_assert!(gl * (l - pl).abs() <= amax * dt + tol && gr * (r - pr).abs() <= amax * dt + tol);
            let fits = |t: Twist| {
                let (l, r) = wheel_speeds(t, b);
                gl * l.abs() <= wmax && gr * r.abs() <= wmax
                    && gl * (l - pl).abs() <= amax * dt && gr * (r - pr).abs() <= amax * dt
            };
            let omega_fits = (0..=4000).any(|k| fits(Twist { v: -wmax + 2.0 * wmax * k as f64 / 4000.0, omega: w }));
            if omega_fits {
                prop_assert_eq!(out.omega, w);
            }
            if fits(req) {
                prop_assert!(!sat && out == req);
            }
        }
    }
}
