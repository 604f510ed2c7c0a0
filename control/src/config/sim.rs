//! `[sim]`, `[start]` and `[metrics]`: the run's clock, duration, start pose and settle time.

use serde::{Deserialize, Serialize};

use crate::error::{check, finite, non_negative, positive, Error};

/// `[sim]`: clock and duration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    pub duration_s: f64,
    pub control_period_s: f64,
    #[serde(default)]
    pub seed: u64,
    /// Unix time (s) of simulated t = 0, so logs show a real date and stay byte-identical.
    #[serde(default = "default_epoch")]
    pub epoch_unix_s: u64,
}

/// Longest run `furrow sim` accepts, in control periods.
pub const MAX_STEPS: f64 = 2e7;

fn default_epoch() -> u64 {
    // 2026-05-01T00:00:00Z.
    1_777_593_600
}

/// `[start]`: the robot's initial pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartConfig {
    pub x_m: f64,
    pub y_m: f64,
    pub theta_deg: f64,
}

impl StartConfig {
    /// The start pose (heading in radians).
    pub fn pose(&self) -> crate::geometry::Pose2 {
        crate::geometry::Pose2 {
            x: self.x_m,
            y: self.y_m,
            theta: self.theta_deg.to_radians(),
        }
    }
}

/// `[metrics]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MetricsConfig {
    /// Samples before this time (s) are the transient and left out of the statistics.
    #[serde(default)]
    pub settle_s: f64,
}

impl SimConfig {
    /// Checks the duration, the period, the step count and the epoch.
    pub fn validate(&self) -> Result<(), Error> {
        positive("sim.duration_s", self.duration_s)?;
        positive("sim.control_period_s", self.control_period_s)?;
        // Every step keeps a 64-byte sample for the summary's percentiles: 2e7 steps is 1.3 GB
        // (5.5 h at 1 kHz, 55 h at 100 Hz).
        check(
            self.duration_s / self.control_period_s <= MAX_STEPS,
            "sim.duration_s / sim.control_period_s",
            "at most 2e7 steps (split the run or lengthen the period)",
            self.duration_s / self.control_period_s,
        )?;
        check(
            (self.epoch_unix_s as f64 + self.duration_s) < u32::MAX as f64,
            "sim.epoch_unix_s + sim.duration_s",
            "before 2106 (log times are 32-bit seconds in Foxglove's schemas)",
            self.epoch_unix_s as f64 + self.duration_s,
        )?;
        Ok(())
    }

    /// Number of control periods in the run.
    pub fn steps(&self) -> u64 {
        (self.duration_s / self.control_period_s).round() as u64
    }

    /// The control period in ns, as every clock of the run counts it.
    pub fn period_ns(&self) -> u64 {
        (self.control_period_s * 1e9).round() as u64
    }

    /// The origin of simulated time: the epoch in ns since the Unix epoch.
    pub fn origin_ns(&self) -> u64 {
        self.epoch_unix_s.saturating_mul(1_000_000_000)
    }
}

impl StartConfig {
    /// Checks that the start pose is finite.
    pub fn validate(&self) -> Result<(), Error> {
        finite("start.x_m", self.x_m)?;
        finite("start.y_m", self.y_m)?;
        finite("start.theta_deg", self.theta_deg)?;
        Ok(())
    }
}

impl MetricsConfig {
    /// Checks the settle time.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative("metrics.settle_s", self.settle_s).map(|_| ())
    }
}
