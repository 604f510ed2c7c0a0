//! Turning on the spot at a route's pivots, in path timing.
//!
//! The route's speed cap brakes the robot to a creep before the pivot (`Route::speed_cap`).
//! Once its projection is within [`ARRIVE_M`] of the pivot, the reference holds the pivot's
//! position and turns its heading from the incoming tangent by the pivot's angle `Δ` on the
//! trapezoidal profile of rate `ω` and acceleration `α`, in closed form of the time `τ`
//! since the pivot began (so `|ω̇_r| ≤ α` holds exactly between any two samples):
//!
//! ```text
//! ω_p = min(ω, √(α·|Δ|)),  t_a = ω_p/α,  T = 2·t_a + (|Δ| − ω_p²/α)/ω_p
//! φ(τ) = ½ατ²                      τ ≤ t_a
//!        ½α·t_a² + ω_p·(τ − t_a)   t_a < τ ≤ T − t_a
//!        |Δ| − ½α·(T − τ)²         T − t_a < τ ≤ T,   |Δ| after
//! θ_r = θ_in + sign(Δ)·φ(τ),   ω_r = sign(Δ)·φ̇(τ),   v_r = 0
//! ```
//!
//! and lets the route go on, from the pivot at rest, once `φ = |Δ|` and the robot's heading
//! is within [`DONE_RAD`] of the pivot's. A robot that arrives past the pivot is brought back
//! to it by the controller's position hold ([`crate::controller::pivot`]).

use super::Path;
use super::Pivot;
use crate::angle::wrap;
use crate::geometry::{Pose2, RefPoint};

/// How close (m of arc length) the robot's projection must come to a pivot to start it.
pub const ARRIVE_M: f64 = 0.01;
/// How far past a pivot (m of arc length) a robot has surely driven on after it: more than
/// its projection can be past the pivot while the robot stands on it (a body's width).
pub const DRIVEN_ON_M: f64 = 0.5;
/// How close (rad) to a pivot's heading a robot at the pivot has turned it, for a reference
/// that starts there: beyond what the path law's heading error reaches on a pass.
pub const TURNED_RAD: f64 = 0.1;

/// How close (rad) the robot's heading must come to the pivot's to end it: 0.57°, 1 cm of
/// cross-track after 1 m of pass before the controller corrects it.
pub const DONE_RAD: f64 = 0.01;

/// The pivot being turned, if any, and the last one completed.
#[derive(Debug, Clone, Copy)]
pub struct PivotTracker {
    /// The pivot and the time `τ` since it began (s).
    active: Option<(Pivot, f64)>,
    /// Arc length of the last pivot completed (−∞ before the first).
    done_s: f64,
}

impl Default for PivotTracker {
    fn default() -> Self {
        PivotTracker {
            active: None,
            done_s: f64::NEG_INFINITY,
        }
    }
}

impl PivotTracker {
    /// Whether a pivot is being turned.
    pub fn active(&self) -> bool {
        self.active.is_some()
    }

    /// Arc length of the last pivot completed (−∞ before the first): the robot's projection
    /// never goes back before it, where the robot on the pivot's spot would project as well.
    pub fn done_s(&self) -> f64 {
        self.done_s
    }

    /// Counts the pivots the robot at `robot_s` heading `theta` has made as done: a reference
    /// that starts, or restarts, with the robot along the route must not send it back to
    /// them. A pivot is made once the robot has driven on [`DRIVEN_ON_M`] past it, or has
    /// arrived and turned to within [`TURNED_RAD`] of its heading; a robot stopped at a pivot
    /// it has not finished turning (its projection may already lie past it) turns it.
    pub fn skip_behind(&mut self, path: &dyn Path, robot_s: f64, theta: f64) {
        while let Some(p) = path.next_pivot(self.done_s) {
            let driven_on = robot_s > p.s + DRIVEN_ON_M;
            let turned = robot_s >= p.s - ARRIVE_M && wrap(p.heading - theta).abs() < TURNED_RAD;
            if !(driven_on || turned) {
                break;
            }
            self.done_s = p.s;
        }
    }

