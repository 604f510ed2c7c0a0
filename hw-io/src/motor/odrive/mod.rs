//! ODrive motor controller over its ASCII protocol: [`protocol`] (pure) and [`OdriveDriver`].
//!
//! Wheel ↔ motor: `motor_turns = sign · gear · wheel_angle / 2π`, where `gear` is motor turns
//! per wheel turn (1 for hub motors) and `sign` is −1 for a motor mounted mirrored (usually
//! one side of a differential drive).
//!
//! Request/reply matching: ODrive replies carry no request id, so before each request the
//! driver discards whatever is pending (a reply that arrived after its timeout) and counts it;
//! with checksums on (the default), a reply corrupted on the wire is rejected, not misread.

pub mod protocol;

#[cfg(test)]
mod fuzz;

use super::{Error, MotorCounters, MotorDriver, MotorHealth, WheelFeedback};
use crate::serial::{Backoff, Connector, LineCounters, LineLink, LinkStatus};
use protocol::{
    parse_feedback, parse_value, Property, ProtocolError, Request, AXIS_STATE_CLOSED_LOOP,
    AXIS_STATE_IDLE,
};
use std::f64::consts::TAU;
use std::time::Duration;

/// How the robot's wheels are wired to the ODrive.
#[derive(Debug, Clone, PartialEq)]
pub struct OdriveConfig {
    /// Axis of the left wheel (0 or 1).
    pub left_axis: u8,
    /// Axis of the right wheel.
    pub right_axis: u8,
    /// +1 or −1: direction of the left motor for a forward wheel turn.
    pub left_sign: f64,
    /// +1 or −1 for the right motor.
    pub right_sign: f64,
    /// Motor turns per wheel turn (> 0).
    pub gear_ratio: f64,
    /// Wheel radius (m, > 0).
    pub wheel_radius_m: f64,
    /// How long to wait for a reply.
    pub reply_timeout: Duration,
    /// Send `*cs` checksums and require them on replies.
    pub checksums: bool,
    /// Arm the ODrive watchdog on [`MotorDriver::enable`]: the axis stops by itself when no
    /// command or `u` arrives within this time (s). `None` leaves it as configured.
    pub watchdog_timeout_s: Option<f64>,
}

impl OdriveConfig {
    /// Axis 0 left, axis 1 right mounted mirrored (−1), direct drive, 50 ms replies,
    /// checksums, 0.5 s device watchdog.
    pub fn new(wheel_radius_m: f64) -> Self {
        OdriveConfig {
            left_axis: 0,
            right_axis: 1,
            left_sign: 1.0,
            right_sign: -1.0,
            gear_ratio: 1.0,
            wheel_radius_m,
            reply_timeout: Duration::from_millis(50),
            checksums: true,
            watchdog_timeout_s: Some(0.5),
        }
    }

    /// Checks every field; the error names it.
    ///
    /// ```
    /// use furrow_hw_io::motor::odrive::OdriveConfig;
    /// let c = OdriveConfig { gear_ratio: 0.0, ..OdriveConfig::new(0.2) };
    /// assert_eq!(c.validate().unwrap_err().to_string(), "odrive.gear_ratio must be > 0 and finite, got 0");
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        if self.left_axis == self.right_axis {
            return Err(Error::Param(format!(
                "odrive: left_axis and right_axis must differ, both are {}",
                self.left_axis
            )));
        }
        for (n, s) in [
            ("left_sign", self.left_sign),
            ("right_sign", self.right_sign),
        ] {
            if s != 1.0 && s != -1.0 {
                return Err(Error::Param(format!("odrive.{n} must be 1 or -1, got {s}")));
            }
        }
        for (n, x) in [
            ("gear_ratio", self.gear_ratio),
            ("wheel_radius_m", self.wheel_radius_m),
        ] {
            if !(x > 0.0 && x.is_finite()) {
                return Err(Error::Param(format!(
                    "odrive.{n} must be > 0 and finite, got {x}"
                )));
            }
        }
        if self.reply_timeout.is_zero() {
            return Err(Error::Param("odrive.reply_timeout must be > 0".into()));
        }
        if let Some(w) = self.watchdog_timeout_s {
            if !(w > 0.0 && w.is_finite()) {
                return Err(Error::Param(format!(
                    "odrive.watchdog_timeout_s must be > 0 and finite, got {w}"
                )));
            }
        }
        Ok(())
    }

    /// Motor turns/s for a wheel speed (rad/s) on `side` (0 left, 1 right).
    pub fn motor_turns_per_s(&self, side: usize, wheel_radps: f64) -> f64 {
        self.sign(side) * self.gear_ratio * wheel_radps / TAU
    }

    /// Wheel rad (or rad/s) for motor turns (or turns/s) on `side`.
    pub fn wheel_rad(&self, side: usize, motor_turns: f64) -> f64 {
        self.sign(side) * motor_turns * TAU / self.gear_ratio
    }

    fn sign(&self, side: usize) -> f64 {
        if side == 0 {
            self.left_sign
        } else {
            self.right_sign
        }
    }

    fn axis(&self, side: usize) -> u8 {
        if side == 0 {
            self.left_axis
        } else {
            self.right_axis
        }
    }
}

