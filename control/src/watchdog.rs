//! The wheel-command watchdog of the hardware side (as ros2_control's `cmd_vel_timeout`).
//!
//! hw-io applies the newest command while it is fresh. When no valid command has arrived for
//! `timeout`, the watchdog fires and ramps both wheels to zero within the acceleration limit
//! (a stop, not a lurch: `|Δv_wheel| ≤ a_max·dt` per period), and the robot stays stopped until a
//! command *published after the watchdog fired* arrives, so a stale sample still sitting in a
//! buffer cannot restart the wheels. The first fresh commands after a stop are reached by the
//! same ramp, from the speed the wheels have, not applied at once: a command computed before the
//! stop (or a stop command that brakes from an older speed) must not make the wheels jump.
//! Non-finite commands are rejected and counted, never applied.
//! Pure and allocation-free; the process around it supplies the clock.

use crate::geometry::Twist;
use crate::kinematics::{twist_from_wheels, wheel_speeds};
use crate::msg::{CommandMsg, Stamped};

/// What the watchdog is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WatchdogState {
    /// No command yet: wheels held at zero.
    Waiting,
    /// Applying fresh commands.
    Running,
    /// Fired: ramping down or stopped, waiting for a fresh command.
    Stopped,
}

/// Command timeout and stop ramp.
#[derive(Debug, Clone)]
pub struct CommandWatchdog {
    timeout_ns: u64,
    track_width: f64,
    /// Wheel deceleration for the stop ramp (m/s²); `None` = stop at once.
    max_wheel_accel: Option<f64>,
    last: Option<CommandMsg>,
    last_arrival_ns: u64,
    fired_at_ns: Option<u64>,
    applied: Twist,
    state: WatchdogState,
    /// After a stop: ramping toward the commands until the wheels reach them.
    recovering: bool,
    /// Held by [`CommandWatchdog::hold`].
    held: bool,
    /// Times the watchdog fired.
    pub fired: u64,
    /// Commands rejected for NaN or infinite fields.
    pub rejected_non_finite: u64,
    /// Commands rejected as published before the watchdog fired.
    pub rejected_stale: u64,
}

impl CommandWatchdog {
    /// A watchdog with `timeout_s` (the config's `command_timeout_s`, default 0.2 s).
    pub fn new(timeout_s: f64, track_width: f64, max_wheel_accel: Option<f64>) -> Self {
        CommandWatchdog {
            timeout_ns: (timeout_s.max(0.0) * 1e9) as u64,
            track_width,
            max_wheel_accel,
            last: None,
            last_arrival_ns: 0,
            fired_at_ns: None,
            applied: Twist::default(),
            state: WatchdogState::Waiting,
            recovering: false,
            held: false,
            fired: 0,
            rejected_non_finite: 0,
            rejected_stale: 0,
        }
    }

    /// Offers a received command at time `now_ns`; returns whether it was accepted.
    pub fn on_command(&mut self, cmd: &CommandMsg, now_ns: u64) -> bool {
        if !cmd.is_finite() {
            self.rejected_non_finite += 1;
            return false;
        }
        if let Some(fired) = self.fired_at_ns {
            if self.held || cmd.publish_ns() <= fired {
                self.rejected_stale += 1;
                return false;
            }
            self.fired_at_ns = None;
            self.recovering = true;
        }
        self.last = Some(*cmd);
        self.last_arrival_ns = now_ns;
        self.state = WatchdogState::Running;
        true
    }

    /// Holds the wheels while `hold` (a device is gone), called every period at its start: the
    /// ramp to zero starts at once, with no timeout waited for, every command is refused, and
    /// afterwards only a command published after the start of the last held period restarts
    /// them, through the ramp.
    pub fn hold(&mut self, hold: bool, now_ns: u64) {
        if hold {
            if !self.held && self.state == WatchdogState::Running {
                self.state = WatchdogState::Stopped;
                self.fired += 1;
            }
            self.fired_at_ns = Some(now_ns);
        }
        self.held = hold;
    }

    /// Hands the wheels to another command source at `now_ns`, timed out after `timeout_s`:
    /// the previous source's commands (published up to now) are refused from here on, the
    /// wheels ramp to zero until the new source's first command, and then ramp up to it. Not
    /// counted as a firing: nothing went stale.
    pub fn switch_source(&mut self, timeout_s: f64, now_ns: u64) {
        self.timeout_ns = (timeout_s.max(0.0) * 1e9) as u64;
        if self.state == WatchdogState::Running {
            self.state = WatchdogState::Stopped;
        }
        self.fired_at_ns = Some(now_ns);
    }

