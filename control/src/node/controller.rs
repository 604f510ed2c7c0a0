//! The controller process's step: pose and reference in, the limited command and the
//! tracking error out.

use std::sync::Arc;

use crate::config::{Config, ControllerConfig, TimingKind};
use crate::controller::{pivot, AnyController, ControlInput, Controller, SlipEstimate};
use crate::error::Error;
use crate::geometry::{Pose2, RefPoint, Twist};
use crate::kinematics::{tracking_error, wheel_speeds, Limits, Priority};
use crate::msg::{
    param_source, segment, CommandMsg, ParamMsg, PoseMsg, ReferenceMsg, Stamped, TrackingErrorMsg,
};
use crate::params;
use crate::reference::{cross_track, Path};
use crate::scenario::Scenario;

/// Control law, limits and the last applied command of one run.
pub struct ControllerNode {
    law: AnyController,
    limits: Limits,
    path: Arc<dyn Path>,
    prev: Twist,
    dt: f64,
    /// Pose older than this (ns) at `now` makes the controller command a stop.
    pose_timeout_ns: u64,
    /// Dead reckoning longer than this (s) makes the controller command a stop.
    max_dead_reckoning_s: f64,
    /// Steps where the pose was stale and a stop was commanded.
    pub stale_poses: u64,
    /// Steps where the pose had been dead-reckoned too long and a stop was commanded.
    pub dead_reckoning_stops: u64,
    /// The last step stopped for dead reckoning.
    pub dead_reckoning: bool,
    /// Inputs rejected for non-finite fields (a stop is commanded instead).
    pub rejected: u64,
    /// The reference's nominal speed (m/s), against which a slowed reference is told.
    nominal_speed: f64,
    /// What the limits keep: the law's choice in time timing; the curvature in path timing,
    /// where there is no schedule to give up (`x_e ≈ 0`) and the reference is already slowed
    /// to fit the wheels.
    priority: Priority,
    /// The last step ran on a reference slowed for the wheel limits, or the limits took
    /// speed from the law's `v` to keep its ω (`status_flags::SPEED_LIMITED`).
    pub speed_limited: bool,
    /// Steps with [`Self::speed_limited`] set.
    pub speed_limited_steps: u64,
    /// The law's config, from which a gain change builds the law again.
    controller: ControllerConfig,
    /// Whether the pose timeout applies (real time) and so can be changed.
    pose_timeout_applies: bool,
    /// `[[params]]`: (first period, parameter, value), in order, and the next one due.
    scripted: Vec<(u64, u32, f64)>,
    next_scripted: usize,
    /// Changes applied since the process last took them ([`Self::take_applied`]), to publish
    /// on `/params`; room for the scripted ones and [`LIVE_PER_PERIOD`] live ones is reserved.
    applied: Vec<ParamMsg>,
    param_seq: u64,
}

/// Live changes one period takes at most; more wait for the next period (the live view
/// sends one per parameter set, so a flood is spread over periods, never allocated for).
pub const LIVE_PER_PERIOD: usize = 16;

/// `[[params]]` as (first period, parameter, value), in time order: a change at `at_s` takes
/// effect from the first period at or after it.
fn scripted(cfg: &Config) -> Vec<(u64, u32, f64)> {
    let dt = cfg.sim.control_period_s;
    let mut out: Vec<(u64, u32, f64)> = cfg
        .params
        .iter()
        .flat_map(|p| {
            // The period of `at_s`, not one later for a rounding of at_s / dt.
            let period = ((p.at_s / dt) * (1.0 - 1e-12)).ceil() as u64;
            p.set
                .iter()
                .filter_map(move |(name, &v)| Some((period, params::id(name)?, v)))
        })
        .collect();
    out.sort_by_key(|&(period, _, _)| period);
    out
}

fn scripted_count(cfg: &Config) -> usize {
    cfg.params.iter().map(|p| p.set.len()).sum()
}

