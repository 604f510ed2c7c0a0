//! Pure pursuit (Coulter 1992): steer on the circle through the robot and a goal point a
//! look-ahead distance ahead on the path.
//!
//! ```text
//! L_d = max(L_min, t_la·|v|)            look-ahead scaled with speed
//! goal = path(s_robot + L_d)            (arc-length look-ahead along the path)
//! y_L  = lateral offset of the goal in the robot frame, L = |goal − robot|
//! κ = 2·y_L / L²,   ω = κ·v,   v = v_r
//! ```
//!
//! A geometric path follower: it ignores where the reference robot is along the path and
//! drives at the reference speed.

use super::{ControlInput, Controller};
use crate::geometry::Twist;

/// Pure-pursuit parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PurePursuit {
    /// Minimum look-ahead distance (m).
    pub lookahead_min_m: f64,
    /// Look-ahead time (s): `L_d = max(L_min, t_la·|v|)`.
    pub lookahead_time_s: f64,
}

impl Controller for PurePursuit {
    #[inline]
    fn step(&mut self, input: &ControlInput<'_>) -> Twist {
        let v = input.reference.v;
        let ld = self.lookahead_min_m.max(self.lookahead_time_s * v.abs());
        // Reversing: look behind.
        let goal = input
            .path
            .at(input.path_s + ld.copysign(if v < 0.0 { -1.0 } else { 1.0 }));
        let (sn, cs) = input.pose.theta.sin_cos();
        let dx = goal.x - input.pose.x;
        let dy = goal.y - input.pose.y;
        let y_l = -sn * dx + cs * dy;
        let l2 = (dx * dx + dy * dy).max(1e-6);
        let kappa = 2.0 * y_l / l2;
        Twist {
            v,
            omega: kappa * v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::run_on_x_axis;
    use super::*;
    use crate::geometry::Pose2;

    #[test]
    fn curvature_through_goal_point() {
        // Robot at origin heading east, goal 1 m ahead on the x axis path, robot 0.5 m to the
        // right of it: y_L = 0.5... here the robot sits at y = −0.5 so goal = (s+Ld, 0),
        // dx = 1, dy = 0.5, L² = 1.25, κ = 2·0.5/1.25 = 0.8.
        let path = super::super::testutil::XAxis;
        let mut pp = PurePursuit {
            lookahead_min_m: 1.0,
            lookahead_time_s: 0.0,
        };
        let pose = Pose2 {
            x: 0.0,
            y: -0.5,
            theta: 0.0,
        };
        let input = ControlInput {
            pose,
            reference: crate::geometry::RefPoint {
                v: 2.0,
                ..Default::default()
            },
            error: Default::default(),
            path: &path,
            path_s: 0.0,
            cross_track: -0.5,
            dt: 0.01,
            track_width: 0.5,
            slip: Default::default(),
        };
        let t = pp.step(&input);
        assert!((t.v - 2.0).abs() < 1e-12);
        assert!((t.omega - 0.8 * 2.0).abs() < 1e-12);
    }

    #[test]
    fn converges_to_a_straight_row() {
        let mut pp = PurePursuit {
            lookahead_min_m: 1.0,
            lookahead_time_s: 1.0,
        };
        let e = run_on_x_axis(
            &mut pp,
            Pose2 {
                x: 0.0,
                y: 0.3,
                theta: 0.0,
            },
            1.0,
            0.01,
            3_000,
        );
        assert!(e.y_e.abs() < 1e-3, "y_e {}", e.y_e);
    }
}
