//! The differential-drive plant: wheel mapping, motors, slip, side slip and exact pose
//! integration.
//!
//! Per [`step`](DiffDrivePlant::step), with `b` the track width, `r` the wheel radius, `g` the
//! ground factor:
//!
//! 1. commanded wheel surface speeds from the wheel mapping of eq. (2),
//!    `v_l = v − ω·b/2`, `v_r = v + ω·b/2`, each clamped to `±max_wheel_speed`
//!    (the controller keeps curvature when it saturates; the plant simply cannot go faster);
//! 2. per substep `h`, each wheel follows its command through the motor model of
//!    [`motor`](furrow_control::motor) (first-order lag, acceleration limit), solved exactly;
//! 3. ground speeds with longitudinal slip, `v_gl = (1 − s_l·g)·m_r·r·ω_l`,
//!    `v_gr = (1 − s_r·g)·m_r·r·ω_r`, give the body twist `v = (v_gl + v_gr)/2`,
//!    `ω = (v_gr − v_gl)/(m_b·b)`; `m_r`, `m_b` are the true geometry's multipliers of the
//!    configured radius and track (1 unless the config says the robot is not as built);
//! 4. side slip: the velocity points along `θ + β` instead of `θ`, with
//!    `β = −clamp(k·g·|v|·ω, ±0.5)`. Its magnitude is `k·g·|a_lat|`, `a_lat = v·ω`; its sign
//!    makes the robot skid *out of* the turn: on a left turn forwards (`v > 0, ω > 0`) the
//!    lateral velocity points to the right of the heading, so `β < 0`. Using `|v|` keeps the
//!    skid outwards when reversing too (with `β = −k·v·ω` a reversing robot would skid in);
//! 5. the pose is integrated exactly for constant `(v, ω, β)` over the substep, which is eq. (2)
//!    with the velocity rotated by `β`:
//!    `x += v/ω·(sin(θ+β+ωh) − sin(θ+β))`, `y −= v/ω·(cos(θ+β+ωh) − cos(θ+β))`, `θ += ωh`.
//!    It is evaluated in the equivalent chord form `Δx = v·h·sinc(ωh/2)·cos(θ+β+ωh/2)`,
//!    `Δy = v·h·sinc(ωh/2)·sin(θ+β+ωh/2)`, which needs no division by `ω` and is exact for
//!    the straight line; `sinc` uses its series below `|ωh/2| = 1e-4`.
//!
//! Within a substep the wheel speeds change (motor transient); the pose uses their exact time
//! means, so the distance rolled is exact and only the coupling of a changing speed with
//! turning is approximated — more substeps resolve it.

use super::params::{PlantParams, MAX_SIDE_SLIP_RAD, WHEEL_SPEED_CEILING_MPS};
use crate::error::Error;
use furrow_control::angle::wrap;
use furrow_control::geometry::{Pose2, Twist};
use furrow_control::motor::respond;

/// Longest `dt` one [`step`](DiffDrivePlant::step) integrates (s); longer steps are clamped.
/// A step of 11.6 days is not a control period, and the bound keeps `v·h` and `ω·h` finite.
pub const MAX_STEP_S: f64 = 1.0e6;

/// A value for each wheel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelPair {
    pub left: f64,
    pub right: f64,
}

/// The simulated robot: true pose, true wheel speeds and wheel angles.
///
/// ```
/// use furrow_hw_io::plant::{DiffDrivePlant, PlantParams};
/// use furrow_control::geometry::{Pose2, Twist};
/// let mut plant = DiffDrivePlant::new(PlantParams::ideal(0.5, 0.1), Pose2::default()).unwrap();
/// // Quarter of a circle of radius 1 m: v = 1 m/s, ω = 1 rad/s for π/2 s.
/// plant.step(Twist { v: 1.0, omega: 1.0 }, std::f64::consts::FRAC_PI_2);
/// let p = plant.pose();
/// assert!((p.x - 1.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct DiffDrivePlant {
    params: PlantParams,
    pose: Pose2,
    /// True wheel angular speeds ω_l, ω_r (rad/s).
    wheel_speed: WheelPair,
    /// Cumulative wheel angles (rad), what the encoders count.
    wheel_angle: WheelPair,
    // Derived from `params` once, so `step` does no validation or division by parameters.
    speed_limit_mps: f64,
    alpha_radps2: f64,
    ground_gain: WheelPair,
    /// `1/(b·m_b)`: the true track's inverse.
    inv_ground_track: f64,
    side_slip_gain: f64,
}

