//! Scripted field conditions applied to the simulated receiver and plant: one function for the
//! simulator and the emulator, so both make the same field of the same `[[events]]`.

use crate::error::Error;
use crate::plant::DiffDrivePlant;
use crate::sensors::gps::GpsSensor;
use furrow_control::config::Config;
use furrow_control::field_events::FieldConditions;

/// The largest receiver latency of the scenario (`gps.latency_s` and every event's), which the
/// receiver's delay line is sized for.
pub fn max_gps_latency_s(cfg: &Config) -> f64 {
    cfg.events
        .iter()
        .filter_map(|e| e.latency_s)
        .fold(cfg.gps.latency_s, f64::max)
}

/// Sets the receiver's quality, noise, stated σ (0: no GST), outage and latency and the
/// plant's slip to `c`. Draws nothing and keeps the plant's state. The values of a validated
/// config are never refused.
pub fn apply(
    c: &FieldConditions,
    gps: &mut GpsSensor,
    plant: &mut DiffDrivePlant,
) -> Result<(), Error> {
    gps.set_quality(c.quality.code() as u8);
    gps.set_noise_sigma(c.noise_sigma_m)?;
    gps.set_reported_sigma((c.gst_sigma_m > 0.0).then_some(c.gst_sigma_m))?;
    gps.set_outage(c.outage);
    gps.set_latency(c.latency_s)?;
    plant.set_slip(c.slip_left, c.slip_right, c.side_slip_gain_rad_per_mps2)
}
