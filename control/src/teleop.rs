//! Teleop's commands (ROS 2's `/cmd_vel`, through the bridge) as hw-io applies them: within the
//! wheels' speed limit, the curvature kept as the controller's limits keep it. hw-io applies
//! this itself, whoever published on `/command/teleop`; acceleration is the watchdog's ramp
//! and the plant's, since a teleop station publishes at its own rate, not the control period.

use crate::geometry::Twist;
use crate::kinematics::{wheel_speeds, Limits};
use crate::msg::CommandMsg;

/// `cmd` (its `v`, `omega`) within `limits`' wheel speed limit, with its wheel speeds and
/// whether it was scaled. A NaN or an infinity is passed on, for the watchdog to refuse and
/// count as it does the controller's.
pub fn limit(cmd: &CommandMsg, limits: &Limits) -> CommandMsg {
    let requested = Twist {
        v: cmd.v,
        omega: cmd.omega,
    };
    let speed_only = Limits {
        max_wheel_accel: None,
        ..*limits
    };
    let (out, saturated) = speed_only.apply(requested, requested, 0.0);
    let (v_left, v_right) = wheel_speeds(out, limits.track_width);
    CommandMsg {
        v: out.v,
        omega: out.omega,
        v_left,
        v_right,
        saturated,
        ..*cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Stamped;

    const LIMITS: Limits = Limits {
        track_width: 0.5,
        max_wheel_speed: Some(2.0),
        max_wheel_accel: Some(1.0),
        wheel_gain: [1.0, 1.0],
    };

    fn cmd(v: f64, omega: f64) -> CommandMsg {
        CommandMsg {
            seq: 3,
            valid_ns: 7,
            publish_ns: 7,
            v,
            omega,
            v_requested: v,
            omega_requested: omega,
            ..Default::default()
        }
    }

    #[test]
    fn a_command_within_the_limits_is_kept_and_one_beyond_keeps_its_curvature() {
        let c = limit(&cmd(0.5, 0.4), &LIMITS);
        assert_eq!((c.v, c.omega, c.saturated), (0.5, 0.4, false));
        // Wheels v ∓ ω·b/2 = 0.4, 0.6 (eq. 2); the stamps are the command's.
        assert!((c.v_left - 0.4).abs() < 1e-15 && (c.v_right - 0.6).abs() < 1e-15);
        assert_eq!((c.seq, c.valid_ns, c.publish_ns), (3, 7, 7));
        // 3 m/s on κ = 1/m: the right wheel would turn at 3·(1 + 0.25) = 3.75 m/s; scaled by
        // 2/3.75 to the limit, with κ = ω/v unchanged and the request kept.
        let c = limit(&cmd(3.0, 3.0), &LIMITS);
        assert!(c.saturated);
        assert!((c.v_right - 2.0).abs() < 1e-12, "{}", c.v_right);
        assert!((c.omega / c.v - 1.0).abs() < 1e-12);
        assert_eq!((c.v_requested, c.omega_requested), (3.0, 3.0));
    }

    #[test]
    fn a_non_finite_command_stays_non_finite() {
        assert!(!limit(&cmd(f64::NAN, 0.0), &LIMITS).is_finite());
        assert!(!limit(&cmd(0.0, f64::INFINITY), &LIMITS).is_finite());
    }
}
