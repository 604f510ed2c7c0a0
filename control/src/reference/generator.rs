//! The reference robot of eq. (3) that the control loop follows:
//!
//! ```text
//! ẋ_r = v_r·cosθ_r,   ẏ_r = v_r·sinθ_r,   θ̇_r = ω_r
//! ```
//!
//! realised on a [`Path`] by `p_r = p(s)`, `θ_r = θ(s)` (the tangent), `ω_r = κ(s)·v_r` with
//! `ṡ = v_r`. Two timings:
//!
//! - [`Timing::Time`], as in the paper: `s(t) = s_start + speed·t`. A robot that falls behind
//!   is pulled by a growing along-track error.
//! - [`Timing::Path`], for field work: the reference is the robot's own projection on the
//!   path, tracked continuously; the along-track error is zero by construction and the
//!   controller only sees lateral and heading errors.
//!
//! An open path ends: when the reference reaches the end it stops there (`v_r = ω_r = 0`).
//!
//! With a [`SpeedLimit`] (the robot's wheel limits, [`ReferenceGenerator::with_speed_limit`])
//! the speed is `v_r(s) = min(speed, v_cap(s), v_r,prev + a(s)·dt)`: slowed where the
//! curvature and a correction margin would not fit the wheels (see [`super::speed_limit`]).
//! In path timing that is the speed the reference asks of the robot at its projection; in
//! time timing the schedule becomes `ṡ = v_r(s)`, i.e. `s(t) = s_start + speed·t − lag(t)`
//! with `laġ = speed − v_r`, which is exactly the paper's schedule wherever the cap does
//! not bind (`lag` stays 0).

use super::pivot::PivotTracker;
use super::{Path, SpeedLimit};
use crate::error::Error;
use crate::geometry::{Pose2, RefPoint};
use std::sync::Arc;

/// How the reference moves along the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// On the clock: `s(t) = s_start + speed·t` (the paper's references).
    Time,
    /// At the robot's projection on the path.
    Path,
}

/// Generates [`RefPoint`]s along a path, one per control period, without allocating.
///
/// ```
/// use furrow_control::geometry::Pose2;
/// use furrow_control::reference::{Circle, ReferenceGenerator, Timing};
/// // The paper's circle of radius 2, driven consistently: v_r = 0.5 m/s, ω_r = 0.25 rad/s.
/// let circle = Circle::new(0.0, 0.0, 2.0, 0.0, true).unwrap();
/// let mut gen = ReferenceGenerator::new(std::sync::Arc::new(circle), Timing::Time, 0.5, 0.0);
/// let r = gen.sample(1.0, Pose2::default());
/// assert!((r.v - 0.5).abs() < 1e-12 && (r.omega - 0.25).abs() < 1e-12);
/// ```
pub struct ReferenceGenerator {
    path: Arc<dyn Path>,
    timing: Timing,
    speed: f64,
    s_start: f64,
    /// The robot's last projection (unwrapped on closed paths), the next call's hint.
    robot_s: f64,
    tracked: bool,
    /// The wheel limits the speed is capped by; `None`: always `speed`.
    limit: Option<SpeedLimit>,
    /// |v_r| of the last sample (∞ before the first: the reference starts at its cap).
    v_last: f64,
    /// Time of the last sample (NaN before the first).
    t_last: f64,
    /// Time timing: how far the capped schedule is behind `s_start + speed·t` (m, ≥ 0).
    lag: f64,
    /// Whether the last sample was slowed below `speed` by the limits.
    slowed: bool,
    /// Path timing, forward: the route's pivots.
    pivot: PivotTracker,
}

impl std::fmt::Debug for ReferenceGenerator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReferenceGenerator")
            .field("length", &self.path.length())
            .field("closed", &self.path.is_closed())
            .field("timing", &self.timing)
            .field("speed", &self.speed)
            .field("s_start", &self.s_start)
            .field("robot_s", &self.robot_s)
            .finish()
    }
}

