//! An emulated ODrive: the device side of [`crate::motor::odrive::protocol`], pure.
//!
//! Two axes that start idle, as a real ODrive without `startup_closed_loop_control`; a
//! velocity setpoint acts only in closed-loop state (`w axisN.requested_state 8`). The
//! watchdog behaves as the firmware's: when enabled, an axis that receives no `v` or `u`
//! within `config.watchdog_timeout` drops to idle with `AXIS_ERROR_WATCHDOG_TIMER_EXPIRED`
//! (0x800) latched until `sc` or `w axisN.error 0`.
//!
//! Replies follow the firmware: `f` → `"%f %f"`; `r` → the value; unknown property →
//! `invalid property`; unknown command → `unknown command`; bad arguments → `invalid command
//! format`; a request with a wrong checksum is ignored (no reply), one with a right checksum
//! gets its reply checksummed.

use crate::motor::odrive::protocol::{
    encode_reply, ProtocolError, Request, AXIS_STATE_CLOSED_LOOP, AXIS_STATE_IDLE,
};

/// `AXIS_ERROR_WATCHDOG_TIMER_EXPIRED` of firmware 0.5.
pub const AXIS_ERROR_WATCHDOG_TIMER_EXPIRED: u32 = 0x800;

/// One emulated axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// `current_state`.
    pub state: u8,
    /// `controller.input_vel` (turns/s).
    pub input_vel: f64,
    /// `error`.
    pub error: u32,
    /// `config.enable_watchdog`.
    pub watchdog_enabled: bool,
    /// `config.watchdog_timeout` (s).
    pub watchdog_timeout_s: f64,
    /// Time of the last watchdog feed (s).
    pub last_feed_s: f64,
}

impl Default for Axis {
    fn default() -> Self {
        Axis {
            state: AXIS_STATE_IDLE,
            input_vel: 0.0,
            error: 0,
            watchdog_enabled: false,
            watchdog_timeout_s: 0.0,
            last_feed_s: 0.0,
        }
    }
}

/// Counts of what the device received.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DeviceCounters {
    /// Requests understood.
    pub requests: u64,
    /// Velocity setpoints received.
    pub velocity_commands: u64,
    /// Lines ignored for a wrong checksum.
    pub bad_checksum: u64,
    /// Lines answered with an error message.
    pub rejected: u64,
    /// Watchdog expiries.
    pub watchdog_expiries: u64,
}

/// The emulated controller.
#[derive(Debug, Clone, Default)]
pub struct OdriveDevice {
    /// Axes 0 and 1.
    pub axes: [Axis; 2],
    /// `vbus_voltage` (V).
    pub bus_voltage_v: f64,
    /// What was received.
    pub counters: DeviceCounters,
}

impl OdriveDevice {
    /// Both axes idle, 24 V bus.
    pub fn new() -> Self {
        OdriveDevice {
            bus_voltage_v: 24.0,
            ..Default::default()
        }
    }

    /// The velocity each axis is actually driven at (turns/s): its setpoint in closed loop,
    /// otherwise 0.
    pub fn drive_turns_per_s(&self, axis: usize) -> f64 {
        match self.axes.get(axis) {
            Some(a) if a.state == AXIS_STATE_CLOSED_LOOP => a.input_vel,
            _ => 0.0,
        }
    }

    /// Applies the watchdog at time `now_s`.
    pub fn tick(&mut self, now_s: f64) {
        for a in &mut self.axes {
            if a.watchdog_enabled
                && a.state == AXIS_STATE_CLOSED_LOOP
                && now_s - a.last_feed_s > a.watchdog_timeout_s
            {
                a.state = AXIS_STATE_IDLE;
                a.input_vel = 0.0;
                a.error |= AXIS_ERROR_WATCHDOG_TIMER_EXPIRED;
                self.counters.watchdog_expiries += 1;
            }
        }
    }

    /// Handles one request line (terminator removed) at `now_s`; `feedback(axis)` gives
    /// `(pos turns, vel turns/s)`; any reply is appended to `out`.
    pub fn handle(
        &mut self,
        line: &str,
        now_s: f64,
        feedback: impl Fn(usize) -> (f64, f64),
        out: &mut String,
    ) {
        let (req, cs) = match Request::parse(line) {
            Ok(r) => r,
            Err(ProtocolError::BadChecksum) => {
                self.counters.bad_checksum += 1;
                return;
            }
            Err(ProtocolError::Empty) => return,
            Err(ProtocolError::UnknownCommand) => {
                self.counters.rejected += 1;
                return encode_reply("unknown command", false, out);
            }
            Err(_) => {
                self.counters.rejected += 1;
                return encode_reply("invalid command format", false, out);
            }
        };
        let axis_ok = |a: u8| (a as usize) < 2;
        match req {
            Request::Velocity {
                axis, turns_per_s, ..
            } if axis_ok(axis) => {
                let a = &mut self.axes[axis as usize];
                a.input_vel = turns_per_s;
                a.last_feed_s = now_s;
                self.counters.velocity_commands += 1;
            }
            Request::FeedWatchdog { axis } if axis_ok(axis) => {
                self.axes[axis as usize].last_feed_s = now_s;
            }
            Request::Feedback { axis } if axis_ok(axis) => {
                let (p, v) = feedback(axis as usize);
                encode_reply(&format!("{p:.6} {v:.6}"), cs, out);
            }
            Request::Read(p) => match self.read(p.as_str()) {
                Some(v) => encode_reply(&v, cs, out),
                None => {
                    self.counters.rejected += 1;
                    encode_reply("invalid property", cs, out);
                }
            },
            Request::Write(p, v) => {
                if !self.write(p.as_str(), v, now_s) {
                    self.counters.rejected += 1;
                    encode_reply("invalid property", cs, out);
                }
            }
            Request::ClearErrors => {
                for a in &mut self.axes {
                    a.error = 0;
                }
            }
            _ => {
                self.counters.rejected += 1;
                return encode_reply("invalid motor", cs, out);
            }
        }
        self.counters.requests += 1;
    }

