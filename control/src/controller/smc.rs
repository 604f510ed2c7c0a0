//! A sliding-mode law whose surface contains the lateral error, so `y_e` converges.
//!
//! The paper's surface `s = θ_e` cannot see `y_e` (docs/paper.md, defect 1). Here
//!
//! ```text
//! s = θ_e + arctan(c·y_e),     c > 0 (1/m)
//! ```
//!
//! On `s = 0` the heading error is `θ_e = −arctan(c·y_e)`: the robot points toward the path,
//! at most 90° off, steeper the further away it is.
//!
//! Derivation, with the error dynamics (7) and `D = 1 + c²·y_e²`:
//!
//! ```text
//! ṡ = θ̇_e + c·ẏ_e / D = ω_r − ω + c·(−ω·x_e + v_r·sinθ_e) / D
//! ```
//!
//! Imposing the reaching law `ṡ = −k1·sat(s/φ) − k2·s` (or `sgn`) and solving for ω:
//!
//! ```text
//! ω = [ω_r + c·v_r·sinθ_e / D + k1·sat(s/φ) + k2·s] / (1 + c·x_e / D)
//! v = y_e·ω + v_r·cosθ_e + k3·x_e          (cancels ω·y_e in ẋ_e, so ẋ_e = −k3·x_e)
//! ```
//!
//! Lyapunov argument. With `V₁ = ½x_e² + ½s²`,
//! `V̇₁ = x_e·ẋ_e + s·ṡ = −k3·x_e² − k1·s·sat(s/φ) − k2·s² ≤ −2·min(k3, k2)·V₁`, so `x_e` and `s`
//! decay exponentially. On the surface with `x_e = 0`, take `V₂ = ½y_e²`:
//! `V̇₂ = y_e·v_r·sin(−arctan(c·y_e)) = −v_r·c·y_e² / √(1 + c²·y_e²) < 0` for `v_r > 0`, `y_e ≠ 0`.
//! The `y_e` subsystem is driven by the vanishing inputs `x_e`, `s` through bounded terms, so the
//! cascade converges: `(x_e, y_e, θ_e) → 0` whenever the reference moves forward (`v_r > 0`).
//! The denominator `1 + c·x_e/D` vanishes only at `x_e = −D/c`; it is kept ≥ ½ (a no-op once
//! `x_e > −D/(2c)`, which the `v` law reaches exponentially), so ω stays bounded.

use super::{ControlInput, Controller, Switching};
use crate::geometry::Twist;

/// Gains of the lateral-error sliding-mode law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smc {
    /// Switching gain (rad/s).
    pub k1: f64,
    /// Proportional reaching gain (1/s).
    pub k2: f64,
    /// Along-track gain (1/s).
    pub k3: f64,
    /// Lateral weight of the surface (1/m).
    pub c: f64,
    pub switching: Switching,
}

impl Smc {
    /// The sliding variable `s = θ_e + arctan(c·y_e)`.
    #[inline]
    pub fn surface(&self, y_e: f64, theta_e: f64) -> f64 {
        theta_e + (self.c * y_e).atan()
    }

    /// The law for one error state; public so the Lyapunov derivative can be checked.
    #[inline]
    pub fn law(&self, x_e: f64, y_e: f64, theta_e: f64, v_r: f64, omega_r: f64) -> Twist {
        let d = 1.0 + self.c * self.c * y_e * y_e;
        let s = self.surface(y_e, theta_e);
        let num = omega_r
            + self.c * v_r * theta_e.sin() / d
            + self.k1 * self.switching.eval(s)
            + self.k2 * s;
        let den = (1.0 + self.c * x_e / d).max(0.5);
        let omega = num / den;
        let v = y_e * omega + v_r * theta_e.cos() + self.k3 * x_e;
        Twist { v, omega }
    }
}

impl Controller for Smc {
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

    /// `k3·x_e` is an along-track term: the limits keep ω and cut `v` (the law itself is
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
    use proptest::prelude::*;

    proptest! {
        /// V₁ = ½x_e² + ½s² decreases along (7): V̇₁ = −k3 x_e² − k1 s·sat(s/φ) − k2 s² ≤ 0,
        /// wherever the denominator guard is inactive (x_e > −D/(2c)).
        #[test]
        fn lyapunov_function_decreases(
            x_e in -2.0..5.0f64, y_e in -5.0..5.0f64, th in -3.1..3.1f64,
            v_r in 0.0..3.0f64, w_r in -2.0..2.0f64,
            k1 in 0.01..5.0f64, k2 in 0.01..5.0f64, k3 in 0.01..10.0f64,
            c in 0.1..3.0f64, phi in 0.01..0.5f64,
        ) {
            let ctl = Smc { k1, k2, k3, c, switching: Switching::Saturation { phi } };
            let d = 1.0 + c * c * y_e * y_e;
            prop_assume!(x_e > -d / (2.0 * c));
            let Twist { v, omega } = ctl.law(x_e, y_e, th, v_r, w_r);
            let xe_dot = omega * y_e - v + v_r * th.cos();
            let ye_dot = -omega * x_e + v_r * th.sin();
            let th_dot = w_r - omega;
            let s = ctl.surface(y_e, th);
            let s_dot = th_dot + c * ye_dot / d;
            let v1_dot = x_e * xe_dot + s * s_dot;
            let expected = -k3 * x_e * x_e - k1 * s * (s / phi).clamp(-1.0, 1.0) - k2 * s * s;
            let scale = 1.0 + expected.abs() + (x_e * v).abs() + (s * omega).abs();
            prop_assert!((v1_dot - expected).abs() <= 1e-9 * scale, "V̇ {v1_dot} vs {expected}");
            prop_assert!(v1_dot <= 1e-9 * scale);
        }
    }

    #[test]
    fn removes_a_lateral_offset() {
        // The case the paper's law cannot handle: 0.3 m beside a straight reference.
        // Gains moderate (k1 = 0.5, k2 = 2, k3 = 2, c = 2): after 20 s the offset is gone.
        let mut c = Smc {
            k1: 0.5,
            k2: 2.0,
            k3: 2.0,
            c: 2.0,
            switching: Switching::Saturation { phi: 0.1 },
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
        assert!(e.y_e.abs() < 1e-3, "y_e {}", e.y_e);
        assert!(e.x_e.abs() < 1e-3 && e.theta_e.abs() < 1e-3, "{e:?}");
    }
}
