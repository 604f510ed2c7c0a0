//! The [`Hardware`] behind the hw-io process: the simulated robot or real devices, behind the
//! same messages, so hw-io has one loop for both.
//!
//! Each control period hw-io calls [`Hardware::sense`] at the period's start, publishes what
//! it returns, waits for the period's command and hands it, through the command watchdog, to
//! [`Hardware::actuate`].

use furrow_control::geometry::Twist;
use furrow_control::msg::{DeviceStatusMsg, GpsFixMsg, PoseMsg, WheelsMsg};

/// What the hardware produced at the start of one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensed {
    /// Wheel speeds (encoders, or the motor controller's feedback); `None` if none this period.
    pub wheels: Option<WheelsMsg>,
    /// The newest GPS fix since the last period.
    pub gps: Option<GpsFixMsg>,
    /// The simulator's true pose at the period's start (it closes the period); `None` on real
    /// devices, whose period is closed by a tick.
    pub truth: Option<PoseMsg>,
}

/// A robot's sensors and wheels, as hw-io drives them.
pub trait Hardware {
    /// The simulator: it has a ground truth, can wait for a simulated clock (lockstep) and has
    /// no devices to report on.
    fn simulated(&self) -> bool;

    /// Samples the sensors at the start of the current period; every message is published at
    /// `now_ns`, the run's clock (valid at its own measurement time).
    fn sense(&mut self, now_ns: u64) -> Sensed;

    /// Applies the period's command (after the command watchdog) and ends the period.
    /// `stopped`: the watchdog has fired, so devices get their emergency stop once the ramp
    /// is at zero.
    fn actuate(&mut self, cmd: Twist, stopped: bool);

    /// Faults of the devices now, bits of [`furrow_control::msg::status_flags`].
    fn flags(&self, _now_ns: u64) -> u32 {
        0
    }

    /// Devices whose port is not open now (unplugged, refused, never opened): bits
    /// `GPS_PORT_DOWN` and `MOTOR_PORT_DOWN` of [`furrow_control::msg::status_flags`].
    fn ports_down(&self) -> u32 {
        0
    }

    /// What the devices of `bits` (as [`Hardware::ports_down`]) are, for the operator:
    /// `the GPS receiver (hw.gps.port = /dev/ttyACM0)`.
    fn describe_ports(&self, _bits: u32) -> String {
        String::new()
    }

    /// The devices' counters, stamped `now_ns`; `None` without devices.
    fn device_status(&mut self, _now_ns: u64) -> Option<DeviceStatusMsg> {
        None
    }

    /// The last device error since the previous call, for the operator.
    fn take_error(&mut self) -> Option<String> {
        None
    }

    /// Just before period 0 (after every process has connected).
    fn start(&mut self) {}

    /// After the last period: stop the devices.
    fn shutdown(&mut self) {}
}
