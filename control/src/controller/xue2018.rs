//! The sliding-mode law of Xue, Dong & Yan (IFAC 2018), exactly as printed.
//!
//! ```text
//! s = θ_e                                                   (8)
//! ṡ = −k1·sgn(s) − k2·s                                     (9)
//! v = y_e·ω + v_r·cosθ_e + k3·x_e + k3·y_e²·x_e             (10)
//! ω = ω_r + k1·sgn(s) + k2·s
//! ```
//!
//! With the error dynamics (7) and `V = ½x_e² + ½θ_e²` (11), the paper obtains
//! `V̇ = −k3·x_e² − k3·y_e²·x_e² − k1·|s| − k2·s²`. `V` omits `y_e`: on the surface
//! `ẏ_e = −ω·x_e`, so once `x_e` has decayed the lateral error stops changing instead of going
//! to zero (docs/paper.md, defect 1). Kept literal so the paper's results and that defect can be
//! reproduced; [`Switching::Saturation`] replaces `sgn` by a boundary layer when asked.

use super::{ControlInput, Controller, Switching};
use crate::geometry::Twist;

/// Gains of eq. (10); the paper uses k1 = 50, k2 = 1, k3 = 50.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Xue2018 {
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub switching: Switching,
}

impl Xue2018 {
    /// Eq. (10) for one error state; public so the Lyapunov derivative can be checked.
    #[inline]
    pub fn law(&self, x_e: f64, y_e: f64, theta_e: f64, v_r: f64, omega_r: f64) -> Twist {
        let s = theta_e;
        let omega = omega_r + self.k1 * self.switching.eval(s) + self.k2 * s;
        let v = y_e * omega + v_r * theta_e.cos() + self.k3 * x_e + self.k3 * y_e * y_e * x_e;
        Twist { v, omega }
    }
}

impl Controller for Xue2018 {
    #[inline]
    fn step(&mut self, input: &ControlInput<'_>) -> Twist {
        let e = input.error;
        self.law(
            e.x_e,
            e.y_e,
            e.theta_e,
            input.reference.v,
            input.reference.omega,
        )
    }

    /// The default, curvature: although `k3·x_e` is an along-track term, the printed law's
    /// `k1·sgn(s)` asks ±50 rad/s whenever `s ≠ 0`, so it saturates all the time, and keeping
    /// its ω would leave no speed: on `field-circle-7m` the robot then turns on the spot and
    /// never gets going (0 m along the path, 14 m from the reference), where with the
    /// curvature kept it drives the circle 0.4 m off, as the paper's law does.
    fn limit_priority(&self) -> crate::kinematics::Priority {
        crate::kinematics::Priority::Curvature
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::run_on_x_axis;
    use super::*;
    use crate::geometry::Pose2;
    use proptest::prelude::*;

    proptest! {
        /// The paper's stability claim: along the error dynamics (7) under law (10),
        /// V̇ = x_e·ẋ_e + θ_e·θ̇_e equals −k3 x_e² − k3 y_e² x_e² − k1|s| − k2 s².
        #[test]
        fn lyapunov_derivative_is_as_printed(
            x_e in -5.0..5.0f64, y_e in -5.0..5.0f64, th in -3.1..3.1f64,
            v_r in -3.0..3.0f64, w_r in -2.0..2.0f64,
            k1 in 0.01..60.0f64, k2 in 0.01..5.0f64, k3 in 0.01..60.0f64,
        ) {
            let c = Xue2018 { k1, k2, k3, switching: Switching::Sign };
            let Twist { v, omega } = c.law(x_e, y_e, th, v_r, w_r);
            // Error dynamics (7).
            let xe_dot = omega * y_e - v + v_r * th.cos();
            let th_dot = w_r - omega;
            let vdot = x_e * xe_dot + th * th_dot;
            let printed = -k3 * x_e * x_e - k3 * y_e * y_e * x_e * x_e - k1 * th.abs() - k2 * th * th;
            let scale = 1.0 + printed.abs() + (x_e * v).abs() + (th * omega).abs();
            prop_assert!((vdot - printed).abs() <= 1e-9 * scale, "V̇ {vdot} vs {printed}");
            prop_assert!(vdot <= 1e-9 * scale);
        }
    }

    #[test]
    fn lateral_offset_is_never_removed() {
        // Defect 1: a robot 0.3 m beside a straight reference, aligned and level with it
        // (x_e = θ_e = 0), gets v = v_r, ω = 0 and drives parallel for ever.
        let mut c = Xue2018 {
            k1: 50.0,
            k2: 1.0,
            k3: 50.0,
            switching: Switching::Saturation { phi: 0.05 },
        };
        let e = run_on_x_axis(
            &mut c,
            Pose2 {
                x: 0.0,
                y: 0.3,
                theta: 0.0,
            },
            1.0,
            0.001,
            20_000,
        );
        assert!((e.y_e + 0.3).abs() < 1e-9, "y_e {}", e.y_e);
    }
}
