//! Pose estimators that run at the control rate.
//!
//! `gps_odometry` is a complementary filter: wheel odometry (eq. 2 with the configured track
//! width and wheel radius, so slip and calibration errors show up as drift) predicts the pose
//! every encoder sample; each GPS fix corrects it, compared with the estimate *at the fix's
//! epoch* (a ring buffer of past poses covers the receiver latency), so a 50 ms old fix does not
//! pull the robot back 50 ms. Heading is corrected from the direction of travel between fixes.
//! The EKF ([`super::ekf`]) weighs each fix by its uncertainty instead; this one is
//! deterministic and allocation-free after construction.

use crate::angle::wrap;
use crate::geometry::Pose2;

/// Capacity of the pose history: covers latencies up to `HISTORY · period`.
const HISTORY: usize = 512;

/// A timestamped pose in the history ring buffer.
#[derive(Debug, Clone, Copy, Default)]
struct Stamped {
    t: f64,
    pose: Pose2,
}

/// Wheel odometry corrected by GPS fixes.
#[derive(Debug, Clone)]
pub struct GpsOdometry {
    pose: Pose2,
    v: f64,
    omega: f64,
    track_width: f64,
    position_gain: f64,
    heading_gain: f64,
    history: Box<[Stamped; HISTORY]>,
    head: usize,
    len: usize,
    last_fix: Option<(f64, f64, f64)>,
    /// Number of fixes used.
    pub fixes_used: u64,
}

impl GpsOdometry {
    /// Starts at `start` (the configured start pose; a real robot starts from its first fix).
    pub fn new(start: Pose2, track_width: f64, position_gain: f64, heading_gain: f64) -> Self {
        GpsOdometry {
            pose: start,
            v: 0.0,
            omega: 0.0,
            track_width,
            position_gain,
            heading_gain,
            history: Box::new([Stamped::default(); HISTORY]),
            head: 0,
            len: 0,
            last_fix: None,
            fixes_used: 0,
        }
    }

    /// The current estimate.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The current body speed and yaw rate from odometry.
    pub fn twist(&self) -> (f64, f64) {
        (self.v, self.omega)
    }

    /// Dead-reckons over `dt` with wheel surface speeds from the encoders, then records the pose
    /// for time `t` (the end of the interval).
    pub fn predict(&mut self, t: f64, v_left: f64, v_right: f64, dt: f64) {
        let v = 0.5 * (v_left + v_right);
        let w = (v_right - v_left) / self.track_width;
        let th = self.pose.theta;
        // Exact arc for constant (v, ω) over dt, straight-line limit for small ω·dt.
        let (dx, dy) = if (w * dt).abs() > 1e-9 {
            (
                v / w * ((th + w * dt).sin() - th.sin()),
                -v / w * ((th + w * dt).cos() - th.cos()),
            )
        } else {
            (v * dt * th.cos(), v * dt * th.sin())
        };
        self.pose.x += dx;
        self.pose.y += dy;
        self.pose.theta = wrap(th + w * dt);
        self.v = v;
        self.omega = w;
        self.record(t);
    }

    fn record(&mut self, t: f64) {
        self.history[self.head] = Stamped { t, pose: self.pose };
        self.head = (self.head + 1) % HISTORY;
        self.len = (self.len + 1).min(HISTORY);
    }

    /// The recorded pose closest in time to `t` (or the current one without history).
    fn pose_at(&self, t: f64) -> Pose2 {
        let mut best = self.pose;
        let mut best_dt = f64::INFINITY;
        for i in 0..self.len {
            let e = self.history[(self.head + HISTORY - 1 - i) % HISTORY];
            let d = (e.t - t).abs();
            if d < best_dt {
                best_dt = d;
                best = e.pose;
            }
            if e.t < t {
                break;
            }
        }
        best
    }

    /// Corrects the heading toward a measured true heading (a dual-antenna receiver's HDT) at
    /// time `t`, by `heading_gain` of the innovation, as [`GpsOdometry::correct`] does with
    /// the course between fixes.
    pub fn correct_heading(&mut self, t: f64, heading: f64) {
        let then = self.pose_at(t);
        let d = self.heading_gain * wrap(heading - then.theta);
        self.pose.theta = wrap(self.pose.theta + d);
        for i in 0..self.len {
            let e = &mut self.history[i];
            e.pose.theta = wrap(e.pose.theta + d);
        }
    }

    /// Corrects with a fix `(east, north)` measured at time `t_fix`.
    pub fn correct(&mut self, t_fix: f64, east: f64, north: f64) {
        let then = self.pose_at(t_fix);
        let dx = self.position_gain * (east - then.x);
        let dy = self.position_gain * (north - then.y);
        if let Some((t0, e0, n0)) = self.last_fix {
            let before = self.pose_at(t0);
            let (ge, gn) = (east - e0, north - n0);
            let (oe, on) = (then.x - before.x, then.y - before.y);
            // Only when the robot moved well beyond the fix noise (0.1 m ≫ RTK's 2 cm).
            if (ge * ge + gn * gn) > 0.01 && (oe * oe + on * on) > 0.01 {
                let dth = wrap(gn.atan2(ge) - on.atan2(oe));
                self.pose.theta = wrap(self.pose.theta + self.heading_gain * dth);
            }
        }
        self.pose.x += dx;
        self.pose.y += dy;
        for i in 0..self.len {
            let e = &mut self.history[i];
            e.pose.x += dx;
            e.pose.y += dy;
        }
        self.last_fix = Some((t_fix, east, north));
        self.fixes_used += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odometry_integrates_a_circle_exactly() {
        // Wheels 0.9 / 1.1 m/s, b = 0.5: v = 1, ω = 0.4 → radius 2.5; after π/0.4 s half a
        // circle: from (0,0) heading 0 to (0, 5) heading π.
        let mut est = GpsOdometry::new(Pose2::default(), 0.5, 0.5, 0.2);
        let dt = 0.01;
        let steps = (std::f64::consts::PI / 0.4 / dt).round() as usize;
        for k in 0..steps {
            est.predict((k + 1) as f64 * dt, 0.9, 1.1, dt);
        }
        let t = steps as f64 * dt;
        let p = est.pose();
        assert!((p.x - 2.5 * (0.4 * t).sin()).abs() < 1e-9);
        assert!((p.y - 2.5 * (1.0 - (0.4 * t).cos())).abs() < 1e-9);
    }

    #[test]
    fn fix_is_compared_at_its_epoch() {
        // Driving east at 1 m/s; a fix taken at t = 1.0 (true x = 1.0) that arrives at t = 1.5
        // agrees with the estimate at t = 1.0, so it must not move the estimate.
        let mut est = GpsOdometry::new(Pose2::default(), 0.5, 1.0, 0.0);
        for k in 0..150 {
            est.predict((k + 1) as f64 * 0.01, 1.0, 1.0, 0.01);
        }
        est.correct(1.0, 1.0, 0.0);
        assert!((est.pose().x - 1.5).abs() < 1e-9, "{:?}", est.pose());
        // A fix 0.2 m north of the estimate at its epoch moves it by gain · 0.2.
        let mut est2 = GpsOdometry::new(Pose2::default(), 0.5, 0.5, 0.0);
        for k in 0..150 {
            est2.predict((k + 1) as f64 * 0.01, 1.0, 1.0, 0.01);
        }
        est2.correct(1.0, 1.0, 0.2);
        assert!((est2.pose().y - 0.1).abs() < 1e-9);
    }
}