impl ReferenceGenerator {
    /// A generator on `path` at `speed` (m/s; negative drives the path backwards) starting at
    /// arc length `s_start` (m). In [`Timing::Path`] `s_start` is where the robot is expected
    /// to start: it is the first projection's hint.
    ///
    /// Non-finite `speed` or `s_start` are replaced by 0 so the generator stays usable;
    /// [`Self::try_new`] reports them instead.
    pub fn new(path: Arc<dyn Path>, timing: Timing, speed: f64, s_start: f64) -> Self {
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        ReferenceGenerator {
            path,
            timing,
            speed: finite(speed),
            s_start: finite(s_start),
            robot_s: finite(s_start),
            tracked: false,
            limit: None,
            v_last: f64::INFINITY,
            t_last: f64::NAN,
            lag: 0.0,
            slowed: false,
            pivot: PivotTracker::default(),
        }
    }

    /// The same generator with its speed capped so that the path's curvature and the
    /// limit's correction margin fit the wheels (module doc). The robot starts at rest, so
    /// the reference ramps up from 0 at the acceleration the wheels can give: a schedule that
    /// starts at full speed puts the robot behind by `v²/(2a)` before it has moved, which a
    /// law with an along-track term then chases at the limits.
    pub fn with_speed_limit(self, limit: SpeedLimit) -> Self {
        ReferenceGenerator {
            limit: Some(limit),
            v_last: 0.0,
            ..self
        }
    }

    /// Whether the last [`Self::sample`] ran below the nominal speed because of the wheel
    /// limits.
    pub fn slowed(&self) -> bool {
        self.slowed
    }

    /// Whether the last [`Self::sample`] was turning on the spot at a pivot
    /// ([`super::pivot`]).
    pub fn pivoting(&self) -> bool {
        self.pivot.active()
    }

    /// Time timing: how far the schedule is behind the nominal `s_start + speed·t` because
    /// the limits slowed it (m); 0 in path timing.
    pub fn lag(&self) -> f64 {
        self.lag
    }

    /// As [`Self::new`], but refusing a non-finite `speed` or `s_start`.
    pub fn try_new(
        path: Arc<dyn Path>,
        timing: Timing,
        speed: f64,
        s_start: f64,
    ) -> Result<Self, Error> {
        if !speed.is_finite() {
            return Err(Error::Path(format!(
                "reference speed must be finite (m/s), got {speed}"
            )));
        }
        if !s_start.is_finite() {
            return Err(Error::Path(format!(
                "reference start s_start must be finite (m), got {s_start}"
            )));
        }
        Ok(Self::new(path, timing, speed, s_start))
    }

    /// The path being followed.
    pub fn path(&self) -> &dyn Path {
        self.path.as_ref()
    }

    /// The timing mode.
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// The reference speed `v_r` while moving (m/s).
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// The reference for time `t` (s since start) and the robot's current pose.
    ///
    /// Also updates the robot's tracked projection ([`Self::robot_s`]). Allocation-free;
    /// finite inputs give finite outputs (a non-finite pose keeps the last projection).
    pub fn sample(&mut self, t: f64, robot: Pose2) -> RefPoint {
        self.track(robot);
        // Forward steps only: a repeated or earlier time (a test's central difference) does
        // not integrate the lag or ramp the speed.
        let dt = if t > self.t_last {
            t - self.t_last
        } else {
            0.0
        };
        if t.is_finite() && !(t <= self.t_last) {
            self.t_last = t;
        }
        // Pivots wait for the robot, so only a reference at its projection makes them (the
        // config refuses pivots in time timing).
        if self.timing == Timing::Path && self.speed > 0.0 {
            if let Some(r) = self
                .pivot
                .step(self.path.as_ref(), &mut self.robot_s, robot, dt)
            {
                // The route goes on from rest.
                (self.v_last, self.slowed) = (0.0, false);
                return r;
            }
        }
        let (s, moving) = match self.timing {
            Timing::Time => {
                // Whatever slows the reference (the wheel limits, the path's own cap) delays
                // the schedule.
                if self.v_last.is_finite() && dt.is_finite() {
                    // laġ = speed − v_r over the last period (0 while the cap does not bind).
                    self.lag += (self.speed.abs() - self.v_last) * dt;
                }
                let s = self.s_start + self.speed * t - self.speed.signum() * self.lag;
                // ±∞ from a huge t clamps to the largest finite s; NaN t restarts.
                let s = if s.is_nan() {
                    self.s_start
                } else {
                    s.clamp(-f64::MAX, f64::MAX)
                };
                self.clamp_to_ends(s)
            }
            Timing::Path => self.clamp_to_ends(self.robot_s),
        };
        let p = self.path.at(s);
        let v = if moving {
            self.limited_speed(s, dt)
        } else {
            0.0
        };
        RefPoint {
            pose: Pose2 {
                x: p.x,
                y: p.y,
                theta: p.heading,
            },
            v,
            omega: p.curvature * v,
            s,
            curvature: p.curvature,
        }
    }

