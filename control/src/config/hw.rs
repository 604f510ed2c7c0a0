//! `[hw]`: what hw-io drives — the simulated plant, or real devices on serial ports.
//!
//! ```toml
//! [hw]
//! kind = "serial"                      # "sim" (default): the built-in plant and sensors
//! [hw.gps]                             # an RTK receiver sending NMEA 0183
//! port = "/dev/serial/by-id/usb-u-blox_AG_-_www.u-blox.com_u-blox_GNSS_receiver-if00"
//! baud = 115200                        # or tcp = "192.168.1.20:2101", or udp = "0.0.0.0:10110"
//! origin = "config"                    # or "first_fix": the local frame's origin
//! [hw.motor]                           # an ODrive, ASCII protocol
//! port = "/dev/serial/by-id/usb-ODrive_Robotics_ODrive_3.6_...-if00"
//! ```

use serde::{Deserialize, Serialize};

use crate::error::Error;

/// What hw-io drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HwKind {
    /// The simulated plant, encoders and GPS (lockstep or real time).
    #[default]
    Sim,
    /// An NMEA receiver and a motor controller on serial ports (real time only).
    Serial,
}

/// Where the local east/north frame has its origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OriginMode {
    /// `gps.origin_lat_deg`, `gps.origin_lon_deg`, `gps.origin_alt_m`: the frame the
    /// reference path is drawn in.
    #[default]
    Config,
    /// The first fix of at least `estimator.min_fix_quality`: the robot starts at (0, 0).
    FirstFix,
}

/// `[hw.gps]`: the receiver. Exactly one of `port`, `tcp`, `udp`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsDeviceConfig {
    /// Serial device (a `/dev/serial/by-id/…` path survives re-enumeration).
    pub port: Option<String>,
    /// Baud rate of `port`.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// A TCP server streaming NMEA (`host:port`).
    pub tcp: Option<String>,
    /// A local address to receive NMEA datagrams on (`0.0.0.0:10110`).
    pub udp: Option<String>,
    #[serde(default)]
    pub origin: OriginMode,
    /// Below this speed (m/s) the course over ground is noise and is not used as heading.
    #[serde(default = "default_heading_min_speed")]
    pub heading_min_speed_mps: f64,
}

/// Motor-controller protocols.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MotorProtocol {
    /// ODrive ASCII protocol (firmware 0.5+), USB CDC or UART.
    #[default]
    Odrive,
}

/// `[hw.motor]`: the motor controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorDeviceConfig {
    #[serde(default)]
    pub protocol: MotorProtocol,
    /// Serial device.
    pub port: Option<String>,
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Axis of the left wheel (0 or 1).
    #[serde(default)]
    pub left_axis: u8,
    #[serde(default = "one_u8")]
    pub right_axis: u8,
    /// +1 or −1: direction of the left motor for a forward wheel turn.
    #[serde(default = "plus_one")]
    pub left_sign: f64,
    /// Usually −1: the right motor is mounted mirrored.
    #[serde(default = "minus_one")]
    pub right_sign: f64,
    /// Motor turns per wheel turn (1 for hub motors).
    #[serde(default = "plus_one")]
    pub gear_ratio: f64,
    /// How long hw-io waits for a reply (ms); a fraction of the control period.
    #[serde(default = "default_reply_timeout_ms")]
    pub reply_timeout_ms: f64,
    /// Checksummed requests and replies (`*cs`).
    #[serde(default = "super::yes")]
    pub checksums: bool,
    /// The controller's own watchdog (s): the wheels stop even if hw-io dies. 0 = leave it off.
    #[serde(default = "default_device_watchdog")]
    pub device_watchdog_s: f64,
}

/// `[hw]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct HwConfig {
    #[serde(default)]
    pub kind: HwKind,
    #[serde(default)]
    pub gps: GpsDeviceConfig,
    #[serde(default)]
    pub motor: MotorDeviceConfig,
}

fn default_baud() -> u32 {
    115_200
}
fn default_heading_min_speed() -> f64 {
    0.3
}
fn one_u8() -> u8 {
    1
}
fn plus_one() -> f64 {
    1.0
}
fn minus_one() -> f64 {
    -1.0
}
fn default_reply_timeout_ms() -> f64 {
    4.0
}
fn default_device_watchdog() -> f64 {
    0.5
}

impl Default for GpsDeviceConfig {
    fn default() -> Self {
        GpsDeviceConfig {
            port: None,
            baud: default_baud(),
            tcp: None,
            udp: None,
            origin: OriginMode::Config,
            heading_min_speed_mps: default_heading_min_speed(),
        }
    }
}

