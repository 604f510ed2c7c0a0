//! `[gyro]`: the simulated yaw-rate gyro sampled with the wheel encoders.

use serde::{Deserialize, Serialize};

use crate::error::{finite, non_negative, Error};

/// `[gyro]`: off unless `enabled`; the model is in `furrow_hw_io::sensors::gyro`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroConfig {
    #[serde(default)]
    pub enabled: bool,
    /// White noise σ per sample (rad/s).
    #[serde(default)]
    pub noise_sigma_radps: f64,
    /// Constant bias (rad/s), the start of the random walk.
    #[serde(default)]
    pub bias_radps: f64,
    /// Bias random walk (rad/s per √s): the bias changes by `N(0, walk²·Δt)` per sample.
    #[serde(default)]
    pub bias_walk_radps_per_sqrt_s: f64,
}

impl GyroConfig {
    /// Checks the noise, the bias and its walk.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative("gyro.noise_sigma_radps", self.noise_sigma_radps)?;
        finite("gyro.bias_radps", self.bias_radps)?;
        non_negative(
            "gyro.bias_walk_radps_per_sqrt_s",
            self.bias_walk_radps_per_sqrt_s,
        )?;
        Ok(())
    }

    /// Whether it is all defaults (then the resolved config leaves the section out, so logs
    /// of scenarios without a gyro keep their bytes).
    pub fn is_default(&self) -> bool {
        *self == GyroConfig::default()
    }
}