impl ControllerNode {
    /// The scenario's law on its path and limits; a pose published more than
    /// `pose_timeout_s` before the step's time commands a stop (infinite in lockstep, where
    /// time never goes stale).
    pub fn new(scenario: &Scenario, pose_timeout_s: f64) -> Self {
        let cfg = &scenario.config;
        ControllerNode {
            law: scenario.law.clone(),
            limits: scenario.limits,
            path: Arc::clone(&scenario.path),
            prev: Twist::default(),
            dt: cfg.sim.control_period_s,
            pose_timeout_ns: (pose_timeout_s.max(0.0) * 1e9) as u64,
            max_dead_reckoning_s: cfg.runtime.max_dead_reckoning_s,
            stale_poses: 0,
            dead_reckoning_stops: 0,
            dead_reckoning: false,
            rejected: 0,
            nominal_speed: cfg.reference.speed_mps,
            priority: match cfg.reference.timing {
                TimingKind::Time => scenario.law.limit_priority(),
                TimingKind::Path => Priority::Curvature,
            },
            speed_limited: false,
            speed_limited_steps: 0,
            controller: cfg.controller.clone(),
            pose_timeout_applies: pose_timeout_s.is_finite(),
            scripted: scripted(cfg),
            next_scripted: 0,
            applied: Vec::with_capacity(scripted_count(cfg) + LIVE_PER_PERIOD),
            param_seq: 0,
        }
    }

    /// Applies parameter `param` = `value` ([`crate::params`]), asked for at `asked_ns`, from
    /// period `pose` on: the
    /// law built again with the new gain (its internal state starts afresh), or the new
    /// timeout. A change the law refuses is refused whole, with the config's message. The
    /// change is queued for [`Self::take_applied`] when there is room ([`LIVE_PER_PERIOD`]).
    pub fn set_param(
        &mut self,
        param: u32,
        value: f64,
        source: u32,
        asked_ns: u64,
        pose: &PoseMsg,
    ) -> Result<(), Error> {
        let name = params::name(param)
            .ok_or_else(|| Error::invalid(format!("no parameter number {param}")))?;
        if let Some(c) = params::with_gain(&self.controller, name, value) {
            self.law = AnyController::from_config(&c)?;
            self.controller = c;
        } else {
            // As `[runtime]` validates it (> 0, infinity allowed: never), with a static message:
            // a scripted change is applied inside the step.
            if !(value > 0.0) {
                return Err(Error::Rejected("a timeout must be > 0 s"));
            }
            match name {
                "runtime.pose_timeout_s" if self.pose_timeout_applies => {
                    self.pose_timeout_ns = (value * 1e9) as u64
                }
                "runtime.pose_timeout_s" => {}
                _ => self.max_dead_reckoning_s = value,
            }
        }
        if self.applied.len() < self.applied.capacity() {
            self.applied.push(ParamMsg {
                seq: self.param_seq,
                valid_ns: pose.valid_ns,
                publish_ns: pose.publish_ns,
                value,
                asked_ns,
                param,
                source,
            });
        }
        self.param_seq += 1;
        Ok(())
    }