    /// `v_r` at `s` under the speed limit, `dt` after the last sample (module doc); records
    /// whether it was slowed.
    fn limited_speed(&mut self, s: f64, dt: f64) -> f64 {
        let nominal = self.speed.abs().min(self.path.speed_cap(s));
        let v = match &self.limit {
            None => nominal,
            Some(l) => {
                let path = self.path.as_ref();
                let rise = l.accel(path, s) * dt;
                nominal
                    .min(l.cap(path, s, nominal, self.speed))
                    .min(self.v_last + rise)
            }
        };
        // NaN (an infinite dt times an infinite step) keeps the nominal speed.
        let v = if v.is_nan() { nominal } else { v };
        self.slowed = v < nominal;
        self.v_last = v;
        self.speed.signum() * v
    }

    /// Arc length of the robot's projection on the path, as of the last [`Self::sample`]
    /// (tracked with the previous projection as hint; not wrapped on closed paths, so it
    /// counts laps). Before the first sample: `s_start`.
    pub fn robot_s(&self) -> f64 {
        self.robot_s
    }

    /// On an open path the reference stops at the end it is heading for; returns `s` and
    /// whether the reference is still moving.
    fn clamp_to_ends(&self, s: f64) -> (f64, bool) {
        if self.path.is_closed() {
            return (s, true);
        }
        let len = self.path.length();
        if self.speed > 0.0 && s >= len {
            (len, false)
        } else if self.speed < 0.0 && s <= 0.0 {
            (0.0, false)
        } else {
            (s, true)
        }
    }

