//! The [`Smc`] law on slipping ground: it steers the velocity's direction instead of the
//! body's, and maps the ground twist it wants to wheel speeds through the estimated slip.
//!
//! # Model
//!
//! On wet ground a wheel rolling at surface speed `u_i` moves the ground at `(1 − s_i)·u_i`
//! (longitudinal slip `s_i`), and in turns the velocity points `β` off the heading (side slip,
//! Lenain et al. 2006's sliding parameters; the skid-steer adaptive laws of INRAE's Romea use
//! the same two). With the course `ψ = θ + β` the robot is again a unicycle:
//!
//! ```text
//! ẋ = v·cos ψ,   ẏ = v·sin ψ,   ψ̇ = ω + β̇
//! v = ((1−s_l)·u_l + (1−s_r)·u_r)/2,   ω = ((1−s_r)·u_r − (1−s_l)·u_l)/b
//! ```
//!
//! # Law
//!
//! With the estimator's `ŝ_l, ŝ_r, k̂_β` ([`SlipEstimate`](super::SlipEstimate)):
//!
//! 1. the side slip is taken for the path's turn, `β̂ = −k̂_β·|v_r|·ω_r`, and the tracking
//!    error (5) with the course `ψ̂ = θ + β̂` in place of `θ`, so `θ_e` is the angle between
//!    the reference heading and where the robot goes when it drives the reference's turn;
//! 2. [`Smc::law`] gives the ground twist `(v*, ω*)` for that error;
//! 3. the wheel surface speeds that produce it are `u_i = v*_i / (1 − ŝ_i)` with
//!    `v*_l = v* − ω*·b/2`, `v*_r = v* + ω*·b/2`; the command is their twist.
//!
//! # Stability
//!
//! With exact estimates and `β̇ = 0` the wheels produce exactly `(v*, ω*)` on the ground and
//! `ψ̇ = ω*`, so `(x_e, y_e, θ_e)` of the course obey the error dynamics (7) of the paper with
//! the robot's `(v*, ω*)`: the Lyapunov argument of [`Smc`] holds unchanged,
//! `V̇₁ ≤ −2·min(k2, k3)·V₁`, and the lateral cascade converges. With estimation errors
//! `δs_i`, `δβ` (and a slowly varying `β`, `|β̇| ≤ β̇_max`), the ground twist differs from
//! `(v*, ω*)` by at most `max|δs_i|·max|u_i|·(1, 2/b)` and the error by `δβ` in `θ_e`: bounded
//! perturbations of an exponentially stable system with Lipschitz dynamics, so the errors are
//! ultimately bounded by a constant proportional to the perturbation (Khalil, Nonlinear
//! Systems, lemma 9.2) — where the plain [`Smc`] carries the whole slip as its perturbation.
//! The slip estimates are clamped to `[−0.2, 0.5]`, so the mapping never divides by less than
//! one half.
//!
//! `β̂` is the reference's and not the robot's own `−k̂_β·|v|·ω`: the latter would close an
//! algebraic loop through the command (a larger ω turns the course, which changes ω), with
//! gain `k_β·v·∂ω*/∂θ_e`, about 3 for smc's boundary layer at 1.6 m/s; the loop chatters
//! against the wheel limits. Taken from the reference, `β̂` is a feed-forward of the path, so
//! `β̇` is the path's, zero on arcs and lines; the residual `β − β̂` is proportional to the
//! yaw-rate error and vanishes with it.

use super::{ControlInput, Controller, Smc};
use crate::geometry::{Pose2, Twist};
use crate::kinematics::{tracking_error, twist_from_wheels, wheel_speeds};

/// Estimated slip is used within this range: beyond it the estimate is not to be trusted with
/// a division.
const SLIP_RANGE: (f64, f64) = (-0.2, 0.5);
/// Side-slip angles beyond the estimator's own model bound are clamped.
use crate::estimator::ekf::MAX_SIDE_SLIP_RAD as MAX_SIDE_SLIP;

/// [`Smc`] with slip compensation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmcAdaptive {
    pub smc: Smc,
}

impl SmcAdaptive {
    /// The wheel surface twist for a ground twist `cmd` with slips `s_l`, `s_r`, track `b`.
    ///
    /// ```
    /// use furrow_control::controller::SmcAdaptive;
    /// use furrow_control::geometry::Twist;
    /// // 10 % slip on both wheels: roll 1/0.9 as fast to move the ground at 1 m/s.
    /// let u = SmcAdaptive::wheel_twist(Twist { v: 1.0, omega: 0.0 }, 0.1, 0.1, 0.6);
    /// assert!((u.v - 1.0 / 0.9).abs() < 1e-12 && u.omega.abs() < 1e-12);
    /// ```
    pub fn wheel_twist(cmd: Twist, s_l: f64, s_r: f64, b: f64) -> Twist {
        let clamp = |s: f64| {
            if s.is_finite() {
                s.clamp(SLIP_RANGE.0, SLIP_RANGE.1)
            } else {
                0.0
            }
        };
        let (gl, gr) = wheel_speeds(cmd, b);
        twist_from_wheels(gl / (1.0 - clamp(s_l)), gr / (1.0 - clamp(s_r)), b)
    }
}