impl Default for MotorDeviceConfig {
    fn default() -> Self {
        MotorDeviceConfig {
            protocol: MotorProtocol::Odrive,
            port: None,
            baud: default_baud(),
            left_axis: 0,
            right_axis: 1,
            left_sign: 1.0,
            right_sign: -1.0,
            gear_ratio: 1.0,
            reply_timeout_ms: default_reply_timeout_ms(),
            checksums: true,
            device_watchdog_s: default_device_watchdog(),
        }
    }
}

/// Baud rates a serial port takes (termios), for a clear error instead of an open failure.
const BAUDS: [u32; 12] = [
    4800, 9600, 19_200, 38_400, 57_600, 115_200, 230_400, 460_800, 500_000, 921_600, 1_000_000,
    2_000_000,
];

impl HwConfig {
    /// Checks the device fields when `kind = "serial"` (the `sim` kind ignores them).
    /// `control_period_s` bounds the motor reply timeout.
    pub fn validate(&self, control_period_s: f64) -> Result<(), Error> {
        if self.kind != HwKind::Serial {
            return Ok(());
        }
        let g = &self.gps;
        let sources = [&g.port, &g.tcp, &g.udp]
            .iter()
            .filter(|s| s.as_ref().is_some_and(|s| !s.trim().is_empty()))
            .count();
        if sources != 1 {
            return Err(Error::invalid(format!(
                "hw.gps: set exactly one of port (a serial device), tcp (\"host:port\") or udp \
                 (\"0.0.0.0:port\"), got {sources}"
            )));
        }
        if g.port.is_some() && !BAUDS.contains(&g.baud) {
            return Err(Error::invalid(format!(
                "hw.gps.baud must be one of {BAUDS:?} (receivers default to 9600, 38400 or \
                 115200), got {}",
                g.baud
            )));
        }
        if !(g.heading_min_speed_mps.is_finite() && g.heading_min_speed_mps >= 0.0) {
            return Err(Error::invalid(format!(
                "hw.gps.heading_min_speed_mps must be >= 0, got {}",
                g.heading_min_speed_mps
            )));
        }
        let m = &self.motor;
        if m.port.as_ref().is_none_or(|p| p.trim().is_empty()) {
            return Err(Error::invalid(
                "hw.motor.port: the motor controller's serial device is needed with hw.kind = \
                 \"serial\" (e.g. /dev/serial/by-id/usb-ODrive_…-if00, or furrow emulate's DIR/motor)",
            ));
        }
        if !BAUDS.contains(&m.baud) {
            return Err(Error::invalid(format!(
                "hw.motor.baud must be one of {BAUDS:?} (ODrive UART default 115200), got {}",
                m.baud
            )));
        }
        if m.left_axis > 1 || m.right_axis > 1 || m.left_axis == m.right_axis {
            return Err(Error::invalid(format!(
                "hw.motor.left_axis and right_axis must be 0 and 1 in some order, got {} and {}",
                m.left_axis, m.right_axis
            )));
        }
        for (n, s) in [("left_sign", m.left_sign), ("right_sign", m.right_sign)] {
            if s != 1.0 && s != -1.0 {
                return Err(Error::invalid(format!(
                    "hw.motor.{n} must be 1 or -1, got {s}"
                )));
            }
        }
        if !(m.gear_ratio > 0.0 && m.gear_ratio.is_finite()) {
            return Err(Error::invalid(format!(
                "hw.motor.gear_ratio must be > 0 (motor turns per wheel turn), got {}",
                m.gear_ratio
            )));
        }
        // Two replies (one per axis) and a command must fit in one period.
        let max_ms = control_period_s * 1e3 / 2.5;
        if !(m.reply_timeout_ms > 0.0 && m.reply_timeout_ms <= max_ms) {
            return Err(Error::invalid(format!(
                "hw.motor.reply_timeout_ms must be in (0, {max_ms:.2}] (two replies must fit in \
                 one control period of {} s), got {}",
                control_period_s, m.reply_timeout_ms
            )));
        }
        if !(m.device_watchdog_s.is_finite() && m.device_watchdog_s >= 0.0) {
            return Err(Error::invalid(format!(
                "hw.motor.device_watchdog_s must be >= 0 (0 leaves the controller's watchdog \
                 off), got {}",
                m.device_watchdog_s
            )));
        }
        Ok(())
    }
}
