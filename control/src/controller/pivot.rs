//! The command that turns the robot on the spot at a route's pivot (a reference at
//! [`crate::msg::segment::PIVOT`]), whatever the path law: the reference's yaw rate with
//! heading feedback, and a position hold along the heading,
//!
//! ```text
//! ω = ω_r + K_θ·wrap(θ_r − θ),   v = K_p·((x_r − x)·cosθ + (y_r − y)·sinθ)
//! ```
//!
//! With `θ̇ = ω` the heading error obeys `θ̇_e = ω_r − ω = −K_θ·θ_e`, and the error along the
//! heading `ẋ_e = −v = −K_p·x_e` (while the heading turns, the along direction sweeps the
//! plane, so any offset from the pivot is taken out). A path law is the wrong tool here: at
//! `v_r = 0` its lateral terms vanish, and its curvature has no meaning.

use crate::angle::wrap;
use crate::geometry::{Pose2, RefPoint, Twist};

/// Heading gain (1/s): a 0.25 s time constant, slower than a 0.1 s motor lag by 2.5 times.
pub const K_THETA: f64 = 4.0;
/// Position gain (1/s).
pub const K_P: f64 = 2.0;

/// The pivot command for the robot at `pose` against the reference `r` (module doc).
/// Allocation-free.
pub fn command(pose: Pose2, r: &RefPoint) -> Twist {
    let (sn, cs) = pose.theta.sin_cos();
    Twist {
        v: K_P * ((r.pose.x - pose.x) * cs + (r.pose.y - pose.y) * sn),
        omega: r.omega + K_THETA * wrap(r.pose.theta - pose.theta),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `steps` of eq. (2) integrated by Euler at 0.1 ms from `p` under the pivot command.
    fn drive(mut p: Pose2, r: &RefPoint, steps: usize) -> Pose2 {
        let dt = 1e-4;
        for _ in 0..steps {
            let u = command(p, r);
            p.x += u.v * p.theta.cos() * dt;
            p.y += u.v * p.theta.sin() * dt;
            p.theta += u.omega * dt;
        }
        p
    }

    fn pivot_at(theta: f64) -> RefPoint {
        RefPoint {
            pose: Pose2 {
                x: 3.0,
                y: -1.0,
                theta,
            },
            ..Default::default()
        }
    }

    /// On the pivot and 0.3 rad off its heading: v stays 0, and after 2 s the heading error
    /// is 0.3·e^(−2·K_θ) (Euler at 0.1 ms is within 0.2 % of it).
    #[test]
    fn the_heading_error_decays_at_k_theta_on_the_spot() {
        let r = pivot_at(1.2);
        let p = drive(
            Pose2 {
                x: 3.0,
                y: -1.0,
                theta: 0.9,
            },
            &r,
            20_000,
        );
        assert_eq!((p.x, p.y), (3.0, -1.0));
        let th = wrap(r.pose.theta - p.theta);
        let want = 0.3 * (-2.0 * K_THETA).exp();
        assert!((th - want).abs() < 2e-3 * want, "{th} vs {want}");
    }

    /// At the pivot's heading, 2 cm before it along the heading and 1 cm to the side: after
    /// 2 s the along error is 2 cm·e^(−2·K_p) and the side error still 1 cm (a differential
    /// drive cannot move sideways; the heading's sweep in a pivot turns it into along error).
    #[test]
    fn the_along_error_decays_at_k_p_and_the_side_error_stays() {
        let r = pivot_at(0.0);
        let p = drive(
            Pose2 {
                x: 2.98,
                y: -0.99,
                theta: 0.0,
            },
            &r,
            20_000,
        );
        let want = 0.02 * (-2.0 * K_P).exp();
        assert!(((3.0 - p.x) - want).abs() < 2e-3 * want, "{}", 3.0 - p.x);
        assert!((p.y + 0.99).abs() < 1e-12 && p.theta == 0.0);
    }
}