    /// The changes applied since the last call, in order, for `/params`.
    pub fn take_applied(&mut self) -> std::vec::Drain<'_, ParamMsg> {
        self.applied.drain(..)
    }

    /// The pose timeout in force (ns): the config's, or the last change to it.
    pub fn pose_timeout_ns(&self) -> u64 {
        self.pose_timeout_ns
    }

    /// Whether another live change fits in this period's queue: [`LIVE_PER_PERIOD`] of them
    /// (taken before the step), so the room kept for the scripted ones stays theirs.
    pub fn takes_live(&self) -> bool {
        self.applied.len() < LIVE_PER_PERIOD
    }

    /// One period: the command for `pose` against `reference`, published at `now_ns`.
    /// A stale, dead-reckoned-too-long or non-finite input commands a stop (ramped by the
    /// acceleration limit).
    pub fn step(
        &mut self,
        pose: &PoseMsg,
        reference: &ReferenceMsg,
        now_ns: u64,
    ) -> (TrackingErrorMsg, CommandMsg) {
        while let Some(&(period, param, value)) = self.scripted.get(self.next_scripted) {
            if pose.seq < period {
                break;
            }
            self.next_scripted += 1;
            // `[[params]]` was validated with the config: a refusal cannot happen here.
            let _ = self.set_param(param, value, param_source::SCRIPTED, pose.valid_ns, pose);
        }
        let p = Pose2 {
            x: pose.x,
            y: pose.y,
            theta: pose.theta,
        };
        let r = RefPoint {
            pose: Pose2 {
                x: reference.x,
                y: reference.y,
                theta: reference.theta,
            },
            v: reference.v,
            omega: reference.omega,
            s: reference.s,
            curvature: reference.curvature,
        };
        let e = tracking_error(p, r.pose);
        let path_s = reference.robot_s;
        let ct = cross_track(self.path.as_ref(), p.x, p.y, path_s);
        let finite = pose.is_finite() && reference.is_finite();
        // The pose's age since it was published, both on the run's clock: its `valid_ns` is
        // the period's nominal time, which a slewed or stepped wall clock drifts from.
        let stale = now_ns.saturating_sub(pose.publish_ns) > self.pose_timeout_ns;
        self.dead_reckoning = false;
        let requested = if !finite {
            self.rejected += 1;
            Twist::default()
        } else if stale {
            self.stale_poses += 1;
            Twist::default()
        } else if pose.fix_age_s > self.max_dead_reckoning_s {
            self.dead_reckoning_stops += 1;
            self.dead_reckoning = true;
            Twist::default()
        } else {
            let input = ControlInput {
                pose: p,
                reference: r,
                error: e,
                path: self.path.as_ref(),
                path_s,
                cross_track: ct,
                dt: self.dt,
                track_width: self.limits.track_width,
                slip: SlipEstimate {
                    left: pose.slip_left,
                    right: pose.slip_right,
                    side_slip_gain: pose.side_slip_gain,
                },
            };
            // At a pivot the robot turns on the spot, whatever the law.
            let q = if reference.segment == segment::PIVOT {
                pivot::command(p, &r)
            } else {
                self.law.step(&input)
            };
            // A law that returns NaN (it should not) commands a stop, never NaN wheels.
            if q.v.is_finite() && q.omega.is_finite() {
                q
            } else {
                Twist::default()
            }
        };
        // In time timing laws with an along-track term keep ω and give up v. A stop brakes
        // along the current arc instead: keeping ω = 0 first would speed the inner wheel up.
        let stop = requested == Twist::default();
        let priority = if stop {
            Priority::Curvature
        } else {
            self.priority
        };
        let (cmd, saturated) = self
            .limits
            .apply_with(priority, requested, self.prev, self.dt);
        self.prev = cmd;
        let (vl, vr) = wheel_speeds(cmd, self.limits.track_width);
        let err = TrackingErrorMsg {
            seq: pose.seq,
            valid_ns: pose.valid_ns,
            publish_ns: now_ns,
            x_e: e.x_e,
            y_e: e.y_e,
            theta_e: e.theta_e,
            position_error: e.x_e.hypot(e.y_e),
            cross_track: ct,
            path_s,
        };
        let cmd_msg = CommandMsg {
            seq: pose.seq,
            valid_ns: pose.valid_ns,
            publish_ns: now_ns,
            v: cmd.v,
            omega: cmd.omega,
            v_left: vl,
            v_right: vr,
            v_requested: requested.v,
            omega_requested: requested.omega,
            saturated,
        };
        self.speed_limited = reference.is_slowed(self.nominal_speed) || cmd_msg.speed_given_up();
        self.speed_limited_steps += u64::from(self.speed_limited);
        (err, cmd_msg)
    }
}

#[cfg(test)]
mod tests {
    //! The controller's safety paths: each bad input commands a stop, ramped down within the
    //! wheels' acceleration limit, and is counted.
    use super::*;