    /// The reference while pivoting at `dt` (s) since the last call, for the robot at `robot`
    /// whose projection is `robot_s` (held at the pivot while it turns); None when the route
    /// is followed as usual. Allocation-free.
    pub fn step(
        &mut self,
        path: &dyn Path,
        robot_s: &mut f64,
        robot: Pose2,
        dt: f64,
    ) -> Option<RefPoint> {
        if self.active.is_none() {
            let p = path.next_pivot(self.done_s)?;
            if !(*robot_s >= p.s - ARRIVE_M) {
                return None;
            }
            // The first sample of the pivot is at τ = 0.
            self.active = Some((p, f64::NAN));
        }
        let (p, tau) = self.active?;
        let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
        let tau = if tau.is_nan() { 0.0 } else { tau + dt };
        let (phi, rate, end) = profile(p.angle.abs(), p.rate, p.accel, tau);
        *robot_s = p.s;
        if tau >= end && wrap(p.heading - robot.theta).abs() < DONE_RAD {
            self.active = None;
            self.done_s = p.s;
            return None;
        }
        self.active = Some((p, tau));
        let at = path.at(p.s);
        let sign = p.angle.signum();
        Some(RefPoint {
            pose: Pose2 {
                x: at.x,
                y: at.y,
                // From the heading the route arrives with, `heading − angle`.
                theta: wrap(p.heading - p.angle + sign * phi),
            },
            v: 0.0,
            omega: sign * rate,
            s: p.s,
            curvature: 0.0,
        })
    }
}

