//! Motor output: the [`MotorDriver`] trait and its ODrive implementation.
//!
//! A differential-drive robot has two driven wheels; hw-io commands their angular speeds
//! (eq. 2 of Xue, Dong & Yan 2018: `v_l = v − ω·b/2`, `v_r = v + ω·b/2`, divided by the
//! wheel radius) and reads back their angles and speeds for odometry. A driver hides the
//! controller's protocol, axis numbering, mounting direction and gear ratio: everything in
//! this trait is in wheel terms, positive forwards.
//!
//! Safety: [`MotorDriver::stop`] is the emergency stop (speed 0, then the axes idle) and is
//! what hw-io's command watchdog sends; [`MotorDriver::enable`] can also arm the controller's
//! own watchdog, so that the wheels stop even if this process dies.
//!
//! The implementation is [`odrive::OdriveDriver`], the ODrive ASCII protocol over a serial
//! link. Why ODrive: its protocol is documented, plain text over USB CDC or a UART (easy to
//! inspect with a terminal and to emulate), widely used on hobby and field robots with hub or
//! geared BLDC motors, and it has what this trait needs: velocity commands in physical units,
//! position+velocity feedback in one request, a device-side watchdog, bus voltage and error
//! codes. (Roboteq's serial commands were the other candidate; they use raw RPM/counts with
//! per-controller scaling, and their query replies need more state to parse.)

pub mod odrive;

use crate::error::Error;
use crate::serial::LinkStatus;

/// Wheel angles and speeds read from the controller (wheel terms, positive forwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelFeedback {
    /// Cumulative left wheel angle (rad) since the controller's encoder origin.
    pub left_angle_rad: f64,
    /// Cumulative right wheel angle (rad).
    pub right_angle_rad: f64,
    /// Left wheel angular speed (rad/s).
    pub left_speed_radps: f64,
    /// Right wheel angular speed (rad/s).
    pub right_speed_radps: f64,
}

impl WheelFeedback {
    /// Wheel surface speeds `r·ω` (m/s), left and right.
    pub fn surface_speeds_mps(&self, wheel_radius_m: f64) -> (f64, f64) {
        (
            self.left_speed_radps * wheel_radius_m,
            self.right_speed_radps * wheel_radius_m,
        )
    }
}

/// The controller's health, read on request.
#[derive(Debug, Clone, PartialEq)]
pub struct MotorHealth {
    /// DC bus voltage (V): a falling battery, or 0 when the motor supply is off.
    pub bus_voltage_v: f64,
    /// Error code of the left and right axes (0 = none; the controller's bit field).
    pub axis_errors: [u32; 2],
    /// Whether both axes are in closed-loop control.
    pub closed_loop: bool,
}

/// Counters of a driver's traffic, for the status channel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MotorCounters {
    /// Speed commands sent (one per `set_wheel_speeds_*` call that reached the link).
    pub commands: u64,
    /// Commands with a non-finite speed, replaced by 0 (stop).
    pub non_finite_commands: u64,
    /// Feedback readings that succeeded (both wheels).
    pub feedback_ok: u64,
    /// Requests whose reply did not come within the reply timeout.
    pub reply_timeouts: u64,
    /// Replies that did not parse (garbage, wrong checksum, wrong field count).
    pub bad_replies: u64,
    /// Replies in which the device reported an error (`unknown command`, …).
    pub device_errors: u64,
    /// Lines that arrived unrequested or late and were discarded before a request.
    pub stale_lines: u64,
    /// Emergency stops sent.
    pub stops: u64,
}

/// A two-wheel motor controller.
pub trait MotorDriver {
    /// Puts both wheels under speed control (and arms the device watchdog if configured).
    fn enable(&mut self) -> Result<(), Error>;

    /// Commands wheel angular speeds (rad/s, positive forwards). A non-finite value is sent
    /// as 0 and counted.
    fn set_wheel_speeds_radps(&mut self, left: f64, right: f64) -> Result<(), Error>;

    /// Wheel radius (m) used by [`set_wheel_speeds_mps`](Self::set_wheel_speeds_mps).
    fn wheel_radius_m(&self) -> f64;

    /// Commands wheel surface speeds (m/s): `ω = v / r`.
    fn set_wheel_speeds_mps(&mut self, left: f64, right: f64) -> Result<(), Error> {
        let r = self.wheel_radius_m();
        self.set_wheel_speeds_radps(left / r, right / r)
    }

    /// Reads both wheels' angle and speed.
    fn read_feedback(&mut self) -> Result<WheelFeedback, Error>;

    /// Emergency stop: zero speed, then both axes idle (no torque). Sent by the watchdog.
    fn stop(&mut self) -> Result<(), Error>;

    /// Feeds the device watchdog without changing the setpoint.
    fn feed_watchdog(&mut self) -> Result<(), Error>;

    /// Reads bus voltage, axis errors and states.
    fn health(&mut self) -> Result<MotorHealth, Error>;

    /// Traffic counters.
    fn counters(&self) -> MotorCounters;

    /// The transport's state and counters (reopens, timeouts, garbage lines are in
    /// [`LinkStatus::counters`] and the driver's line counters).
    fn link_status(&self) -> LinkStatus;
}