    /// field-circle-7m: 0.6 m track, 2 m/s² per wheel, 0.01 s period.
    fn node(pose_timeout_s: f64) -> (ControllerNode, Scenario) {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../configs/field-circle-7m.toml"
        ))
        .unwrap();
        let s = Scenario::from_str(&text, "field", std::path::Path::new("."), &[]).unwrap();
        (ControllerNode::new(&s, pose_timeout_s), s)
    }

    /// On the reference (7, 0) heading north at 1 m/s, stamped `ns`.
    fn inputs(ns: u64) -> (PoseMsg, ReferenceMsg) {
        let pose = PoseMsg {
            valid_ns: ns,
            publish_ns: ns,
            x: 7.0,
            theta: std::f64::consts::FRAC_PI_2,
            v: 1.0,
            ..Default::default()
        };
        let reference = ReferenceMsg {
            valid_ns: ns,
            x: 7.0,
            theta: std::f64::consts::FRAC_PI_2,
            v: 1.0,
            omega: 1.0 / 7.0,
            curvature: 1.0 / 7.0,
            ..Default::default()
        };
        (pose, reference)
    }

    /// Runs 200 good periods (up to speed), then `bad` for 100 periods; returns the last good
    /// command and the commands of the bad periods.
    fn stop_after(
        node: &mut ControllerNode,
        bad: impl Fn(u64) -> (PoseMsg, ReferenceMsg, u64),
    ) -> (CommandMsg, Vec<CommandMsg>) {
        let mut last = CommandMsg::default();
        for k in 0..200u64 {
            let ns = k * 10_000_000;
            let (p, r) = inputs(ns);
            last = node.step(&p, &r, ns).1;
        }
        let bad = (200..300u64)
            .map(|k| {
                let (p, r, now) = bad(k * 10_000_000);
                node.step(&p, &r, now).1
            })
            .collect();
        (last, bad)
    }

    /// The stop from 1 m/s on the 7 m circle, the outer wheel at 1·(1 + 0.3/7) = 1.043 m/s:
    /// each period each wheel slows by at most what 2 m/s² allow (0.02 m/s per 0.01 s), never
    /// speeds up or reverses, and both stand after ⌈1.043/0.02⌉ = 53 periods.
    fn assert_ramped_stop(from: &CommandMsg, c: &[CommandMsg]) {
        assert!(from.v > 0.99, "not cruising before the fault: {from:?}");
        let mut prev = (from.v_left, from.v_right);
        for (i, m) in c.iter().enumerate() {
            for (p, x) in [(prev.0, m.v_left), (prev.1, m.v_right)] {
                // Braking: no wheel speeds up or reverses (to rounding: the wheel speeds are
                // derived from the ramped v and ω), none slows by more than the limit.
                assert!(
                    x >= -1e-12 && x <= p + 1e-12 && p - x <= 0.02 + 1e-9,
                    "period {i}: {p} -> {x}"
                );
            }
            prev = (m.v_left, m.v_right);
        }
        let still = |m: &CommandMsg| m.v_left.abs() <= 1e-12 && m.v_right.abs() <= 1e-12;
        let stopped = c.iter().position(still);
        assert!(stopped.is_some_and(|i| i <= 53), "stopped at {stopped:?}");
        assert!(c[stopped.unwrap()..].iter().all(still));
    }

    #[test]
    fn a_stale_pose_commands_a_ramped_stop() {
        let (mut n, _) = node(0.3);
        // The pose stops at 2 s; the controller keeps running on its clock.
        let frozen = inputs(1_990_000_000);
        let (_, c) = stop_after(&mut n, |now| (frozen.0, frozen.1, now));
        // Stale from 2.30 s on (more than 0.3 s after the pose): 30 periods at speed, then the
        // stop.
        let stale_from = c.iter().position(|m| m.v < 0.99).unwrap();
        assert_eq!(stale_from, 30, "{:?}", &c[..35]);
        assert_ramped_stop(&c[stale_from - 1], &c[stale_from..]);
        assert_eq!(n.stale_poses, 100 - 30);
    }

    #[test]
    fn non_finite_inputs_command_a_ramped_stop_and_are_counted() {
        for which in ["pose.x", "pose.theta", "reference.x", "reference.v"] {
            let (mut n, _) = node(f64::INFINITY);
            let (last, c) = stop_after(&mut n, |ns| {
                let (mut p, mut r) = inputs(ns);
                match which {
                    "pose.x" => p.x = f64::NAN,
                    "pose.theta" => p.theta = f64::INFINITY,
                    "reference.x" => r.x = f64::NAN,
                    _ => r.v = f64::NEG_INFINITY,
                }
                (p, r, ns)
            });
            assert_ramped_stop(&last, &c);
            assert_eq!(n.rejected, 100, "{which}");
        }
    }

    #[test]
    fn too_long_dead_reckoning_commands_a_ramped_stop() {
        // field-circle-7m allows 1 s of dead reckoning (runtime.max_dead_reckoning_s).
        let (mut n, _) = node(f64::INFINITY);
        let (last, c) = stop_after(&mut n, |ns| {
            let (mut p, r) = inputs(ns);
            p.fix_age_s = 1.01;
            (p, r, ns)
        });
        assert_ramped_stop(&last, &c);
        assert!(n.dead_reckoning && n.dead_reckoning_stops == 100);
    }
}