impl DiffDrivePlant {
    /// A plant at rest at `pose` (heading wrapped to `(−π, π]`; non-finite components → 0).
    pub fn new(params: PlantParams, pose: Pose2) -> Result<Self, Error> {
        params.validate()?;
        let mut plant = DiffDrivePlant {
            params,
            pose: Pose2::default(),
            wheel_speed: WheelPair::default(),
            wheel_angle: WheelPair::default(),
            speed_limit_mps: 0.0,
            alpha_radps2: 0.0,
            ground_gain: WheelPair::default(),
            inv_ground_track: 0.0,
            side_slip_gain: 0.0,
        };
        plant.derive();
        plant.reset(pose);
        Ok(plant)
    }

    fn derive(&mut self) {
        let p = &self.params;
        self.speed_limit_mps = p
            .max_wheel_speed_mps
            .unwrap_or(WHEEL_SPEED_CEILING_MPS)
            .min(WHEEL_SPEED_CEILING_MPS);
        // a/r may overflow to ∞ for tiny radii; ∞ means "no limit" to the motor model.
        self.alpha_radps2 = p
            .max_wheel_accel_mps2
            .map_or(f64::INFINITY, |a| a / p.wheel_radius_m);
        let g = p.ground_factor;
        let m = p.wheel_radius_multiplier;
        self.ground_gain = WheelPair {
            left: m * (1.0 - p.slip_ratio_left * g),
            right: m * (1.0 - p.slip_ratio_right * g),
        };
        self.inv_ground_track = 1.0 / (p.track_width_m * p.track_width_multiplier);
        self.side_slip_gain = p.side_slip_gain_rad_per_mps2 * g;
    }

    /// Puts the robot at rest at `pose`, wheel angles back to zero.
    pub fn reset(&mut self, pose: Pose2) {
        let f = |x: f64| if x.is_finite() { x } else { 0.0 };
        self.pose = Pose2 {
            x: f(pose.x),
            y: f(pose.y),
            theta: wrap(f(pose.theta)),
        };
        self.wheel_speed = WheelPair::default();
        self.wheel_angle = WheelPair::default();
    }

    /// Changes the ground under the robot (e.g. driving into a wet patch), keeping the state.
    /// On error nothing changes.
    pub fn set_ground_factor(&mut self, ground_factor: f64) -> Result<(), Error> {
        let params = PlantParams {
            ground_factor,
            ..self.params
        };
        params.validate()?;
        self.params = params;
        self.derive();
        Ok(())
    }

    /// Changes the slip ratios of the wheels and the side-slip gain (a scripted wet patch),
    /// keeping the state; the ground factor still multiplies them. On error nothing changes.
    pub fn set_slip(
        &mut self,
        slip_ratio_left: f64,
        slip_ratio_right: f64,
        side_slip_gain_rad_per_mps2: f64,
    ) -> Result<(), Error> {
        let params = PlantParams {
            slip_ratio_left,
            slip_ratio_right,
            side_slip_gain_rad_per_mps2,
            ..self.params
        };
        params.validate()?;
        self.params = params;
        self.derive();
        Ok(())
    }