/// `φ(τ)`, `φ̇(τ)` and `T` of the module doc's profile for an angle `full` (rad, ≥ 0); without
/// an acceleration limit (wheels without one), at the rate from the start.
fn profile(full: f64, rate: f64, accel: f64, tau: f64) -> (f64, f64, f64) {
    if accel == f64::INFINITY && rate > 0.0 && rate.is_finite() {
        let end = full / rate;
        return if tau < end {
            (rate * tau.max(0.0), rate, end)
        } else {
            (full, 0.0, end)
        };
    }
    let peak = rate.min((accel * full).sqrt());
    if !(peak > 0.0 && peak.is_finite()) {
        return (full, 0.0, 0.0);
    }
    let t_a = peak / accel;
    let end = 2.0 * t_a + (full - peak * peak / accel) / peak;
    let tau = tau.clamp(0.0, end);
    if tau <= t_a {
        (0.5 * accel * tau * tau, accel * tau, end)
    } else if tau <= end - t_a {
        (0.5 * accel * t_a * t_a + peak * (tau - t_a), peak, end)
    } else {
        let left = end - tau;
        (full - 0.5 * accel * left * left, accel * left, end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::pivot::command;
    use crate::reference::{ReferenceGenerator, Timing};
    use crate::route::piece::Turtle;
    use crate::route::{Route, SegmentKind};
    use std::f64::consts::FRAC_PI_2;
    use std::sync::Arc;

    const RATE: f64 = 1.0;
    const ACCEL: f64 = 3.0;
    const DT: f64 = 0.01;

    /// 5 m east, a quarter turn left on the spot at (5, 0), 5 m north; braking and pivoting
    /// at `accel` (m/s², rad/s²; ∞: wheels without an acceleration limit).
    fn route(accel: f64) -> Arc<Route> {
        let mut t = Turtle::new(0.0, 0.0, 0.0);
        t.line(5.0).pivot(FRAC_PI_2).line(5.0);
        let route = Route::new(vec![(SegmentKind::Pass, 0, t.pieces)])
            .unwrap()
            .with_turn_speed(0.3, 0.6 * accel)
            .with_pivot_rate(RATE, accel);
        Arc::new(route)
    }

    /// A unicycle (eq. 2) driven at the reference's own `(v_r, ω_r)` on the path and by the
    /// pivot command at the pivot, from `from`; `frozen` never turns it.
    fn drive_from(from: Pose2, accel: f64, frozen: bool) -> Vec<(RefPoint, Pose2, bool, f64)> {
        let mut g = ReferenceGenerator::new(route(accel), Timing::Path, 1.0, 0.0);
        let mut p = from;
        let mut out = Vec::new();
        for k in 0..3000 {
            let r = g.sample(k as f64 * DT, p);
            let u = if g.pivoting() {
                command(p, &r)
            } else {
                crate::geometry::Twist {
                    v: r.v,
                    omega: r.omega,
                }
            };
            out.push((r, p, g.pivoting(), g.robot_s()));
            if !frozen || !g.pivoting() {
                p.x += u.v * p.theta.cos() * DT;
                p.y += u.v * p.theta.sin() * DT;
                p.theta += u.omega * DT;
            }
        }
        out
    }

    fn drive(frozen: bool) -> Vec<(RefPoint, Pose2, bool, f64)> {
        drive_from(Pose2::default(), ACCEL, frozen)
    }

    /// The reference stops the robot at the pivot, holds the pivot's position while its
    /// heading turns by exactly the pivot's angle within the rate and acceleration, waits for
    /// the robot's heading, and then goes on from the pivot (never back before it) to the
    /// route's end.
    #[test]
    fn a_pivot_stops_turns_within_its_limits_and_goes_on() {
        let run = drive(false);
        let first = run.iter().position(|x| x.2).expect("the pivot starts");
        let last = run.iter().rposition(|x| x.2).unwrap();
        // On arrival: the robot (on the line y = 0, its projection its x) within ARRIVE_M of
        // the pivot when it starts, and short of that a period before.
        let (x0, x1) = (run[first - 1].1.x, run[first].1.x);
        assert!(
            x1 >= 5.0 - ARRIVE_M - 1e-9 && x0 < 5.0 - ARRIVE_M,
            "{x0} {x1}"
        );
        let mut prev: Option<&RefPoint> = None;
        for (r, _, pivoting, _) in &run[first..=last] {
            assert!(pivoting, "one pivot, without a break");
            assert_eq!((r.v, r.s, r.pose.x, r.pose.y), (0.0, 5.0, 5.0, 0.0));
            assert!(r.omega >= 0.0 && r.omega <= RATE + 1e-12, "{}", r.omega);
            if let Some(q) = prev {
                assert!((r.omega - q.omega).abs() <= ACCEL * DT + 1e-12);
                assert!(r.pose.theta >= q.pose.theta, "the heading turns one way");
            }
            prev = Some(r);
        }
        // By the angle: the last sample before T is at most one period short of it, where
        // φ̇ ≤ α·dt.
        let short = FRAC_PI_2 - run[last].0.pose.theta;
        assert!(
            (0.0..=0.5 * ACCEL * DT * DT + 1e-12).contains(&short),
            "{short}"
        );
        let (r, p, _, _) = &run[last + 1];
        assert!(wrap(p.theta - FRAC_PI_2).abs() < DONE_RAD, "{}", p.theta);
        assert!(
            (r.pose.theta - FRAC_PI_2).abs() < 1e-12,
            "the route after the pivot"
        );
        assert!(run[last + 1..].iter().all(|x| x.3 >= 5.0 && !x.2));
        let (end, p, _, _) = run.last().unwrap();
        assert_eq!(end.s, 10.0, "the route's end");
        // Driven open loop after the pivot: off by at most the heading it ended with, under
        // DONE_RAD, times the 5 m.
        assert!((p.x - 5.0).hypot(p.y - 5.0) < 5.0 * DONE_RAD, "{p:?}");
        // The turn itself in the profile's closed form, T = |Δ|/ω + ω/α = 1.904 s, plus the
        // feedback's wait, under a second more.
        let turned = (last - first) as f64 * DT;
        assert!((1.9..2.9).contains(&turned), "{turned} s");
    }

    /// Wheels without an acceleration limit: the pivot turns at its rate from the start, every
    /// reference finite, and the route goes on to its end.
    #[test]
    fn without_an_acceleration_limit_a_pivot_turns_at_its_rate() {
        let run = drive_from(Pose2::default(), f64::INFINITY, false);
        assert!(run
            .iter()
            .all(|(r, ..)| r.pose.theta.is_finite() && r.omega.is_finite()));
        let pivoting: Vec<f64> = run.iter().filter(|x| x.2).map(|x| x.0.omega).collect();
        assert!(
            !pivoting.is_empty() && pivoting[0] == RATE,
            "{:?}",
            &pivoting[..1]
        );
        assert_eq!(run.last().unwrap().0.s, 10.0);
    }

    /// A reference that starts (or restarts) with the robot past the pivot, on the second
    /// line: the pivot behind it is done, and the reference goes on from the robot; so it is
    /// for a robot on the pivot that has turned it. A robot stopped on the pivot before
    /// turning, 1.5 cm to its left and 1 cm short (so that it projects onto the line after
    /// the pivot, 1.5 cm past it), turns it first.
    #[test]
    fn a_reference_starting_past_a_pivot_goes_back_to_it_only_if_not_turned() {
        let past = Pose2 {
            x: 5.0,
            y: 2.0,
            theta: FRAC_PI_2,
        };
        let run = drive_from(past, ACCEL, false);
        assert!(
            run.iter().all(|x| !x.2 && x.3 >= 7.0 - 1e-9),
            "never back before s = 7"
        );
        assert_eq!(run.last().unwrap().0.s, 10.0);
        let turned = Pose2 {
            x: 5.0,
            y: 0.0,
            theta: FRAC_PI_2 - 0.05,
        };
        assert!(drive_from(turned, ACCEL, false).iter().all(|x| !x.2));
        let stopped = Pose2 {
            x: 4.99,
            y: 0.015,
            theta: 0.0,
        };
        let run = drive_from(stopped, ACCEL, false);
        assert!(run[0].2, "turns the pivot first");
        let end = run.iter().position(|x| !x.2).unwrap();
        assert!(wrap(run[end].1.theta - FRAC_PI_2).abs() < DONE_RAD);
    }

    /// A robot that does not turn (a stalled wheel) keeps the reference waiting at the pivot:
    /// it never goes on without the robot.
    #[test]
    fn a_robot_that_does_not_turn_is_waited_for() {
        let run = drive(true);
        let first = run.iter().position(|x| x.2).expect("the pivot starts");
        assert!(run[first..].iter().all(|x| x.2 && x.0.s == 5.0));
    }
}