    fn axis_prop<'p>(&self, p: &'p str) -> Option<(usize, &'p str)> {
        let rest = p.strip_prefix("axis")?;
        let (n, field) = rest.split_once('.')?;
        let n: usize = n.parse().ok()?;
        (n < 2).then_some((n, field))
    }

    fn read(&self, p: &str) -> Option<String> {
        if p == "vbus_voltage" {
            return Some(format!("{:.6}", self.bus_voltage_v));
        }
        let (n, field) = self.axis_prop(p)?;
        let a = &self.axes[n];
        Some(match field {
            "current_state" | "requested_state" => a.state.to_string(),
            "error" => a.error.to_string(),
            "controller.input_vel" => format!("{:.6}", a.input_vel),
            "config.enable_watchdog" => (a.watchdog_enabled as u8).to_string(),
            "config.watchdog_timeout" => format!("{:.6}", a.watchdog_timeout_s),
            _ => return None,
        })
    }

    fn write(&mut self, p: &str, v: f64, now_s: f64) -> bool {
        let Some((n, field)) = self.axis_prop(p) else {
            return false;
        };
        let a = &mut self.axes[n];
        match field {
            "requested_state" => {
                // Closed loop is refused while an error is latched, as on the device.
                if v == AXIS_STATE_CLOSED_LOOP as f64 && a.error == 0 {
                    a.state = AXIS_STATE_CLOSED_LOOP;
                    a.last_feed_s = now_s;
                } else if v == AXIS_STATE_IDLE as f64 {
                    a.state = AXIS_STATE_IDLE;
                    a.input_vel = 0.0;
                }
            }
            "error" => a.error = v.max(0.0).min(u32::MAX as f64) as u32,
            "controller.input_vel" => a.input_vel = v,
            "config.enable_watchdog" => {
                a.watchdog_enabled = v != 0.0;
                a.last_feed_s = now_s;
            }
            "config.watchdog_timeout" => a.watchdog_timeout_s = v.max(0.0),
            _ => return false,
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(dev: &mut OdriveDevice, lines: &[&str], t: f64) -> String {
        let mut out = String::new();
        for l in lines {
            dev.handle(l, t, |a| (a as f64 + 0.5, -1.25), &mut out);
        }
        out
    }

    #[test]
    fn velocity_acts_only_in_closed_loop() {
        let mut d = OdriveDevice::new();
        run(&mut d, &["v 0 2.5 0"], 0.0);
        assert_eq!(d.drive_turns_per_s(0), 0.0);
        run(&mut d, &["w axis0.requested_state 8", "v 0 2.5 0"], 0.0);
        assert_eq!(d.drive_turns_per_s(0), 2.5);
        assert_eq!(run(&mut d, &["r axis0.current_state"], 0.0), "8\r\n");
        run(&mut d, &["w axis0.requested_state 1"], 0.0);
        assert_eq!(d.drive_turns_per_s(0), 0.0);
    }

    #[test]
    fn replies_and_errors() {
        let mut d = OdriveDevice::new();
        assert_eq!(run(&mut d, &["f 1"], 0.0), "1.500000 -1.250000\r\n");
        assert_eq!(run(&mut d, &["f 1*118"], 0.0), ""); // wrong checksum: ignored
        assert_eq!(d.counters.bad_checksum, 1);
        assert_eq!(run(&mut d, &["zz"], 0.0), "unknown command\r\n");
        assert_eq!(run(&mut d, &["r nothing"], 0.0), "invalid property\r\n");
        assert_eq!(run(&mut d, &["f 7"], 0.0), "invalid motor\r\n");
    }

    #[test]
    fn watchdog_stops_and_latches() {
        let mut d = OdriveDevice::new();
        run(
            &mut d,
            &[
                "w axis1.config.watchdog_timeout 0.5",
                "w axis1.config.enable_watchdog 1",
                "w axis1.requested_state 8",
                "v 1 3 0",
            ],
            10.0,
        );
        d.tick(10.4);
        assert_eq!(d.drive_turns_per_s(1), 3.0);
        d.tick(10.6); // 0.6 s > 0.5 s since the last feed
        assert_eq!(d.drive_turns_per_s(1), 0.0);
        assert_eq!(d.axes[1].error, AXIS_ERROR_WATCHDOG_TIMER_EXPIRED);
        // Closed loop refused until the error is cleared.
        run(&mut d, &["w axis1.requested_state 8"], 11.0);
        assert_eq!(d.axes[1].state, AXIS_STATE_IDLE);
        run(&mut d, &["sc", "w axis1.requested_state 8"], 11.0);
        assert_eq!(d.axes[1].state, AXIS_STATE_CLOSED_LOOP);
    }
}
