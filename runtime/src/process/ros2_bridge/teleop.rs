//! Teleop from ROS 2: a `/cmd_vel` (`geometry_msgs/msg/Twist`) as one of hw-io's commands, and
//! a `/furrow/command_source` (`std_msgs/msg/String`) as a switch of its command source.

use furrow_control::config::CommandSource;
use furrow_control::geometry::Twist;
use furrow_control::kinematics::{wheel_speeds, Limits};
use furrow_control::msg::{CommandMsg, CommandSourceMsg};
use furrow_log::ros2::msgs;

/// `twist` as the command `seq`, taken at `now_ns`: its planar part (`linear.x`, `angular.z`;
/// a differential drive has no other) within the wheels' speed limit, its curvature kept as
/// the controller's limits keep it. The acceleration limit is hw-io's watchdog ramp and the
/// plant's: a teleop station publishes at its own rate, not the control period. A NaN or an
/// infinity is passed on, for hw-io's watchdog to refuse and count as it does the
/// controller's.
pub fn command(twist: &msgs::Twist, limits: &Limits, seq: u64, now_ns: u64) -> CommandMsg {
    let requested = Twist {
        v: twist.linear.x,
        omega: twist.angular.z,
    };
    let speed_only = Limits {
        max_wheel_accel: None,
        ..*limits
    };
    let (cmd, saturated) = speed_only.apply(requested, requested, 0.0);
    let (v_left, v_right) = wheel_speeds(cmd, limits.track_width);
    CommandMsg {
        seq,
        valid_ns: now_ns,
        publish_ns: now_ns,
        v: cmd.v,
        omega: cmd.omega,
        v_left,
        v_right,
        v_requested: requested.v,
        omega_requested: requested.omega,
        saturated,
    }
}

/// The switch a `/furrow/command_source` asks for, or why it is refused.
pub fn source_switch(name: &str, seq: u64, now_ns: u64) -> Result<CommandSourceMsg, String> {
    let source = CommandSource::from_name(name.trim()).ok_or_else(|| {
        format!(
            "/furrow/command_source: unknown source {name:?}; send \"{}\" or \"{}\"",
            CommandSource::Controller.name(),
            CommandSource::Teleop.name()
        )
    })?;
    Ok(CommandSourceMsg {
        seq,
        valid_ns: now_ns,
        publish_ns: now_ns,
        source: source.wire(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use furrow_control::msg::{command_source, Stamped};
    use msgs::Vector3;

    fn twist(v: f64, omega: f64) -> msgs::Twist {
        msgs::Twist {
            linear: Vector3 {
                x: v,
                y: 0.0,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: omega,
            },
        }
    }

    const LIMITS: Limits = Limits {
        track_width: 0.5,
        max_wheel_speed: Some(2.0),
        max_wheel_accel: Some(1.0),
        wheel_gain: [1.0, 1.0],
    };

    #[test]
    fn a_twist_within_the_limits_is_the_command_and_one_beyond_keeps_its_curvature() {
        let c = command(&twist(0.5, 0.4), &LIMITS, 3, 7);
        assert_eq!((c.v, c.omega, c.saturated), (0.5, 0.4, false));
        // Wheels v ∓ ω·b/2 = 0.4, 0.6 (eq. 2); stamped when taken.
        assert!((c.v_left - 0.4).abs() < 1e-15 && (c.v_right - 0.6).abs() < 1e-15);
        assert_eq!((c.seq, c.valid_ns, c.publish_ns), (3, 7, 7));
        // 3 m/s on κ = 1/m: the right wheel would turn at 3·(1 + 0.25) = 3.75 m/s; scaled by
        // 2/3.75 to the limit, with κ = ω/v unchanged.
        let c = command(&twist(3.0, 3.0), &LIMITS, 0, 0);
        assert!(c.saturated);
        assert!((c.v_right - 2.0).abs() < 1e-12, "{}", c.v_right);
        assert!((c.omega / c.v - 1.0).abs() < 1e-12);
        assert_eq!((c.v_requested, c.omega_requested), (3.0, 3.0));
    }

    #[test]
    fn a_non_finite_twist_reaches_hw_io_as_non_finite() {
        assert!(!command(&twist(f64::NAN, 0.0), &LIMITS, 0, 0).is_finite());
        assert!(!command(&twist(0.0, f64::INFINITY), &LIMITS, 0, 0).is_finite());
    }

    #[test]
    fn a_source_is_named_or_refused_with_the_names() {
        assert_eq!(
            source_switch("teleop", 1, 2).map(|m| m.source),
            Ok(command_source::TELEOP)
        );
        assert_eq!(
            source_switch(" controller\n", 1, 2).map(|m| m.source),
            Ok(command_source::CONTROLLER)
        );
        let e = source_switch("joystick", 1, 2).unwrap_err();
        assert!(
            e.contains("\"joystick\"") && e.contains("\"teleop\""),
            "{e}"
        );
    }
}
