//! `furrow reference`: a pose in, the reference robot for that period out.

use furrow_control::msg::{topic, PoseMsg, Process, ReferenceMsg, Stamped};
use furrow_control::node::ReferenceNode;

use super::node::{next, Node, NodeOptions};
use crate::clock::ClockMode;
use crate::error::Result;

/// Runs the reference process until a stop is requested.
pub fn run(opts: &NodeOptions) -> Result<()> {
    let mut node = Node::start(opts, Process::Reference)?;
    let pose_rx = node.bus.receiver::<PoseMsg>(topic::POSE)?;
    let ref_tx = node.bus.sender::<ReferenceMsg>(topic::REFERENCE)?;
    let mut gen = ReferenceNode::new(&node.scenario, node.origin_ns)?;
    // Controller and logger read the reference.
    node.wait_connected(&[(&ref_tx, 2)])?;

    while let Some(pose) = next(&mut node, &pose_rx)? {
        if !pose.is_finite() {
            node.status.rejected += 1;
            continue;
        }
        let mut r = gen.step(&pose);
        if node.clock == ClockMode::Realtime {
            r.publish_ns = node.now(0);
        }
        ref_tx.send(&r)?;
        node.status.periods += 1;
        node.loop_started();
        node.set_state(node.status.state)?;
    }
    Ok(())
}
