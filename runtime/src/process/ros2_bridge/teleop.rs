//! Teleop from ROS 2: a `/furrow/command_source` (`std_msgs/msg/String`) as a switch of
//! hw-io's command source. (A `/cmd_vel` becomes a command by `furrow_log::ros2::twist_command`,
//! and hw-io limits it by `furrow_control::teleop`.)

use furrow_control::config::CommandSource;
use furrow_control::msg::CommandSourceMsg;

/// The longest source name quoted back in a refusal: a peer may send any string.
const QUOTED: usize = 32;

/// The switch a `/furrow/command_source` asks for, or why it is refused.
pub fn source_switch(name: &str, seq: u64, now_ns: u64) -> Result<CommandSourceMsg, String> {
    let source = CommandSource::from_name(name.trim()).ok_or_else(|| {
        let shown: String = name.chars().take(QUOTED).collect();
        format!(
            "/furrow/command_source: unknown source {shown:?}{}; send \"{}\" or \"{}\"",
            if name.chars().count() > QUOTED {
                " (cut)"
            } else {
                ""
            },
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
    use furrow_control::msg::command_source;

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
        // A megabyte of name is quoted by its first 32 characters.
        let e = source_switch(&"x".repeat(1 << 20), 1, 2).unwrap_err();
        assert!(e.len() < 200 && e.contains("(cut)"), "{} bytes", e.len());
    }
}
