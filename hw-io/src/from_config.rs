//! The simulated hardware of a scenario config: plant, GPS and encoder parameters.

use crate::plant::PlantParams;
use crate::sensors::encoder::EncoderParams;
use crate::sensors::gps::GpsParams;
use furrow_control::config::Config;

/// Plant parameters: the robot's geometry and limits, the plant section and its ground preset.
pub fn plant_params(cfg: &Config) -> PlantParams {
    let (sl, sr, g) = cfg.plant.slip();
    PlantParams {
        track_width_m: cfg.robot.track_width_m,
        wheel_radius_m: cfg.robot.wheel_radius_m,
        max_wheel_speed_mps: cfg.robot.max_wheel_speed_mps,
        max_wheel_accel_mps2: cfg.robot.max_wheel_accel_mps2,
        motor_time_constant_s: cfg.plant.motor_time_constant_s,
        substeps: cfg.plant.substeps,
        slip_ratio_left: sl,
        slip_ratio_right: sr,
        side_slip_gain_rad_per_mps2: g,
        wheel_radius_multiplier: cfg.plant.wheel_radius_multiplier,
        track_width_multiplier: cfg.plant.track_width_multiplier,
        ground_factor: 1.0,
    }
}

/// GPS receiver parameters of the `[gps]` section.
pub fn gps_params(cfg: &Config) -> GpsParams {
    let g = &cfg.gps;
    GpsParams {
        rate_hz: g.rate_hz,
        noise_sigma_m: g.noise_sigma_m,
        latency_s: g.latency_s,
        dropout_rate_per_min: g.dropout_rate_per_min,
        dropout_duration_s: g.dropout_duration_s,
    }
}

/// Encoder parameters: `[encoders]`, sampling at the control rate unless set.
pub fn encoder_params(cfg: &Config) -> EncoderParams {
    EncoderParams {
        rate_hz: cfg.encoders.rate_hz(cfg.sim.control_period_s),
        ticks_per_rev: cfg.encoders.ticks_per_rev(),
    }
}