    fn track(&mut self, robot: Pose2) {
        if !(robot.x.is_finite() && robot.y.is_finite()) {
            return;
        }
        let hinted = self
            .path
            .project(robot.x, robot.y, Some(self.robot_s))
            .max(self.pivot.done_s());
        if self.tracked {
            self.robot_s = hinted;
            return;
        }
        // First call: `s_start` is only a guess of where the robot is. Prefer the branch it
        // points at (a self-crossing path is ambiguous), unless the whole path offers a
        // clearly nearer point.
        self.tracked = true;
        let global = self.path.project(robot.x, robot.y, None);
        let dist = |s: f64| {
            let p = self.path.at(s);
            (robot.x - p.x).hypot(robot.y - p.y)
        };
        let s = if dist(global) < dist(hinted) - 1e-9 {
            if self.path.is_closed() {
                // Keep the lap nearest `s_start`.
                let len = self.path.length();
                global + ((self.s_start - global) / len).round() * len
            } else {
                global
            }
        } else {
            hinted
        };
        if s.is_finite() {
            self.robot_s = s;
            if self.timing == Timing::Path && self.speed > 0.0 {
                self.pivot.skip_behind(self.path.as_ref(), s, robot.theta);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::wrap;
    use crate::reference::{cross_track, sine, Circle, Line};
    use std::f64::consts::{FRAC_PI_2, PI};

    /// Time mode on a circle: v_r = speed, ω_r = speed/r, heading the tangent, and the
    /// reference satisfies eq. (3): central differences of x_r, y_r, θ_r over h = 1e-4 s match
    /// v_r·cosθ_r, v_r·sinθ_r, ω_r to h²·v³/(6r²) ≈ 1e-10 plus rounding ≈ 1e-15·7 m/h ≈ 1e-10;
    /// 1e-6 leaves margin yet catches any inconsistency like the paper's θ_r = t (error O(1)).
    #[test]
    fn time_mode_on_circle_is_consistent_with_eq3() {
        let (r, v) = (7.0, 1.3);
        for ccw in [true, false] {
            let c = Circle::new(1.0, -2.0, r, 0.7, ccw).unwrap();
            let sg = if ccw { 1.0 } else { -1.0 };
            let mut g = ReferenceGenerator::new(std::sync::Arc::new(c), Timing::Time, v, 0.0);
            let robot = Pose2::default();
            let h = 1e-4;
            for k in 0..50 {
                let t = 0.37 * k as f64;
                let r0 = g.sample(t, robot);
                assert!((r0.v - v).abs() < 1e-15);
                assert!((r0.omega - sg * v / r).abs() < 1e-15);
                assert!((r0.curvature - sg / r).abs() < 1e-15);
                assert!(
                    (r0.s - v * t).abs() < 1e-12,
                    "s not wrapped: laps are counted"
                );
                // Heading is the tangent: perpendicular to the radius, turning with σ.
                let a = (r0.pose.y + 2.0).atan2(r0.pose.x - 1.0);
                assert!(wrap(r0.pose.theta - a - sg * FRAC_PI_2).abs() < 1e-9);
                let (rm, rp) = (g.sample(t - h, robot), g.sample(t + h, robot));
                let dx = (rp.pose.x - rm.pose.x) / (2.0 * h);
                let dy = (rp.pose.y - rm.pose.y) / (2.0 * h);
                let dth = wrap(rp.pose.theta - rm.pose.theta) / (2.0 * h);
                assert!((dx - v * r0.pose.theta.cos()).abs() < 1e-6, "t={t}");
                assert!((dy - v * r0.pose.theta.sin()).abs() < 1e-6, "t={t}");
                assert!((dth - r0.omega).abs() < 1e-6, "t={t}");
            }
        }
    }

    /// The same finite-difference check on the sine (curvature varies along it).
    #[test]
    fn time_mode_on_sine_is_consistent_with_eq3() {
        let p = sine(1.0, 10.0, 40.0, 0.0, 0.0, 0.4).unwrap();
        let mut g = ReferenceGenerator::new(std::sync::Arc::new(p), Timing::Time, 0.8, 0.0);
        let h = 1e-4;
        for k in 1..60 {
            let t = 0.77 * k as f64;
            let r0 = g.sample(t, Pose2::default());
            let (rm, rp) = (
                g.sample(t - h, Pose2::default()),
                g.sample(t + h, Pose2::default()),
            );
            let dx = (rp.pose.x - rm.pose.x) / (2.0 * h);
            let dy = (rp.pose.y - rm.pose.y) / (2.0 * h);
            let dth = wrap(rp.pose.theta - rm.pose.theta) / (2.0 * h);
            assert!((dx - r0.v * r0.pose.theta.cos()).abs() < 1e-6, "t={t}");
            assert!((dy - r0.v * r0.pose.theta.sin()).abs() < 1e-6, "t={t}");
            assert!(
                (dth - r0.omega).abs() < 1e-6,
                "t={t}: {dth} vs {}",
                r0.omega
            );
        }
    }

    /// An open path's reference stops at the end: s = L, v_r = ω_r = 0.
    #[test]
    fn time_mode_stops_at_the_end() {
        let l = Line::new(0.0, 0.0, 10.0, 0.0).unwrap();
        let mut g = ReferenceGenerator::new(std::sync::Arc::new(l), Timing::Time, 2.0, 1.0);
        let r = g.sample(3.0, Pose2::default());
        assert_eq!((r.s, r.v), (7.0, 2.0));
        let r = g.sample(30.0, Pose2::default());
        assert_eq!((r.s, r.v, r.omega, r.pose.x), (10.0, 0.0, 0.0, 10.0));
        // Backwards: stops at the start.
        let l = Line::new(0.0, 0.0, 10.0, 0.0).unwrap();
        let mut g = ReferenceGenerator::new(std::sync::Arc::new(l), Timing::Time, -1.0, 5.0);
        let r = g.sample(9.0, Pose2::default());
        assert_eq!((r.s, r.v), (0.0, 0.0));
    }

    /// Path mode: the reference is the robot's projection (closed form on a circle: the polar
    /// angle), so the robot-to-reference vector is normal to the path, with length the
    /// cross-track error; v_r = speed and ω_r = κ·speed whatever the time.
    #[test]
    fn path_mode_returns_the_projection() {
        let (r, v) = (5.0, 1.0);
        let c = Circle::new(0.0, 0.0, r, 0.0, true).unwrap();
        let mut g = ReferenceGenerator::new(std::sync::Arc::new(c), Timing::Path, v, 0.0);
        let mut laps_end = 0.0;
        for k in 0..=400 {
            // The robot drives two laps 0.4 m outside the circle, lagging the clock.
            let a = 4.0 * PI * k as f64 / 400.0;
            let robot = Pose2 {
                x: 5.4 * a.cos(),
                y: 5.4 * a.sin(),
                theta: a + FRAC_PI_2,
            };
            let rp = g.sample(1000.0 + k as f64, robot);
            assert!(
                (rp.s - r * a).abs() < 1e-9,
                "k={k}: s={} vs {}",
                rp.s,
                r * a
            );
            assert!((g.robot_s() - rp.s).abs() < 1e-12);
            assert!(
                (rp.pose.x - r * a.cos()).abs() < 1e-9 && (rp.pose.y - r * a.sin()).abs() < 1e-9
            );
            let (sn, cs) = rp.pose.theta.sin_cos();
            let along = (robot.x - rp.pose.x) * cs + (robot.y - rp.pose.y) * sn;
            assert!(
                along.abs() < 1e-9,
                "along-track error is zero by construction"
            );
            assert!((cross_track(g.path(), robot.x, robot.y, rp.s) + 0.4).abs() < 1e-9);
            assert_eq!((rp.v, rp.omega), (v, v / r));
            laps_end = rp.s / g.path().length();
        }
        assert!(
            (laps_end - 2.0).abs() < 1e-9,
            "two laps counted, got {laps_end}"
        );
    }

    /// Path mode on an open path: before the start the reference is on the extension and
    /// moving; past the end it stops at the end.
    #[test]
    fn path_mode_ends() {
        let l = Line::new(0.0, 0.0, 10.0, 0.0).unwrap();
        let mut g = ReferenceGenerator::new(std::sync::Arc::new(l), Timing::Path, 1.5, 0.0);
        let r = g.sample(
            0.0,
            Pose2 {
                x: -2.0,
                y: 0.3,
                theta: 0.0,
            },
        );
        assert_eq!((r.s, r.v, r.pose.x), (-2.0, 1.5, -2.0));
        let r = g.sample(
            0.1,
            Pose2 {
                x: 12.0,
                y: -0.3,
                theta: 0.0,
            },
        );
        assert_eq!((r.s, r.v, r.pose.x), (10.0, 0.0, 10.0));
        assert_eq!(g.robot_s(), 12.0);
    }

    /// The first projection starts from `s_start`: on a tie the hint decides; a clearly nearer
    /// point elsewhere wins, counted on the lap nearest `s_start`.
    #[test]
    fn first_projection_prefers_the_hint_on_ties() {
        // A circle: the centre is equidistant from every point; the hint decides.
        let c = Circle::new(0.0, 0.0, 2.0, 0.0, true).unwrap();
        let mut g = ReferenceGenerator::new(std::sync::Arc::new(c), Timing::Path, 1.0, 3.0);
        let r = g.sample(0.0, Pose2::default());
        assert_eq!(r.s, 3.0);
        // A start far from s_start: the whole path wins, on the lap nearest s_start.
        let c = Circle::new(0.0, 0.0, 2.0, 0.0, true).unwrap();
        let len = 4.0 * PI;
        let mut g = ReferenceGenerator::new(std::sync::Arc::new(c), Timing::Path, 1.0, 3.0 * len);
        let r = g.sample(
            0.0,
            Pose2 {
                x: 0.0,
                y: 2.5,
                theta: 0.0,
            },
        );
        assert!((r.s - (3.0 * len + PI)).abs() < 1e-9, "{}", r.s);
    }

    /// With the wheel limits on a 3 m circle (b = 0.6, 2 m/s, 2 m/s², margin 0.1) a nominal
    /// 1.8 m/s is capped at the closed form 1.8/(1 + 0.3/3) = 1.636 m/s, ω_r = v_r/3, in both
    /// timings, reached from rest at a = 2·0.9/1.1 = 1.636 m/s², v_r = min(a·t, cap): after
    /// 1 s. In time timing the schedule is ṡ = v_r: s(t) = cap·t − cap²/(2a) once at the cap,
    /// up to one period's rectangle rule (the lag grows as (1.8 − v_r)·t). A straight line at
    /// 1.7 m/s, below its cap, ramps at 1.8 m/s² for 0.944 s and then runs at 1.7.
    #[test]
    fn speed_limit_caps_a_circle_at_the_closed_form() {
        use crate::kinematics::Limits;
        let limit = SpeedLimit {
            limits: Limits {
                track_width: 0.6,
                max_wheel_speed: Some(2.0),
                max_wheel_accel: Some(2.0),
                wheel_gain: [1.0, 1.0],
            },
            margin: 0.1,
        };
        let cap = 1.8 / 1.1;
        let circle = || Arc::new(Circle::new(0.0, 0.0, 3.0, 0.0, true).unwrap());
        for timing in [Timing::Time, Timing::Path] {
            let mut g = ReferenceGenerator::new(circle(), timing, 1.8, 0.0).with_speed_limit(limit);
            for k in 0..=1000 {
                let t = 0.01 * k as f64;
                let a = cap * t / 3.0;
                let robot = Pose2 {
                    x: 3.0 * a.cos(),
                    y: 3.0 * a.sin(),
                    theta: a + FRAC_PI_2,
                };
                let r = g.sample(t, robot);
                let a = cap; // 2·0.9/1.1, numerically the cap here
                let v = (a * t).min(cap);
                assert!(
                    (r.v - v).abs() < 1e-9,
                    "{timing:?} t={t}: {} against {v}",
                    r.v
                );
                assert!((r.omega - r.v / 3.0).abs() < 1e-12);
                assert!(g.slowed());
                if timing == Timing::Time && t >= 1.0 {
                    let s = cap * t - cap * cap / (2.0 * a);
                    assert!(
                        (r.s - s).abs() <= cap * 0.01,
                        "t={t}: s={} against {s}",
                        r.s
                    );
                }
            }
        }
        let line = Arc::new(Line::new(0.0, 0.0, 100.0, 0.0).unwrap());
        let mut g = ReferenceGenerator::new(line, Timing::Time, 1.7, 0.5).with_speed_limit(limit);
        for k in 0..500 {
            let t = 0.01 * k as f64;
            let r = g.sample(t, Pose2::default());
            let v = (1.8 * t).min(1.7);
            assert!((r.v - v).abs() < 1e-9, "line t={t}: {} against {v}", r.v);
            assert_eq!(g.slowed(), v < 1.7, "t={t}");
        }
    }

    /// After a tight bend the reference speeds up no faster than the wheels allow: on a
    /// straight, a(0) = 2·0.9 = 1.8 m/s², so per 0.01 s period by at most 0.018 m/s.
    #[test]
    fn speed_limit_ramps_up_at_the_acceleration_limit() {
        use crate::kinematics::Limits;
        let limit = SpeedLimit {
            limits: Limits {
                track_width: 0.6,
                max_wheel_speed: Some(2.0),
                max_wheel_accel: Some(2.0),
                wheel_gain: [1.0, 1.0],
            },
            margin: 0.1,
        };
        // A hairpin (radius ~1 m) then a straight, driven in path timing along the waypoints.
        let p = crate::reference::polyline(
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
        let len = p.length();
        let path: Arc<dyn Path> = Arc::new(p);
        let mut g = ReferenceGenerator::new(Arc::clone(&path), Timing::Path, 1.8, 0.0)
            .with_speed_limit(limit);
        let (mut prev, mut slowest) = (f64::NAN, f64::INFINITY);
        for k in 0..2000 {
            let s = len * k as f64 / 2000.0;
            let q = path.at(s);
            let r = g.sample(
                0.01 * k as f64,
                Pose2 {
                    x: q.x,
                    y: q.y,
                    theta: q.heading,
                },
            );
            if prev.is_finite() {
                assert!(r.v - prev <= 0.018 + 1e-12, "k={k}: {prev} -> {}", r.v);
            }
            let kappa_cap = limit
                .limits
                .max_speed_on_curvature(q.curvature, 0.1)
                .unwrap();
            assert!(
                r.v <= kappa_cap + 1e-12,
                "k={k}: {} above the cap {kappa_cap}",
                r.v
            );
            slowest = slowest.min(r.v);
            prev = r.v;
        }
        assert!(slowest < 1.6, "the hairpin slows the reference: {slowest}");
    }

    /// Finite outputs for any finite input, including extreme times and poses.
    #[test]
    fn finite_for_finite_input() {
        for timing in [Timing::Time, Timing::Path] {
            let paths: Vec<Arc<dyn Path>> = vec![
                Arc::new(Circle::new(0.0, 0.0, 2.0, 0.0, false).unwrap()),
                Arc::new(Line::new(0.0, 0.0, 1.0, 1.0).unwrap()),
                Arc::new(sine(1.0, 5.0, 20.0, 0.0, 0.0, 0.0).unwrap()),
            ];
            for path in paths {
                let mut g = ReferenceGenerator::new(path, timing, 1e3, -1e6);
                for (t, x, y) in [
                    (0.0, 0.0, 0.0),
                    (1e300, 1e300, -1e300),
                    (-1e300, 3.0, 1e-300),
                    (5.0, f64::NAN, 0.0),
                    (f64::MAX, f64::MAX, f64::MAX),
                ] {
                    let r = g.sample(t, Pose2 { x, y, theta: 0.0 });
                    let vals = [
                        r.pose.x,
                        r.pose.y,
                        r.pose.theta,
                        r.v,
                        r.omega,
                        r.s,
                        r.curvature,
                    ];
                    assert!(
                        vals.iter().all(|v| v.is_finite()),
                        "{timing:?} t={t} x={x}: {r:?}"
                    );
                    assert!(g.robot_s().is_finite());
                }
            }
        }
        let l = || Arc::new(Line::new(0.0, 0.0, 1.0, 0.0).unwrap());
        assert!(ReferenceGenerator::try_new(l(), Timing::Time, f64::NAN, 0.0).is_err());
        assert!(ReferenceGenerator::try_new(l(), Timing::Time, 1.0, f64::INFINITY).is_err());
        assert_eq!(
            ReferenceGenerator::new(l(), Timing::Time, f64::NAN, 0.0).speed(),
            0.0
        );
    }
}
