//! `[gps]`: the (simulated) RTK receiver and the WGS84 origin of the local frame.

use serde::{Deserialize, Serialize};

use crate::error::{check, finite, non_negative, positive, Error};

/// `[gps]`: the RTK receiver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsConfig {
    #[serde(default = "super::yes")]
    pub enabled: bool,
    #[serde(default = "default_gps_rate")]
    pub rate_hz: f64,
    /// 1-σ noise per horizontal axis (m).
    #[serde(default = "default_gps_sigma")]
    pub noise_sigma_m: f64,
    #[serde(default)]
    pub latency_s: f64,
    #[serde(default)]
    pub dropout_rate_per_min: f64,
    #[serde(default)]
    pub dropout_duration_s: f64,
    /// WGS84 origin of the local east/north frame.
    #[serde(default = "default_lat")]
    pub origin_lat_deg: f64,
    #[serde(default = "default_lon")]
    pub origin_lon_deg: f64,
    #[serde(default)]
    pub origin_alt_m: f64,
}

fn default_gps_rate() -> f64 {
    5.0
}
fn default_gps_sigma() -> f64 {
    0.02
}
fn default_lat() -> f64 {
    // Nanjing Agricultural University, where the paper's field test ran.
    32.0201
}
fn default_lon() -> f64 {
    118.8503
}

impl Default for GpsConfig {
    fn default() -> Self {
        GpsConfig {
            enabled: true,
            rate_hz: default_gps_rate(),
            noise_sigma_m: default_gps_sigma(),
            latency_s: 0.0,
            dropout_rate_per_min: 0.0,
            dropout_duration_s: 0.0,
            origin_lat_deg: default_lat(),
            origin_lon_deg: default_lon(),
            origin_alt_m: 0.0,
        }
    }
}

impl GpsConfig {
    /// Checks the receiver model and the origin.
    pub fn validate(&self) -> Result<(), Error> {
        positive("gps.rate_hz", self.rate_hz)?;
        non_negative("gps.noise_sigma_m", self.noise_sigma_m)?;
        non_negative("gps.latency_s", self.latency_s)?;
        non_negative("gps.dropout_rate_per_min", self.dropout_rate_per_min)?;
        non_negative("gps.dropout_duration_s", self.dropout_duration_s)?;
        check(
            self.origin_lat_deg.abs() <= 89.0,
            "gps.origin_lat_deg",
            "within ±89°",
            self.origin_lat_deg,
        )?;
        check(
            self.origin_lon_deg.abs() <= 180.0,
            "gps.origin_lon_deg",
            "within ±180°",
            self.origin_lon_deg,
        )?;
        finite("gps.origin_alt_m", self.origin_alt_m)?;
        Ok(())
    }
}
