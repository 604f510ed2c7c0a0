//! `[robot]`: the machine's geometry and wheel limits.

use serde::{Deserialize, Serialize};

use crate::error::{check, positive, Error};

/// `[robot]`: the machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot name; service names and log paths live under it.
    pub name: String,
    /// Track width `b` between the wheel contact points (m).
    pub track_width_m: f64,
    /// Wheel radius (m).
    pub wheel_radius_m: f64,
    /// Per-wheel surface speed limit (m/s); absent = unlimited.
    pub max_wheel_speed_mps: Option<f64>,
    /// Per-wheel acceleration limit (m/s²); absent = unlimited.
    pub max_wheel_accel_mps2: Option<f64>,
}

impl RobotConfig {
    /// Checks the name (it names services) and every dimension and limit.
    pub fn validate(&self) -> Result<(), Error> {
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(Error::invalid(format!(
                "robot.name must be non-empty letters, digits, '_' or '-' (it names services), got '{}'",
                self.name
            )));
        }
        check(
            self.track_width_m.is_finite() && self.track_width_m >= 0.001,
            "robot.track_width_m",
            ">= 0.001",
            self.track_width_m,
        )?;
        check(
            self.wheel_radius_m.is_finite() && self.wheel_radius_m >= 0.001,
            "robot.wheel_radius_m",
            ">= 0.001",
            self.wheel_radius_m,
        )?;
        if let Some(v) = self.max_wheel_speed_mps {
            check(
                v > 0.0 && v <= 1000.0,
                "robot.max_wheel_speed_mps",
                "in (0, 1000] (leave it out for no limit)",
                v,
            )?;
        }
        if let Some(v) = self.max_wheel_accel_mps2 {
            positive("robot.max_wheel_accel_mps2", v)?;
        }
        Ok(())
    }

    /// Time (s) for a wheel at its speed limit to ramp down to zero at its acceleration limit;
    /// 0 without both limits.
    pub fn stop_ramp_s(&self) -> f64 {
        match (self.max_wheel_speed_mps, self.max_wheel_accel_mps2) {
            (Some(v), Some(a)) => v / a,
            _ => 0.0,
        }
    }
}
