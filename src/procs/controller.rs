//! `furrow controller`: pose and reference in, command and tracking error out; a stop when the
//! pose goes stale.

use anyhow::Result;
use std::time::Duration;

use furrow_runtime::msg::{
    process, state, topic, CommandMsg, PoseMsg, ReferenceMsg, TrackingErrorMsg,
};
use furrow_runtime::node::ControllerNode;

use super::clock::ClockMode;
use super::common::{take_seq, Node, NodeArgs};

pub fn run(args: NodeArgs) -> Result<()> {
    let mut node = Node::start(&args, process::CONTROLLER)?;
    let pose_rx = node.bus.receiver::<PoseMsg>(topic::POSE)?;
    let ref_rx = node.bus.receiver::<ReferenceMsg>(topic::REFERENCE)?;
    let err_tx = node.bus.sender::<TrackingErrorMsg>(topic::TRACKING_ERROR)?;
    let cmd_tx = node.bus.sender::<CommandMsg>(topic::COMMAND)?;
    let timeout = match node.clock {
        // Simulated time never goes stale.
        ClockMode::Lockstep => f64::INFINITY,
        ClockMode::Realtime => node.cfg.runtime.pose_timeout_s,
    };
    let mut ctl = ControllerNode::new(&node.cfg, timeout).map_err(anyhow::Error::msg)?;
    // Logger reads the error; hw-io and logger the command.
    node.wait_connected(&[
        ("tracking_error", &|| err_tx.receivers(), 1),
        ("command", &|| cmd_tx.receivers(), 2),
    ])?;
    // Connect to every receiver now, before the first message (iceoryx2 connects lazily).
    err_tx.update_connections()?;
    cmd_tx.update_connections()?;

    let mut pending = None;
    let mut skipped = 0;
    let mut last: Option<(PoseMsg, ReferenceMsg)> = None;
    let mut stop_seq = u64::MAX / 2;
    loop {
        if node.bus.stop_requested() {
            return Ok(());
        }
        // The reference of a period follows its pose, so the pose is already queued.
        match node.wake.wait(&ref_rx, Duration::from_millis(20))? {
            Some(r) => {
                let Some(p) = take_seq(&pose_rx, &mut pending, r.seq, &mut skipped)? else {
                    continue;
                };
                let (e, c) = ctl.step(&p, &r, node.now(p.publish_ns));
                err_tx.send(&e)?;
                cmd_tx.send(&c)?;
                last = Some((p, r));
                node.status.periods += 1;
            }
            None => {
                // No pose for a while (estimator or reference down): keep commanding a stop so
                // hw-io ramps the wheels down instead of waiting for its own watchdog.
                if node.clock == ClockMode::Realtime {
                    if let Some((p, r)) = last {
                        let (_, mut c) = ctl.step(&p, &r, node.now(0));
                        c.seq = stop_seq;
                        stop_seq += 1;
                        cmd_tx.send(&c)?;
                    }
                }
            }
        }
        node.status.watchdog_fired = ctl.stale_poses;
        node.status.rejected = ctl.rejected;
        node.status.dropped = skipped;
        let stale = last.is_some_and(|(p, _)| {
            node.clock == ClockMode::Realtime
                && node.now(0).saturating_sub(p.valid_ns) as f64 * 1e-9
                    > node.cfg.runtime.pose_timeout_s
        });
        use furrow_runtime::msg::status_flags::{DEAD_RECKONING, POSE_STALE};
        node.status.flags = if stale { POSE_STALE } else { 0 }
            | if ctl.dead_reckoning {
                DEAD_RECKONING
            } else {
                0
            };
        let s = if node.status.flags != 0 {
            state::DEGRADED
        } else {
            state::RUNNING
        };
        node.set_state(s)?;
    }
}