    /// The twist to apply for the period starting at `now_ns`, of length `dt` (s).
    pub fn output(&mut self, now_ns: u64, dt: f64) -> (Twist, WatchdogState) {
        if self.state == WatchdogState::Running
            && now_ns.saturating_sub(self.last_arrival_ns) > self.timeout_ns
        {
            self.state = WatchdogState::Stopped;
            self.fired_at_ns = Some(now_ns);
            self.fired += 1;
        }
        self.applied = match (self.state, self.last) {
            (WatchdogState::Running, Some(c)) => {
                let target = Twist {
                    v: c.v,
                    omega: c.omega,
                };
                if self.recovering {
                    let (next, reached) = self.ramp_toward(target, dt);
                    self.recovering = !reached;
                    next
                } else {
                    target
                }
            }
            _ => self.ramp_toward(Twist::default(), dt).0,
        };
        (self.applied, self.state)
    }

    /// One period of the ramp: each wheel moves toward `target`'s by at most `a_max·dt`;
    /// true when both got there.
    fn ramp_toward(&self, target: Twist, dt: f64) -> (Twist, bool) {
        let Some(a) = self.max_wheel_accel else {
            return (target, true);
        };
        let d = a * dt.max(0.0);
        let (l, r) = wheel_speeds(self.applied, self.track_width);
        let (tl, tr) = wheel_speeds(target, self.track_width);
        let reached = (tl - l).abs() <= d && (tr - r).abs() <= d;
        if reached {
            return (target, true);
        }
        let step = |w: f64, t: f64| w + (t - w).clamp(-d, d);
        (
            twist_from_wheels(step(l, tl), step(r, tr), self.track_width),
            false,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(v: f64, omega: f64, publish_ns: u64) -> CommandMsg {
        CommandMsg {
            v,
            omega,
            publish_ns,
            valid_ns: publish_ns,
            ..Default::default()
        }
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn stops_within_timeout_plus_ramp_and_resumes_only_on_fresh_commands() {
        // 0.2 s timeout, 2 m/s² ramp, 10 ms periods; driving straight at 1 m/s.
        let mut w = CommandWatchdog::new(0.2, 0.6, Some(2.0));
        assert_eq!(w.output(0, 0.01).1, WatchdogState::Waiting);
        assert!(w.on_command(&cmd(1.0, 0.0, 0), 0));
        let mut t = 0;
        let mut zero_at = None;
        while t <= 2_000 * MS {
            let (tw, _) = w.output(t, 0.01);
            if tw.v == 0.0 && zero_at.is_none() {
                zero_at = Some(t);
            }
            t += 10 * MS;
        }
        // Fires at the first period more than 200 ms after the last command (t = 210 ms), then
        // 1 m/s at 2 m/s² takes 0.5 s: 50 periods of 0.02 m/s, zero at 210 + 490 = 700 ms.
        assert_eq!(w.fired, 1);
        assert_eq!(zero_at, Some(700 * MS));
        // A stale command (published before the watchdog fired) does not restart the wheels.
        assert!(!w.on_command(&cmd(1.0, 0.0, 100 * MS), t));
        assert_eq!(w.rejected_stale, 1);
        assert_eq!(w.output(t, 0.01).0, Twist::default());
        // A fresh one does, through the ramp from standstill: 0.5 m/s straight at 2 m/s² is
        // 25 periods of 0.02 m/s on each wheel, then the commands apply as they come.
        let mut speeds = Vec::new();
        for i in 0..26 {
            let now = t + i * 10 * MS;
            assert!(w.on_command(&cmd(0.5, 0.0, now), now));
            let (tw, st) = w.output(now, 0.01);
            assert_eq!(st, WatchdogState::Running);
            speeds.push(tw.v);
        }
        for (i, v) in speeds.iter().enumerate() {
            let want = (0.02 * (i + 1) as f64).min(0.5);
            assert!((v - want).abs() < 1e-12, "period {i}: {v} vs {want}");
        }
        assert!(w.on_command(&cmd(0.7, 0.1, t + 260 * MS), t + 260 * MS));
        assert_eq!(w.output(t + 260 * MS, 0.01).0, Twist { v: 0.7, omega: 0.1 });
    }

    #[test]
    fn ramp_keeps_each_wheel_within_the_acceleration_limit_in_a_turn() {
        let mut w = CommandWatchdog::new(0.05, 0.5, Some(1.0));
        w.on_command(&cmd(1.0, 1.0, 0), 0);
        let mut prev = wheel_speeds(w.output(0, 0.01).0, 0.5);
        for k in 1..300u64 {
            let now = k * 10 * MS;
            let cur = wheel_speeds(w.output(now, 0.01).0, 0.5);
            assert!(
                (cur.0 - prev.0).abs() <= 0.01 + 1e-12 && (cur.1 - prev.1).abs() <= 0.01 + 1e-12
            );
            prev = cur;
        }
        assert_eq!(prev, (0.0, 0.0));
    }

    #[test]
    fn a_hold_stops_at_once_and_only_commands_after_it_restart() {
        // Driving at 1 m/s with a fresh command 1 ms into every period; held from 100 ms to
        // 300 ms (a device gone, then back).
        let mut w = CommandWatchdog::new(0.2, 0.6, Some(2.0));
        let mut applied = Vec::new();
        for k in 0..100u64 {
            let now = k * 10 * MS;
            w.hold((10..=30).contains(&k), now);
            w.on_command(&cmd(1.0, 0.0, now + MS), now + MS);
            applied.push(w.output(now, 0.01).0.v);
        }
        assert_eq!(w.fired, 1, "one stop, however many periods it lasted");
        // From the trip the ramp goes down 0.02 m/s per period, with the command timeout not
        // waited for; every command of the hold is refused.
        assert_eq!(applied[9], 1.0);
        for (i, &v) in applied[10..=30].iter().enumerate() {
            let want = 1.0 - 0.02 * (i + 1) as f64;
            assert!((v - want).abs() < 1e-12, "period {}: {v} vs {want}", 10 + i);
        }
        // Period 31's command is the first after the hold: back up by the ramp.
        assert!((applied[31] - (applied[30] + 0.02)).abs() < 1e-12);
        assert_eq!(w.rejected_stale, 21);
        assert_eq!(applied[99], 1.0);
    }

    #[test]
    fn a_switched_source_refuses_the_old_ramps_down_and_times_out_on_its_own_timeout() {
        // 0.2 s timeout, 2 m/s² ramp, 10 ms periods: the controller drives at 1 m/s; at
        // period 10 teleop takes over with a 0.5 s timeout; its first command (0.5 m/s) comes
        // at period 20 and its last at period 40.
        let mut w = CommandWatchdog::new(0.2, 0.6, Some(2.0));
        let mut applied = Vec::new();
        for k in 0..120u64 {
            let now = k * 10 * MS;
            if k < 10 {
                assert!(w.on_command(&cmd(1.0, 0.0, now), now));
            }
            if k == 10 {
                w.switch_source(0.5, now);
                // The controller's command in flight, published before the switch: refused.
                assert!(!w.on_command(&cmd(1.0, 0.0, now - 5 * MS), now));
            }
            if (20..=40).contains(&k) {
                assert!(w.on_command(&cmd(0.5, 0.0, now + MS), now + MS));
            }
            applied.push(w.output(now, 0.01));
        }
        // Down by a_max·dt = 0.02 m/s per period from the switch, with no timeout waited for;
        // from period 20 toward teleop's 0.5 m/s by the same ramp, reached at period 34.
        assert_eq!(applied[9].0.v, 1.0);
        for (k, (tw, _)) in applied.iter().enumerate().take(35).skip(10) {
            let want = (1.0 - 0.02 * (k - 9) as f64).max(0.5);
            assert!((tw.v - want).abs() < 1e-12, "period {k}");
        }
        assert_eq!(applied[40].0.v, 0.5);
        assert_eq!(w.rejected_stale, 1);
        // The last command arrived at 0.401 s and the timeout is now 0.5 s: still running at
        // period 90 (0.9 s), stopped at period 91; only that stop counts as a firing.
        assert_eq!(applied[90].1, WatchdogState::Running);
        assert_eq!(applied[91].1, WatchdogState::Stopped);
        assert_eq!(w.fired, 1);
    }

    #[test]
    fn non_finite_commands_are_rejected_and_counted() {
        let mut w = CommandWatchdog::new(0.2, 0.6, None);
        assert!(!w.on_command(&cmd(f64::NAN, 0.0, 1), 1));
        assert!(!w.on_command(&cmd(0.0, f64::INFINITY, 2), 2));
        assert_eq!(w.rejected_non_finite, 2);
        assert_eq!(
            w.output(3, 0.01),
            (Twist::default(), WatchdogState::Waiting)
        );
    }
}
