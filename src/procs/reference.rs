//! `furrow reference`: a pose in, the reference robot for that period out.

use anyhow::Result;

use furrow_runtime::msg::{process, topic, PoseMsg, ReferenceMsg, Stamped};
use furrow_runtime::node::ReferenceNode;

use super::clock::ClockMode;
use super::common::{next, Node, NodeArgs};

pub fn run(args: NodeArgs) -> Result<()> {
    let mut node = Node::start(&args, process::REFERENCE)?;
    let pose_rx = node.bus.receiver::<PoseMsg>(topic::POSE)?;
    let ref_tx = node.bus.sender::<ReferenceMsg>(topic::REFERENCE)?;
    let mut gen = ReferenceNode::new(&node.cfg, node.origin_ns).map_err(anyhow::Error::msg)?;
    // Controller and logger read the reference.
    node.wait_connected(&[("reference", &|| ref_tx.receivers(), 2)])?;
    // Connect to every receiver now, before the first message (iceoryx2 connects lazily).
    ref_tx.update_connections()?;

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
        node.set_state(node.status.state)?;
    }
    Ok(())
}