/// An ODrive driving the two wheels, over any [`Connector`] (normally a serial port).
pub struct OdriveDriver<C: Connector> {
    link: LineLink<C>,
    cfg: OdriveConfig,
    counters: MotorCounters,
    buf: String,
}

impl<C: Connector> OdriveDriver<C> {
    /// A driver; the port is opened on first use and reopened with `backoff`.
    pub fn new(connector: C, backoff: Backoff, cfg: OdriveConfig) -> Result<Self, Error> {
        cfg.validate()?;
        Ok(OdriveDriver {
            link: LineLink::new(connector, backoff),
            cfg,
            counters: MotorCounters::default(),
            buf: String::with_capacity(128),
        })
    }

    /// The wiring.
    pub fn config(&self) -> &OdriveConfig {
        &self.cfg
    }

    /// Whether the port is open, and its counters, without copying the last error (for a
    /// check every control period).
    pub fn link_state(&self) -> (bool, crate::serial::LinkCounters) {
        self.link.link_state()
    }

    /// Line-level counters of the replies (garbage, over-long).
    pub fn line_counters(&self) -> LineCounters {
        self.link.line_counters()
    }

    fn send(&mut self, reqs: &[Request]) -> Result<(), Error> {
        self.buf.clear();
        for r in reqs {
            r.encode(self.cfg.checksums, &mut self.buf);
        }
        self.link
            .write(self.buf.as_bytes())
            .map_err(|e| Error::Link(format!("ODrive: {e}")))
    }

    /// Sends one request and waits for its one-line reply.
    fn ask(&mut self, req: Request) -> Result<crate::serial::TextLine, Error> {
        self.counters.stale_lines += self.link.discard_input() as u64;
        self.send(&[req])?;
        match self.link.read_line(self.cfg.reply_timeout) {
            Some(l) => Ok(l),
            None => Err(self.timeout(req)),
        }
    }

    /// Counts a reply timeout; the error says what to check.
    fn timeout(&mut self, req: Request) -> Error {
        self.counters.reply_timeouts += 1;
        let st = self.link.link_status();
        Error::Timeout(format!(
            "ODrive: no reply to {req:?} within {} ms{}; check the baud rate, that the device is \
             an ODrive (firmware 0.5+) and that its ASCII protocol is enabled on this interface",
            self.cfg.reply_timeout.as_millis(),
            st.last_error.map(|e| format!(" ({e})")).unwrap_or_default()
        ))
    }

    fn protocol_error(&mut self, req: &str, line: &str, e: ProtocolError) -> Error {
        if e == ProtocolError::DeviceError {
            self.counters.device_errors += 1;
        } else {
            self.counters.bad_replies += 1;
        }
        Error::Protocol(format!("ODrive: reply {line:?} to {req}: {e}"))
    }

    fn read_number(&mut self, prop: &str) -> Result<f64, Error> {
        let p = Property::new(prop)
            .ok_or_else(|| Error::Protocol(format!("ODrive: bad property name {prop:?}")))?;
        let line = self.ask(Request::Read(p))?;
        parse_value(line.as_str(), self.cfg.checksums)
            .map_err(|e| self.protocol_error(&format!("r {prop}"), line.as_str(), e))
    }

    fn write_prop(&mut self, prop: &str, value: f64) -> Result<(), Error> {
        let p = Property::new(prop)
            .ok_or_else(|| Error::Protocol(format!("ODrive: bad property name {prop:?}")))?;
        self.send(&[Request::Write(p, value)])
    }

    /// Both wheels' feedback in one round trip: the two requests go in one write and the
    /// ODrive answers them in order (half the latency of two `ask`s on a USB or pty link).
    fn feedback_both(&mut self) -> Result<[protocol::Feedback; 2], Error> {
        self.counters.stale_lines += self.link.discard_input() as u64;
        let reqs = [0, 1].map(|side| Request::Feedback {
            axis: self.cfg.axis(side),
        });
        self.send(&reqs)?;
        let deadline = std::time::Instant::now() + self.cfg.reply_timeout;
        let mut out = [protocol::Feedback {
            pos_turns: 0.0,
            vel_turns_per_s: 0.0,
        }; 2];
        for (side, req) in reqs.into_iter().enumerate() {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let Some(line) = self.link.read_line(left) else {
                return Err(self.timeout(req));
            };
            let axis = self.cfg.axis(side);
            out[side] = parse_feedback(line.as_str(), self.cfg.checksums)
                .map_err(|e| self.protocol_error(&format!("f {axis}"), line.as_str(), e))?;
        }
        Ok(out)
    }
}

