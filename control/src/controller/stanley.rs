//! The Stanley law (Thrun et al. 2006), adapted to a differential drive.
//!
//! ```text
//! δ = ψ_e + atan(k·e / (k_s + |v|))     ψ_e = wrap(θ_path − θ), e = −cross_track
//! ω = κ_path·v + k_yaw·δ,   v = v_r
//! ```
//!
//! A car turns δ into steering; a differential drive has none, so the desired heading change δ
//! becomes a yaw rate through `k_yaw` (1/s), on top of the path's own curvature feed-forward.
//! `e` is the distance to the path counted positive when the path is to the robot's left.

use super::{ControlInput, Controller};
use crate::angle::wrap;
use crate::geometry::Twist;

/// Stanley gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stanley {
    /// Cross-track gain (1/s).
    pub k: f64,
    /// Softening speed (m/s), keeps the law finite at low speed.
    pub k_soft: f64,
    /// Heading-to-yaw-rate gain (1/s).
    pub k_yaw: f64,
}

impl Controller for Stanley {
    #[inline]
    fn step(&mut self, input: &ControlInput<'_>) -> Twist {
        let v = input.reference.v;
        let p = input.path.at(input.path_s);
        let psi_e = wrap(p.heading - input.pose.theta);
        let e = -input.cross_track;
        let delta = psi_e + (self.k * e / (self.k_soft + v.abs())).atan();
        Twist {
            v,
            omega: p.curvature * v + self.k_yaw * delta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::run_on_x_axis;
    use super::*;
    use crate::geometry::Pose2;

    #[test]
    fn converges_to_a_straight_row() {
        let mut st = Stanley {
            k: 1.0,
            k_soft: 0.5,
            k_yaw: 2.0,
        };
        let e = run_on_x_axis(
            &mut st,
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
