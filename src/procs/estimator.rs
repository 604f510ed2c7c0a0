//! `furrow estimator`: sensor messages in, one pose per control period out.

use anyhow::Result;

use furrow_runtime::config::HwKind;
use furrow_runtime::ipc::Receiver;
use furrow_runtime::msg::{process, topic, GpsFixMsg, PoseMsg, TickMsg, WheelsMsg};
use furrow_runtime::node::EstimatorNode;

use super::clock::ClockMode;
use super::common::{next, Node, NodeArgs};

/// What closes a period: the simulator's true pose, or real hardware's tick.
enum Closer {
    Truth(Receiver<PoseMsg>),
    Tick(Receiver<TickMsg>),
}

pub fn run(args: NodeArgs) -> Result<()> {
    let mut node = Node::start(&args, process::ESTIMATOR)?;
    let closer = match node.cfg.hw.kind {
        HwKind::Sim => Closer::Truth(node.bus.receiver::<PoseMsg>(topic::POSE_TRUTH)?),
        HwKind::Serial => Closer::Tick(node.bus.receiver::<TickMsg>(topic::TICK)?),
    };
    let wheels_rx = node.bus.receiver::<WheelsMsg>(topic::WHEELS)?;
    let gps_rx = node.bus.receiver::<GpsFixMsg>(topic::GPS)?;
    let pose_tx = node.bus.sender::<PoseMsg>(topic::POSE)?;
    let mut est = EstimatorNode::new(&node.cfg, node.origin_ns).map_err(anyhow::Error::msg)?;
    // Reference, controller and logger read the pose.
    node.wait_connected(&[("pose", &|| pose_tx.receivers(), 3)])?;
    // Connect to every receiver now, before the first message (iceoryx2 connects lazily).
    pose_tx.update_connections()?;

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
        node.status.rejected = est.rejected;
        node.status.flags = est.flags(valid_ns);
        let s = if node.status.flags != 0 {
            furrow_runtime::msg::state::DEGRADED
        } else {
            furrow_runtime::msg::state::RUNNING
        };
        node.set_state(s)?;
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