impl<C: Connector> MotorDriver for OdriveDriver<C> {
    fn enable(&mut self) -> Result<(), Error> {
        for side in 0..2 {
            let a = self.cfg.axis(side);
            self.send(&[Request::ClearErrors])?;
            if let Some(w) = self.cfg.watchdog_timeout_s {
                self.write_prop(&format!("axis{a}.config.watchdog_timeout"), w)?;
                self.send(&[Request::FeedWatchdog { axis: a }])?;
                self.write_prop(&format!("axis{a}.config.enable_watchdog"), 1.0)?;
            }
            self.send(&[Request::Velocity {
                axis: a,
                turns_per_s: 0.0,
                torque_ff: 0.0,
            }])?;
            self.write_prop(
                &format!("axis{a}.requested_state"),
                AXIS_STATE_CLOSED_LOOP as f64,
            )?;
        }
        for side in 0..2 {
            let a = self.cfg.axis(side);
            let state = self.read_number(&format!("axis{a}.current_state"))?;
            if state != AXIS_STATE_CLOSED_LOOP as f64 {
                let err = self
                    .read_number(&format!("axis{a}.error"))
                    .unwrap_or(f64::NAN);
                return Err(Error::State(format!(
                    "ODrive axis{a} did not enter closed-loop control (current_state {state}, \
                     axis error {err}): check that the motor and encoder are calibrated \
                     (pre_calibrated), the motor supply is on, and no error is latched"
                )));
            }
        }
        Ok(())
    }

    fn set_wheel_speeds_radps(&mut self, left: f64, right: f64) -> Result<(), Error> {
        let mut w = [left, right];
        for x in &mut w {
            if !x.is_finite() {
                self.counters.non_finite_commands += 1;
                *x = 0.0;
            }
        }
        let reqs = [0, 1].map(|side| Request::Velocity {
            axis: self.cfg.axis(side),
            turns_per_s: self.cfg.motor_turns_per_s(side, w[side]),
            torque_ff: 0.0,
        });
        self.send(&reqs)?;
        self.counters.commands += 1;
        Ok(())
    }

    fn wheel_radius_m(&self) -> f64 {
        self.cfg.wheel_radius_m
    }

    fn read_feedback(&mut self) -> Result<WheelFeedback, Error> {
        let [l, r] = self.feedback_both()?;
        self.counters.feedback_ok += 1;
        Ok(WheelFeedback {
            left_angle_rad: self.cfg.wheel_rad(0, l.pos_turns),
            right_angle_rad: self.cfg.wheel_rad(1, r.pos_turns),
            left_speed_radps: self.cfg.wheel_rad(0, l.vel_turns_per_s),
            right_speed_radps: self.cfg.wheel_rad(1, r.vel_turns_per_s),
        })
    }

    fn stop(&mut self) -> Result<(), Error> {
        self.counters.stops += 1;
        let mut reqs = [Request::ClearErrors; 4];
        for (side, pair) in reqs.chunks_mut(2).enumerate() {
            let axis = self.cfg.axis(side);
            let idle = Property::new(&format!("axis{axis}.requested_state"))
                .ok_or_else(|| Error::Protocol(format!("ODrive: no property for axis {axis}")))?;
            pair[0] = Request::Velocity {
                axis,
                turns_per_s: 0.0,
                torque_ff: 0.0,
            };
            pair[1] = Request::Write(idle, AXIS_STATE_IDLE as f64);
        }
        // Both zero speeds go out before the idles, in one write.
        self.send(&[reqs[0], reqs[2], reqs[1], reqs[3]])
    }

    fn feed_watchdog(&mut self) -> Result<(), Error> {
        let (a, b) = (self.cfg.left_axis, self.cfg.right_axis);
        self.send(&[
            Request::FeedWatchdog { axis: a },
            Request::FeedWatchdog { axis: b },
        ])
    }

    fn health(&mut self) -> Result<MotorHealth, Error> {
        let bus_voltage_v = self.read_number("vbus_voltage")?;
        let mut axis_errors = [0u32; 2];
        let mut closed_loop = true;
        for (side, err) in axis_errors.iter_mut().enumerate() {
            let a = self.cfg.axis(side);
            let e = self.read_number(&format!("axis{a}.error"))?;
            *err = e.max(0.0).min(u32::MAX as f64) as u32;
            let s = self.read_number(&format!("axis{a}.current_state"))?;
            closed_loop &= s == AXIS_STATE_CLOSED_LOOP as f64;
        }
        Ok(MotorHealth {
            bus_voltage_v,
            axis_errors,
            closed_loop,
        })
    }

    fn counters(&self) -> MotorCounters {
        self.counters
    }

    fn link_status(&self) -> LinkStatus {
        self.link.link_status()
    }
}