    /// The parameters in use.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Advances the plant by `dt` seconds under the command `cmd` (held constant over `dt`).
    ///
    /// A non-finite command component is taken as 0 (the safe reading of a corrupted command
    /// is "stop"); `dt` that is not finite and positive is ignored; `dt` above [`MAX_STEP_S`]
    /// is clamped. Does not allocate.
    pub fn step(&mut self, cmd: Twist, dt: f64) {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        let dt = dt.min(MAX_STEP_S);
        let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
        let (v, omega) = (finite(cmd.v), finite(cmd.omega));
        let half_b = 0.5 * self.params.track_width_m;
        let lim = self.speed_limit_mps;
        // Eq. (2) wheel mapping. `ω·b/2` may overflow to ±∞ for absurd commands; v is finite
        // so the difference is ±∞, never NaN, and the clamp brings it back (max/min, unlike
        // `clamp`, cannot panic).
        let sat = |s: f64| s.max(-lim).min(lim);
        let r = self.params.wheel_radius_m;
        let cmd_l = sat(v - omega * half_b) / r;
        let cmd_r = sat(v + omega * half_b) / r;
        let tau = self.params.motor_time_constant_s;
        let h = dt / self.params.substeps as f64;
        for _ in 0..self.params.substeps {
            let l = respond(self.wheel_speed.left, cmd_l, tau, self.alpha_radps2, h);
            let rr = respond(self.wheel_speed.right, cmd_r, tau, self.alpha_radps2, h);
            self.wheel_speed = WheelPair {
                left: l.end,
                right: rr.end,
            };
            self.wheel_angle.left += l.mean * h;
            self.wheel_angle.right += rr.mean * h;
            let body = self.body_twist(WheelPair {
                left: l.mean,
                right: rr.mean,
            });
            let beta = self.side_slip(body);
            self.pose = advance(self.pose, body, beta, h);
        }
    }

    /// Body twist over the ground for wheel angular speeds `w` (slip applied).
    #[inline]
    fn body_twist(&self, w: WheelPair) -> Twist {
        let r = self.params.wheel_radius_m;
        let vgl = self.ground_gain.left * r * w.left;
        let vgr = self.ground_gain.right * r * w.right;
        Twist {
            v: 0.5 * (vgl + vgr),
            omega: (vgr - vgl) * self.inv_ground_track,
        }
    }

    /// Side-slip angle `β = −clamp(k·g·|v|·ω, ±0.5)` (negative on a forward left turn).
    #[inline]
    fn side_slip(&self, t: Twist) -> f64 {
        let b = self.side_slip_gain * t.v.abs() * t.omega;
        -b.max(-MAX_SIDE_SLIP_RAD).min(MAX_SIDE_SLIP_RAD)
    }

    /// True pose (heading in `(−π, π]`).
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// True body twist over the ground now, slip included: `v` is the speed along the velocity
    /// direction `θ + β` (see [`side_slip_angle`](Self::side_slip_angle)), `ω` the yaw rate.
    pub fn twist(&self) -> Twist {
        self.body_twist(self.wheel_speed)
    }

    /// Side-slip angle `β` now (rad): the velocity direction is `θ + β`.
    pub fn side_slip_angle(&self) -> f64 {
        self.side_slip(self.twist())
    }

    /// True wheel angular speeds `ω_l, ω_r` (rad/s).
    pub fn wheel_speeds_radps(&self) -> WheelPair {
        self.wheel_speed
    }

    /// True wheel surface speeds `r·ω_w` (m/s): what encoders see, before slip.
    pub fn wheel_surface_speeds(&self) -> WheelPair {
        let r = self.params.wheel_radius_m;
        WheelPair {
            left: r * self.wheel_speed.left,
            right: r * self.wheel_speed.right,
        }
    }

    /// Cumulative wheel angles since construction or [`reset`](Self::reset) (rad, positive
    /// forwards).
    pub fn wheel_angles(&self) -> WheelPair {
        self.wheel_angle
    }
}

/// Exact pose update for constant `(v, ω, β)` over `h` (chord form of the arc formula).
#[inline]
fn advance(p: Pose2, t: Twist, beta: f64, h: f64) -> Pose2 {
    let half = 0.5 * t.omega * h;
    let chord = t.v * h * sinc(half);
    let dir = p.theta + beta + half;
    Pose2 {
        x: p.x + chord * dir.cos(),
        y: p.y + chord * dir.sin(),
        theta: wrap(p.theta + t.omega * h),
    }
}

/// `sin(x)/x`, with `1 − x²/6 + x⁴/120` below `|x| = 1e-4` (next term x⁶/5040 < 1e-27).
#[inline]
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        let x2 = x * x;
        1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)
    } else {
        x.sin() / x
    }
}

#[cfg(test)]
mod tests;