impl Controller for SmcAdaptive {
    #[inline]
    fn step(&mut self, input: &ControlInput<'_>) -> Twist {
        let r = &input.reference;
        let beta = -input.slip.side_slip_gain * r.v.abs() * r.omega;
        let beta = if beta.is_finite() {
            beta.clamp(-MAX_SIDE_SLIP, MAX_SIDE_SLIP)
        } else {
            0.0
        };
        let course = Pose2 {
            theta: input.pose.theta + beta,
            ..input.pose
        };
        let e = tracking_error(course, input.reference.pose);
        let ground = self.smc.law(
            e.x_e,
            e.y_e,
            e.theta_e,
            input.reference.v,
            input.reference.omega,
        );
        Self::wheel_twist(ground, input.slip.left, input.slip.right, input.track_width)
    }

    /// The along-track term of smc is kept, so is its priority. The command is already in
    /// wheel speeds, so the limits bind it with gain 1.
    fn limit_priority(&self) -> crate::kinematics::Priority {
        self.smc.limit_priority()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{SlipEstimate, Switching};
    use crate::geometry::RefPoint;
    use proptest::prelude::*;

    fn smc() -> Smc {
        Smc {
            k1: 0.5,
            k2: 2.0,
            k3: 2.0,
            c: 2.0,
            switching: Switching::Saturation { phi: 0.1 },
        }
    }

    proptest! {
        /// Through the slip model the compensated wheel speeds move the ground at exactly the
        /// twist the law asked for.
        #[test]
        fn compensation_inverts_the_slip_model(
            v in -2.0..2.0f64, w in -2.0..2.0f64, sl in -0.2..0.5f64, sr in -0.2..0.5f64,
            b in 0.2..2.0f64,
        ) {
            let u = SmcAdaptive::wheel_twist(Twist { v, omega: w }, sl, sr, b);
            let (ul, ur) = wheel_speeds(u, b);
            let ground = twist_from_wheels((1.0 - sl) * ul, (1.0 - sr) * ur, b);
            prop_assert!((ground.v - v).abs() < 1e-9 && (ground.omega - w).abs() < 1e-9);
        }
    }

    /// Closed loop on a 3 m circle at 1 m/s with 15 % slip on one wheel, 5 % on the other and
    /// wet ground's side slip, `β = −k_β·|v|·ω` with `k_β = 0.05` rad/(m/s²) of the ground
    /// twist: the slip model integrated exactly, the estimates exact. The adaptive law removes
    /// the lateral error; plain smc, fed the same body heading, keeps an offset (it steers the
    /// body, not the velocity, and its ω is off by the slip).
    #[test]
    fn removes_the_offset_that_slip_leaves_to_smc() {
        let (b, dt) = (0.6, 0.01);
        let (radius, speed) = (3.0, 1.0);
        let circle = crate::reference::Circle::new(0.0, 0.0, radius, 0.0, true).unwrap();
        let run = |adaptive: bool, sl: f64, sr: f64, k_beta: f64| {
            let slip = SlipEstimate {
                left: sl,
                right: sr,
                side_slip_gain: k_beta,
            };
            let mut law = SmcAdaptive { smc: smc() };
            let mut plain = smc();
            let mut pose = Pose2 {
                x: radius + 0.3,
                y: 0.0,
                theta: std::f64::consts::FRAC_PI_2,
            };
            let mut worst_late = 0.0f64;
            for k in 0..3000 {
                let t = k as f64 * dt;
                let a = speed * t / radius;
                let reference = RefPoint {
                    pose: Pose2 {
                        x: radius * a.cos(),
                        y: radius * a.sin(),
                        theta: a + std::f64::consts::FRAC_PI_2,
                    },
                    v: speed,
                    omega: speed / radius,
                    s: speed * t,
                    curvature: 1.0 / radius,
                };
                let input = ControlInput {
                    pose,
                    reference,
                    error: tracking_error(pose, reference.pose),
                    path: &circle,
                    path_s: speed * t,
                    cross_track: pose.x.hypot(pose.y) - radius,
                    dt,
                    track_width: b,
                    slip,
                };
                let u = if adaptive {
                    law.step(&input)
                } else {
                    plain.step(&input)
                };
                let (ul, ur) = wheel_speeds(u, b);
                let g = twist_from_wheels((1.0 - sl) * ul, (1.0 - sr) * ur, b);
                let psi = pose.theta - k_beta * g.v.abs() * g.omega;
                pose.x += g.v * dt * psi.cos();
                pose.y += g.v * dt * psi.sin();
                pose.theta += g.omega * dt;
                if k >= 2000 {
                    worst_late = worst_late.max((pose.x.hypot(pose.y) - radius).abs());
                }
            }
            worst_late
        };
        let adaptive = run(true, 0.15, 0.05, 0.05);
        let plain = run(false, 0.15, 0.05, 0.05);
        let ideal = run(false, 0.0, 0.0, 0.0);
        eprintln!("circle with slip: adaptive {adaptive} m, plain {plain} m; no slip {ideal} m");
        // With exact estimates the course obeys the slip-free error dynamics: the offset decays
        // as for smc on ideal ground, up to the transient of β − β̂ while the yaw rate differs
        // from the path's (within 0.5 mm of the slip-free run after 20 s).
        assert!(
            adaptive < ideal + 5e-4,
            "adaptive {adaptive}, slip-free {ideal}"
        );
        // Plain smc settles where its surface balances the side slip alone,
        // arctan(c·y_e) = β = 0.05·1·(1/3) = 0.0167 rad, y_e = tan(0.0167)/2 = 8 mm; the
        // yaw-rate error of the unequal slip, (s_l − s_r)·v/b = 0.17 rad/s, adds to it.
        assert!(plain > 0.008, "plain {plain}");
    }
}
