//! The controller process's step: pose and reference in, the limited command and the
//! tracking error out.

use std::sync::Arc;

use crate::config::TimingKind;
use crate::controller::{AnyController, ControlInput, Controller, SlipEstimate};
use crate::geometry::{Pose2, RefPoint, Twist};
use crate::kinematics::{tracking_error, wheel_speeds, Limits, Priority};
use crate::msg::{CommandMsg, PoseMsg, ReferenceMsg, Stamped, TrackingErrorMsg};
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
}

impl ControllerNode {
    /// The scenario's law on its path and limits; a pose older than `pose_timeout_s` at the
    /// step's time commands a stop (infinite in lockstep, where time never goes stale).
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
        }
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
        let stale = now_ns.saturating_sub(pose.valid_ns) > self.pose_timeout_ns;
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
            let q = self.law.step(&input);
            // A law that returns NaN (it should not) commands a stop, never NaN wheels.
            if q.v.is_finite() && q.omega.is_finite() {
                q
            } else {
                Twist::default()
            }
        };
        // In time timing laws with an along-track term keep ω and give up v.
        let (cmd, saturated) = self
            .limits
            .apply_with(self.priority, requested, self.prev, self.dt);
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
