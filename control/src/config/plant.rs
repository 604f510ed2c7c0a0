//! `[plant]` and `[encoders]`: the simulated robot's ground, motors and wheel encoders.

use serde::{Deserialize, Serialize};

use crate::error::{check, non_negative, positive, Error};

/// Ground condition preset of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Ground {
    /// No slip: the paper's simulations.
    #[default]
    Ideal,
    Dry,
    Wet,
}

/// `[plant]`: the simulated robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    #[serde(default)]
    pub ground: Ground,
    /// First-order motor time constant (s); 0 = instantaneous.
    #[serde(default)]
    pub motor_time_constant_s: f64,
    /// Integration sub-steps per control period.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Overrides of the ground preset.
    pub slip_ratio_left: Option<f64>,
    pub slip_ratio_right: Option<f64>,
    pub side_slip_gain_rad_per_mps2: Option<f64>,
    /// The robot as built against its config: true rolling radius over `robot.wheel_radius_m`
    /// and true track over `robot.track_width_m` (1 = as configured). What `furrow identify`
    /// finds a real robot's odometry to be off by.
    #[serde(default = "one")]
    pub wheel_radius_multiplier: f64,
    #[serde(default = "one")]
    pub track_width_multiplier: f64,
}

/// Accepted true-geometry multipliers: a wheel or a track half or twice its configured size
/// is a wrong config, not a worn tyre.
pub const MULTIPLIER_RANGE: std::ops::RangeInclusive<f64> = 0.5..=2.0;

fn one() -> f64 {
    1.0
}

fn default_substeps() -> u32 {
    4
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            ground: Ground::Ideal,
            motor_time_constant_s: 0.0,
            substeps: default_substeps(),
            slip_ratio_left: None,
            slip_ratio_right: None,
            side_slip_gain_rad_per_mps2: None,
            wheel_radius_multiplier: 1.0,
            track_width_multiplier: 1.0,
        }
    }
}

impl PlantConfig {
    /// `(slip_left, slip_right, side_slip_gain)` after the ground preset and overrides.
    ///
    /// Presets: dry 1 % longitudinal slip and 0.01 rad of side slip per m/s² of lateral
    /// acceleration; wet 5 % and 0.05 rad/(m/s²) — the order of magnitude reported for
    /// agricultural vehicles on moist soil (Fang et al. 2006 cite side-slip angles of a few
    /// degrees in turns).
    pub fn slip(&self) -> (f64, f64, f64) {
        let (s, g) = match self.ground {
            Ground::Ideal => (0.0, 0.0),
            Ground::Dry => (0.01, 0.01),
            Ground::Wet => (0.05, 0.05),
        };
        (
            self.slip_ratio_left.unwrap_or(s),
            self.slip_ratio_right.unwrap_or(s),
            self.side_slip_gain_rad_per_mps2.unwrap_or(g),
        )
    }
}

/// `[encoders]`: wheel encoders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct EncoderConfig {
    /// Sample rate (Hz); absent = the control rate.
    pub rate_hz: Option<f64>,
    /// Ticks per wheel revolution; absent = 4096.
    pub ticks_per_rev: Option<u32>,
}

impl PlantConfig {
    /// Checks the motor lag, the substeps and the slip after the ground preset.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative("plant.motor_time_constant_s", self.motor_time_constant_s)?;
        check(
            self.substeps >= 1 && self.substeps <= 1000,
            "plant.substeps",
            "in 1..=1000",
            self.substeps as f64,
        )?;
        let (sl, sr, g) = self.slip();
        check(
            (0.0..1.0).contains(&sl),
            "plant.slip_ratio_left",
            "in [0, 1)",
            sl,
        )?;
        check(
            (0.0..1.0).contains(&sr),
            "plant.slip_ratio_right",
            "in [0, 1)",
            sr,
        )?;
        non_negative("plant.side_slip_gain_rad_per_mps2", g)?;
        for (field, m) in [
            (
                "plant.wheel_radius_multiplier",
                self.wheel_radius_multiplier,
            ),
            ("plant.track_width_multiplier", self.track_width_multiplier),
        ] {
            check(
                MULTIPLIER_RANGE.contains(&m),
                field,
                &format!(
                    "in [{}, {}] (1 = the robot as configured)",
                    MULTIPLIER_RANGE.start(),
                    MULTIPLIER_RANGE.end()
                ),
                m,
            )?;
        }
        Ok(())
    }
}

impl EncoderConfig {
    /// Ticks per wheel revolution when not set.
    pub const DEFAULT_TICKS_PER_REV: u32 = 4096;

    /// Checks the rate and the resolution.
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(v) = self.rate_hz {
            positive("encoders.rate_hz", v)?;
        }
        if let Some(t) = self.ticks_per_rev {
            check(t > 0, "encoders.ticks_per_rev", "> 0", t as f64)?;
        }
        Ok(())
    }

    /// The sample rate (Hz): `rate_hz`, else the control rate.
    pub fn rate_hz(&self, control_period_s: f64) -> f64 {
        self.rate_hz.unwrap_or(1.0 / control_period_s)
    }

    /// Ticks per wheel revolution: `ticks_per_rev`, else 4096.
    pub fn ticks_per_rev(&self) -> u32 {
        self.ticks_per_rev.unwrap_or(Self::DEFAULT_TICKS_PER_REV)
    }
}
