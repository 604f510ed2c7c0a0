//! The tracking law of Kanayama, Kimura, Miyazaki & Noguchi (ICRA 1990):
//!
//! ```text
//! v = v_r·cosθ_e + Kx·x_e
//! ω = ω_r + v_r·(Ky·y_e + Kθ·sinθ_e)
//! ```
//!
//! Locally exponentially stable for `v_r > 0` with `Kx, Ky, Kθ > 0`; critically damped
//! lateral response for `Kθ = 2·√Ky`. Its Lyapunov function `V = ½(x_e² + y_e²) + (1 − cosθ_e)/Ky`
//! contains `y_e`, which is why it removes the lateral offset the paper's law keeps.

use super::{ControlInput, Controller};
use crate::geometry::Twist;

/// Kanayama gains: `Kx` (1/s), `Ky` (1/m²), `Kθ` (1/m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kanayama {
    pub kx: f64,
    pub ky: f64,
    pub ktheta: f64,
}

impl Controller for Kanayama {
    #[inline]
    fn step(&mut self, input: &ControlInput<'_>) -> Twist {
        let e = input.error;
        let v_r = input.reference.v;
        Twist {
            v: v_r * e.theta_e.cos() + self.kx * e.x_e,
            omega: input.reference.omega + v_r * (self.ky * e.y_e + self.ktheta * e.theta_e.sin()),
        }
    }

    /// `Kx·x_e` is an along-track term: the limits keep ω and cut `v` (the law itself is
    /// unchanged; see [`crate::kinematics::Limits::apply_keeping_yaw_rate`]).
    fn limit_priority(&self) -> crate::kinematics::Priority {
        crate::kinematics::Priority::YawRate
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::run_on_x_axis;
    use super::*;
    use crate::geometry::Pose2;

    #[test]
    fn removes_a_lateral_offset() {
        // Linearised lateral dynamics ÿ + Kθ·v·ẏ + Ky·v²·y = 0 with v = 1, Ky = 4, Kθ = 4:
        // a double pole at −2, so after 20 s the 0.3 m offset is below 0.3·(1 + 2·20)·e^−40.
        let mut c = Kanayama {
            kx: 1.0,
            ky: 4.0,
            ktheta: 4.0,
        };
        let e = run_on_x_axis(
            &mut c,
            Pose2 {
                x: 0.0,
                y: 0.3,
                theta: 0.0,
            },
            1.0,
            0.01,
            2_000,
        );
        assert!(e.y_e.abs() < 1e-6, "y_e {}", e.y_e);
    }

    #[test]
    fn law_by_hand() {
        // x_e = 0.1, y_e = 0.2, θ_e = 0.3, v_r = 1, ω_r = 0.5:
        // v = cos0.3 + 1·0.1 = 1.0553365; ω = 0.5 + 4·0.2 + 4·sin0.3 = 2.4820808.
        let c = Kanayama {
            kx: 1.0,
            ky: 4.0,
            ktheta: 4.0,
        };
        let mut c2 = c;
        let path = super::super::testutil::XAxis;
        let input = ControlInput {
            pose: Pose2::default(),
            reference: crate::geometry::RefPoint {
                v: 1.0,
                omega: 0.5,
                ..Default::default()
            },
            error: crate::geometry::TrackingError {
                x_e: 0.1,
                y_e: 0.2,
                theta_e: 0.3,
            },
            path: &path,
            path_s: 0.0,
            cross_track: 0.0,
            dt: 0.01,
            track_width: 0.5,
            slip: Default::default(),
        };
        let t = c2.step(&input);
        assert!((t.v - (0.3f64.cos() + 0.1)).abs() < 1e-12);
        assert!((t.omega - (0.5 + 0.8 + 4.0 * 0.3f64.sin())).abs() < 1e-12);
    }
}
