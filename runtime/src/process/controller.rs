//! `furrow controller`: pose and reference in, command and tracking error out; a stop when the
//! pose goes stale.

use std::time::Duration;

use furrow_control::msg::status_flags::{DEAD_RECKONING, POSE_STALE, SPEED_LIMITED};
use furrow_control::msg::{
    topic, CommandMsg, PoseMsg, Process, ReferenceMsg, Stamped, TrackingErrorMsg, STOP_SEQ,
};
use furrow_control::node::ControllerNode;

use super::node::{take_seq, Node, NodeOptions};
use crate::clock::ClockMode;
use crate::error::Result;

/// In real time: the last pose answered is older than `runtime.pose_timeout_s` (simulated time
/// never goes stale).
fn stale(node: &Node, last: Option<PoseMsg>) -> bool {
    let timeout = node.scenario.config.runtime.pose_timeout_s;
    last.is_some_and(|p| {
        node.clock == ClockMode::Realtime
            && node.now(0).saturating_sub(p.valid_ns) as f64 * 1e-9 > timeout
    })
}

/// Runs the controller process until a stop is requested.
pub fn run(opts: &NodeOptions) -> Result<()> {
    let mut node = Node::start(opts, Process::Controller)?;
    let pose_timeout_s = node.scenario.config.runtime.pose_timeout_s;
    let pose_rx = node.bus.receiver::<PoseMsg>(topic::POSE)?;
    let ref_rx = node.bus.receiver::<ReferenceMsg>(topic::REFERENCE)?;
    let err_tx = node.bus.sender::<TrackingErrorMsg>(topic::TRACKING_ERROR)?;
    let cmd_tx = node.bus.sender::<CommandMsg>(topic::COMMAND)?;
    let timeout = match node.clock {
        // Simulated time never goes stale.
        ClockMode::Lockstep => f64::INFINITY,
        ClockMode::Realtime => pose_timeout_s,
    };
    let mut ctl = ControllerNode::new(&node.scenario, timeout);
    // Logger reads the error; hw-io and logger the command.
    node.wait_connected(&[(&err_tx, 1), (&cmd_tx, 2)])?;

    let mut pending = None;
    let mut skipped = 0;
    // The last pose answered: its age says when the input went stale.
    let mut last: Option<PoseMsg> = None;
    let mut stop_seq = STOP_SEQ;
    // A restarted controller is handed what its predecessor left unread (up to the channel's
    // history) with the first reference. In real time only the newest is still of now: the
    // older ones would each be answered late, with a stop for a stale pose. In lockstep every
    // period is answered.
    let mut first = node.clock == ClockMode::Realtime;
    loop {
        if node.bus.stop_requested() {
            return Ok(());
        }
        // The reference of a period follows its pose, so the pose is already queued.
        match node.wake.wait(&ref_rx, Duration::from_millis(20))? {
            Some(mut r) => {
                if std::mem::take(&mut first) {
                    while let Some(newer) = ref_rx.try_recv()? {
                        skipped += 1;
                        r = newer;
                    }
                }
                let Some(p) = take_seq(&pose_rx, &mut pending, r.seq, &mut skipped)? else {
                    // In lockstep this period is not answered: say what is missing.
                    node.status.waiting_on = pose_rx.code();
                    continue;
                };
                node.status.waiting_on = 0;
                let (e, c) = ctl.step(&p, &r, node.now(p.publish_ns));
                err_tx.send(&e)?;
                cmd_tx.send(&c)?;
                last = Some(p);
                node.status.periods += 1;
                node.loop_started();
            }
            None => {
                if node.status.waiting_on == 0 {
                    node.status.waiting_on = ref_rx.code();
                }
                // No input for a while (estimator or reference down). Nothing is sent until
                // the pose is stale, so hw-io's command watchdog stops the wheels after
                // `command_timeout_s` (a command re-computed from old input would keep them
                // going); then zero commands keep them stopped, hw-io ramping the wheels down.
                if let (Some(p), true) = (last, stale(&node, last)) {
                    let mut c = CommandMsg::default();
                    c.stamp(stop_seq, p.valid_ns, node.now(0));
                    stop_seq += 1;
                    cmd_tx.send(&c)?;
                }
            }
        }
        node.status.watchdog_fired = ctl.stale_poses;
        node.status.rejected = ctl.rejected;
        node.status.dropped = skipped;
        let flags = if stale(&node, last) { POSE_STALE } else { 0 }
            | if ctl.dead_reckoning {
                DEAD_RECKONING
            } else {
                0
            }
            | if ctl.speed_limited { SPEED_LIMITED } else { 0 };
        node.set_flags(flags)?;
    }
}
