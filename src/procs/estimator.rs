//! `furrow estimator`: sensor messages in, one pose per control period out.

use anyhow::Result;

use furrow_runtime::msg::{process, topic, GpsFixMsg, PoseMsg, WheelsMsg};
use furrow_runtime::node::EstimatorNode;

use super::clock::ClockMode;
use super::common::{next, Node, NodeArgs};

pub fn run(args: NodeArgs) -> Result<()> {
    let mut node = Node::start(&args, process::ESTIMATOR)?;
    let truth_rx = node.bus.receiver::<PoseMsg>(topic::POSE_TRUTH)?;
    let wheels_rx = node.bus.receiver::<WheelsMsg>(topic::WHEELS)?;
    let gps_rx = node.bus.receiver::<GpsFixMsg>(topic::GPS)?;
    let pose_tx = node.bus.sender::<PoseMsg>(topic::POSE)?;
    let mut est = EstimatorNode::new(&node.cfg, node.origin_ns).map_err(anyhow::Error::msg)?;
    // Reference, controller and logger read the pose.
    node.wait_connected(&[("pose", &|| pose_tx.receivers(), 3)])?;
    // Connect to every receiver now, before the first message (iceoryx2 connects lazily).
    pose_tx.update_connections()?;

    // The true pose closes each period: the sensor messages before it are already queued.
    while let Some(truth) = next(&mut node, &truth_rx)? {
        while let Some(w) = wheels_rx.try_recv()? {
            est.on_wheels(&w);
        }
        while let Some(g) = gps_rx.try_recv()? {
            est.on_gps(&g);
        }
        let mut pose = est.pose(&truth);
        if node.clock == ClockMode::Realtime {
            pose.publish_ns = node.now(0);
        }
        pose_tx.send(&pose)?;
        node.status.periods += 1;
        node.status.rejected = est.rejected;
        node.status.flags = est.flags(truth.valid_ns);
        let s = if node.status.flags != 0 {
            furrow_runtime::msg::state::DEGRADED
        } else {
            furrow_runtime::msg::state::RUNNING
        };
        node.set_state(s)?;
    }
    Ok(())
}
