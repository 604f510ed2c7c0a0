//! `furrow estimator`: sensor messages in, one pose per control period out.

use furrow_control::config::HwKind;
use furrow_control::msg::{topic, GpsFixMsg, PoseMsg, Process, TickMsg, WheelsMsg};
use furrow_control::node::EstimatorNode;

use super::node::{next, Node, NodeOptions};
use crate::clock::ClockMode;
use crate::error::Result;
use crate::ipc::Receiver;

/// What closes a period: the simulator's true pose, or real hardware's tick.
enum Closer {
    Truth(Receiver<PoseMsg>),
    Tick(Receiver<TickMsg>),
}

/// Runs the estimator process until a stop is requested.
pub fn run(opts: &NodeOptions) -> Result<()> {
    let mut node = Node::start(opts, Process::Estimator)?;
    let closer = match node.scenario.config.hw.kind {
        HwKind::Sim => Closer::Truth(node.bus.receiver::<PoseMsg>(topic::POSE_TRUTH)?),
        HwKind::Serial => Closer::Tick(node.bus.receiver::<TickMsg>(topic::TICK)?),
    };
    let wheels_rx = node.bus.receiver::<WheelsMsg>(topic::WHEELS)?;
    let gps_rx = node.bus.receiver::<GpsFixMsg>(topic::GPS)?;
    let pose_tx = node.bus.sender::<PoseMsg>(topic::POSE)?;
    let mut est = match &opts.resume_pose {
        Some(last) => EstimatorNode::resume(&node.scenario.config, node.origin_ns, last)?,
        None => EstimatorNode::new(&node.scenario.config, node.origin_ns)?,
    };
    // Reference, controller and logger read the pose.
    node.wait_connected(&[(&pose_tx, 3)])?;

    // The closing message of each period follows its sensor messages, already queued.
    loop {
        let (mut pose, valid_ns) = match &closer {
            Closer::Truth(rx) => {
                let Some(truth) = next(&mut node, rx)? else {
                    return Ok(());
                };
                drain(&mut est, &wheels_rx, &gps_rx)?;
                (est.pose(&truth), truth.valid_ns)
            }
            Closer::Tick(rx) => {
                let Some(tick) = next(&mut node, rx)? else {
                    return Ok(());
                };
                drain(&mut est, &wheels_rx, &gps_rx)?;
                (est.pose_for_tick(&tick), tick.valid_ns)
            }
        };
        if node.clock == ClockMode::Realtime {
            pose.publish_ns = node.now(0);
        }
        pose_tx.send(&pose)?;
        node.status.periods += 1;
        node.loop_started();
        node.status.rejected = est.rejected;
        node.set_flags(est.flags(valid_ns))?;
    }
}

fn drain(
    est: &mut EstimatorNode,
    wheels_rx: &Receiver<WheelsMsg>,
    gps_rx: &Receiver<GpsFixMsg>,
) -> Result<()> {
    while let Some(w) = wheels_rx.try_recv()? {
        est.on_wheels(&w);
    }
    while let Some(g) = gps_rx.try_recv()? {
        est.on_gps(&g);
    }
    Ok(())
}
