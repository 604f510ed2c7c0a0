//! `[ros2]`: the ROS 2 bridge (`furrow ros2-bridge`, or `furrow run --ros2`): its DDS domain,
//! and teleop (`/cmd_vel`) as a command source of hw-io.

use serde::{Deserialize, Serialize};

use crate::clock::ClockMode;
use crate::error::Error;
use crate::msg::command_source;

/// Where hw-io takes the wheels' commands from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandSource {
    /// The controller's `/command`.
    #[default]
    Controller,
    /// ROS 2's `/cmd_vel`, through the bridge (`/command/teleop`).
    Teleop,
}

impl CommandSource {
    /// Its wire value ([`command_source`]).
    pub fn wire(self) -> u32 {
        match self {
            CommandSource::Controller => command_source::CONTROLLER,
            CommandSource::Teleop => command_source::TELEOP,
        }
    }

    /// The source of a wire value.
    pub fn from_wire(v: u32) -> Option<Self> {
        [CommandSource::Controller, CommandSource::Teleop]
            .into_iter()
            .find(|s| s.wire() == v)
    }

    /// Its name in configs and on ROS 2's `/furrow/command_source`.
    pub fn name(self) -> &'static str {
        match self {
            CommandSource::Controller => "controller",
            CommandSource::Teleop => "teleop",
        }
    }

    /// The source named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        [CommandSource::Controller, CommandSource::Teleop]
            .into_iter()
            .find(|s| s.name() == name)
    }
}

/// `[ros2]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ros2Config {
    /// The DDS domain (ROS_DOMAIN_ID).
    #[serde(default)]
    pub domain_id: u16,
    /// Whether the bridge takes `/cmd_vel` and `/furrow/command_source`, and hw-io listens to
    /// them. Off: the bridge only publishes, and nothing from ROS 2 can move the robot.
    #[serde(default)]
    pub teleop: bool,
    /// The command source at the start (needs `teleop = true` for `"teleop"`).
    #[serde(default)]
    pub command_source: CommandSource,
    /// While teleop is the source, the watchdog stops the wheels when no `/cmd_vel` came for
    /// this long (a joystick publishes at 10–50 Hz; twist_mux's default timeout is 0.5 s).
    #[serde(default = "default_teleop_timeout")]
    pub teleop_timeout_s: f64,
}

fn default_teleop_timeout() -> f64 {
    0.5
}

/// The largest domain ID whose RTPS ports (7400 + 250·id + …) fit in 16 bits.
pub const MAX_DOMAIN_ID: u16 = 232;

impl Default for Ros2Config {
    fn default() -> Self {
        Ros2Config {
            domain_id: 0,
            teleop: false,
            command_source: CommandSource::Controller,
            teleop_timeout_s: default_teleop_timeout(),
        }
    }
}

impl Ros2Config {
    /// The domain has RTPS ports, a teleop source is enabled, and the teleop timeout is a
    /// positive time of at most 10 s.
    pub fn validate(&self) -> Result<(), Error> {
        if self.domain_id > MAX_DOMAIN_ID {
            return Err(Error::Range {
                field: "ros2.domain_id".into(),
                rule: format!("between 0 and {MAX_DOMAIN_ID} (RTPS port mapping)"),
                got: f64::from(self.domain_id),
            });
        }
        if self.command_source == CommandSource::Teleop && !self.teleop {
            return Err(Error::invalid(
                "ros2.command_source = \"teleop\" needs ros2.teleop = true: without it nothing \
                 takes /cmd_vel and the robot would never move",
            ));
        }
        if !(self.teleop_timeout_s > 0.0 && self.teleop_timeout_s <= 10.0) {
            return Err(Error::Range {
                field: "ros2.teleop_timeout_s".into(),
                rule: "above 0 and at most 10 s".into(),
                got: self.teleop_timeout_s,
            });
        }
        Ok(())
    }

    /// Teleop takes its commands on the wall clock, which lockstep does not wait for.
    pub fn check_clock(&self, clock: ClockMode) -> Result<(), Error> {
        if self.teleop && clock == ClockMode::Lockstep {
            return Err(Error::invalid(
                "ros2.teleop takes commands on the wall clock, which lockstep does not wait \
                 for: run with --clock realtime, or set ros2.teleop = false",
            ));
        }
        Ok(())
    }

    /// Whether it is all defaults (then the resolved config leaves the section out).
    pub fn is_default(&self) -> bool {
        *self == Ros2Config::default()
    }
}
