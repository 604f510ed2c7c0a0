//! `furrow ros2-bridge`: the robot on ROS 2, over DDS (ros2-client on RustDDS, pure Rust, no
//! ROS install), in a process of its own.
//!
//! It publishes, from the bus, with ROS 2's names and types (the conversions of
//! `furrow_log::ros2`, the same as `furrow export --ros2`):
//!
//! | ROS 2 topic | type | from |
//! | --- | --- | --- |
//! | `/odom` | `nav_msgs/msg/Odometry` | `/pose` |
//! | `/fix` | `sensor_msgs/msg/NavSatFix` | `/gps` |
//! | `/tf` | `tf2_msgs/msg/TFMessage` | `/pose` (`odom → base_link`) |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` | `map → odom`, once, transient-local |
//! | `/furrow/tracking_error` | `furrow_msgs/msg/TrackingError` | `/tracking_error` |
//!
//! With `[ros2] teleop = true` it also takes `/cmd_vel` (`geometry_msgs/msg/Twist`) onto
//! `/command/teleop` (the newest of each poll, stamped when it was sent, none older than the
//! teleop timeout) and `/furrow/command_source` (`std_msgs/msg/String`, `"controller"` or
//! `"teleop"`) onto `/command/source`; hw-io holds teleop's commands to the wheels' speed limit
//! and applies them through the same watchdog as the controller's when teleop is its source.
//!
//! Nothing here can slow the robot: it is one more subscriber of the bus, which overwrites
//! the oldest message of a receiver that falls behind (counted here as lost). Writers are
//! reliable and keep the last 10 samples, so a slow DDS reader costs them nothing; readers
//! are best-effort, so that they match every writer. On SIGTERM it prints its counts and
//! stops.

pub mod teleop;

use std::time::Duration;

use furrow_control::msg::TrackingErrorMsg;
use furrow_control::msg::{topic, CommandMsg, CommandSourceMsg, GpsFixMsg, PoseMsg, Stamped};
use furrow_control::Scenario;
use furrow_log::ros2::{self as conv, msgs};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions as RosNodeOptions,
    Publisher, QosProfile, Subscription,
};

use super::node::{NodeOptions, SeqGaps};
use crate::clock::realtime_ns;
use crate::error::{Error, Result};
use crate::ipc::{Bus, Receiver, Sender, ZeroCopySend};

/// Its iceoryx2 node role.
pub const ROLE: &str = "ros2-bridge";
/// Sleep between two polls when nothing came: a teleop command waits at most this long more.
const IDLE: Duration = Duration::from_millis(1);
/// Samples taken from one DDS reader in one poll, at most: the rest wait for the next.
const TAKE_PER_POLL: usize = 256;

/// A ROS 2 error as the bridge's, with what it was doing.
fn dds<E: std::fmt::Debug>(what: String) -> impl FnOnce(E) -> Error {
    move |e| Error::Run(format!("ros2-bridge: {what}: {e:?}"))
}

fn writer_qos(durability: Durability, depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(durability)
        .history(History::KeepLast { depth })
}

/// A ROS 2 topic `namespace/name` of `pkg/msg/ty`.
fn ros_topic(
    node: &Node,
    (namespace, name): (&str, &str),
    (pkg, ty): (&str, &str),
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic> {
    let n = Name::new(namespace, name).map_err(dds(format!("topic name {namespace}/{name}")))?;
    node.create_topic(&n, MessageTypeName::new(pkg, ty), qos)
        .map_err(dds(format!("cannot create topic {namespace}/{name}")))
}

/// A publisher and its counts.
struct Out<M: serde::Serialize> {
    publisher: Publisher<M>,
    published: u64,
    /// Samples the writer refused (its window full of unacknowledged ones).
    refused: u64,
}

impl<M: serde::Serialize> Out<M> {
    fn new(node: &mut Node, name: (&str, &str), ty: (&str, &str), qos: QosProfile) -> Result<Self> {
        let t = ros_topic(node, name, ty, &qos)?;
        Ok(Out {
            publisher: node
                .create_publisher(&t, Some(qos))
                .map_err(dds(format!("cannot publish {}/{}", name.0, name.1)))?,
            published: 0,
            refused: 0,
        })
    }

    fn publish(&mut self, m: M) {
        match self.publisher.publish(m) {
            Ok(()) => self.published += 1,
            Err(_) => self.refused += 1,
        }
    }
}

/// A bus channel read to the end, its losses counted.
struct In<T: Copy + std::fmt::Debug + ZeroCopySend + 'static> {
    rx: Receiver<T>,
    gaps: SeqGaps,
}

impl<T> In<T>
where
    T: Copy + std::fmt::Debug + ZeroCopySend + Stamped + 'static,
{
    fn new(bus: &Bus, topic: &str) -> Result<Self> {
        Ok(In {
            rx: bus.receiver(topic)?,
            gaps: SeqGaps::default(),
        })
    }

    fn next(&mut self) -> Result<Option<T>> {
        let m = self.rx.try_recv()?;
        if let Some(m) = &m {
            self.gaps.seen(m.seq());
        }
        Ok(m)
    }
}

/// When a sample was sent: its writer's timestamp (the sender's wall clock), or now if it has
/// none or one in the future (a clock ahead of ours).
fn sent_at(info: &ros2_client::MessageInfo) -> u64 {
    let now = realtime_ns();
    info.source_timestamp()
        .map_or(now, |t| (t.to_nanos().max(0) as u64).min(now))
}

/// Teleop's side: the ROS 2 readers and the bus's writers.
struct Teleop {
    cmd_vel: Subscription<msgs::Twist>,
    source: Subscription<String>,
    commands: Sender<CommandMsg>,
    switches: Sender<CommandSourceMsg>,
    /// A `/cmd_vel` sent longer ago than this is not forwarded (`ros2.teleop_timeout_s`).
    max_age_ns: u64,
    counts: TeleopCounts,
}

/// What teleop's side took and refused, printed at the end.
#[derive(Debug, Default)]
struct TeleopCounts {
    /// `/cmd_vel` forwarded to hw-io.
    taken: u64,
    /// `/cmd_vel` superseded by a newer one in the same poll.
    superseded: u64,
    /// `/cmd_vel` sent longer ago than the teleop timeout (a stalled bridge's backlog).
    stale: u64,
    switches: u64,
    refused_switches: u64,
    /// Samples that did not decode as their topic's type.
    undecodable: u64,
}

impl Teleop {
    fn open(node: &mut Node, bus: &Bus, max_age_s: f64) -> Result<Self> {
        let qos = QosProfile::subscription_default().history(History::KeepLast { depth: 10 });
        let t = ros_topic(node, ("/", "cmd_vel"), ("geometry_msgs", "Twist"), &qos)?;
        let cmd_vel = node
            .create_subscription(&t, Some(qos.clone()))
            .map_err(dds("cannot subscribe to /cmd_vel".into()))?;
        let t = ros_topic(
            node,
            ("/furrow", "command_source"),
            ("std_msgs", "String"),
            &qos,
        )?;
        let source = node
            .create_subscription(&t, Some(qos))
            .map_err(dds("cannot subscribe to /furrow/command_source".into()))?;
        let commands = bus.sender::<CommandMsg>(topic::TELEOP)?;
        let switches = bus.sender::<CommandSourceMsg>(topic::COMMAND_SOURCE)?;
        commands.update_connections()?;
        switches.update_connections()?;
        Ok(Teleop {
            cmd_vel,
            source,
            commands,
            switches,
            max_age_ns: (max_age_s * 1e9) as u64,
            counts: TeleopCounts::default(),
        })
    }

    /// Forwards what ROS 2 sent since the last poll: the last source switch asked for, then
    /// the newest `/cmd_vel` (so a flood costs hw-io one command a poll). Both are stamped
    /// when they were sent ([`sent_at`]), so hw-io orders a switch and the Twists after it as
    /// their sender did; a Twist sent longer ago than the teleop timeout is dropped: a bridge
    /// that stalled must not replay what the operator has let go of. A sample that does not
    /// decode is counted and skipped. The number of samples taken.
    fn forward(&mut self) -> Result<usize> {
        let mut n = 0;
        let mut asked: Option<(String, u64)> = None;
        for _ in 0..TAKE_PER_POLL {
            match self.source.take() {
                Ok(Some((name, info))) => asked = Some((name, sent_at(&info))),
                Ok(None) => break,
                Err(e) => self.undecodable("/furrow/command_source", e),
            }
            n += 1;
        }
        if let Some((name, stamp)) = asked {
            match teleop::source_switch(&name, self.counts.switches, stamp) {
                Ok(m) => {
                    self.switches.send(&m)?;
                    self.counts.switches += 1;
                    eprintln!("ros2-bridge: command source {:?} asked for", name.trim());
                }
                Err(e) => {
                    self.counts.refused_switches += 1;
                    eprintln!("ros2-bridge: {e}");
                }
            }
        }
        let mut newest: Option<(msgs::Twist, u64)> = None;
        for _ in 0..TAKE_PER_POLL {
            match self.cmd_vel.take() {
                Ok(Some((tw, info))) => {
                    if newest.is_some() {
                        self.counts.superseded += 1;
                    }
                    newest = Some((tw, sent_at(&info)));
                }
                Ok(None) => break,
                Err(e) => self.undecodable("/cmd_vel", e),
            }
            n += 1;
        }
        if let Some((tw, stamp)) = newest {
            if realtime_ns() - stamp > self.max_age_ns {
                self.counts.stale += 1;
            } else {
                let c = conv::twist_command(&tw, self.counts.taken, stamp);
                self.commands.send(&c)?;
                self.counts.taken += 1;
            }
        }
        Ok(n)
    }

    /// A sample of `topic` that did not decode: counted, the first one said.
    fn undecodable<E: std::fmt::Debug>(&mut self, topic: &str, e: E) {
        if self.counts.undecodable == 0 {
            eprintln!("ros2-bridge: a sample on {topic} does not decode ({e:?}); skipped, counted");
        }
        self.counts.undecodable += 1;
    }
}

/// Runs the bridge until SIGTERM.
pub fn run(opts: &NodeOptions) -> Result<()> {
    let scenario = Scenario::load(&opts.config, &opts.set)?;
    let cfg = &scenario.config;
    let bus = Bus::new(&cfg.robot.name, ROLE, opts.prefix.as_deref())?.over(cfg.runtime.transport);
    let domain = cfg.ros2.domain_id;
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(dds(format!("cannot join DDS domain {domain}")))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/furrow", "bridge").map_err(dds("node name".into()))?,
            RosNodeOptions::new(),
        )
        .map_err(dds("cannot create the ROS 2 node".into()))?;
    let volatile = writer_qos(Durability::Volatile, 10);
    let mut odom = Out::new(
        &mut node,
        ("/", "odom"),
        ("nav_msgs", "Odometry"),
        volatile.clone(),
    )?;
    let mut fix = Out::new(
        &mut node,
        ("/", "fix"),
        ("sensor_msgs", "NavSatFix"),
        volatile.clone(),
    )?;
    let mut tf = Out::new(
        &mut node,
        ("/", "tf"),
        ("tf2_msgs", "TFMessage"),
        volatile.clone(),
    )?;
    let mut tf_static = Out::new(
        &mut node,
        ("/", "tf_static"),
        ("tf2_msgs", "TFMessage"),
        writer_qos(Durability::TransientLocal, 1),
    )?;
    let mut tracking = Out::new(
        &mut node,
        ("/furrow", "tracking_error"),
        ("furrow_msgs", "TrackingError"),
        volatile,
    )?;
    let mut teleop = if cfg.ros2.teleop {
        Some(Teleop::open(&mut node, &bus, cfg.ros2.teleop_timeout_s)?)
    } else {
        None
    };
    let mut poses = In::<PoseMsg>::new(&bus, topic::POSE)?;
    let mut fixes = In::<GpsFixMsg>::new(&bus, topic::GPS)?;
    let mut errors = In::<TrackingErrorMsg>::new(&bus, topic::TRACKING_ERROR)?;
    tf_static.publish(msgs::TfMessage {
        transforms: vec![conv::map_to_odom(realtime_ns())],
    });
    eprintln!(
        "ros2-bridge: on DDS domain {domain}: /odom, /fix, /tf, /tf_static, \
         /furrow/tracking_error{}",
        if teleop.is_some() {
            "; taking /cmd_vel and /furrow/command_source"
        } else {
            ""
        }
    );
    let result = (|| -> Result<()> {
        while !bus.stop_requested() {
            let mut n = 0;
            while let Some(p) = poses.next()? {
                odom.publish(conv::odometry(&p, conv::ODOM));
                tf.publish(msgs::TfMessage {
                    transforms: vec![conv::pose_transform(&p, conv::ODOM)],
                });
                n += 1;
            }
            while let Some(g) = fixes.next()? {
                fix.publish(conv::nav_sat_fix(&g));
                n += 1;
            }
            while let Some(e) = errors.next()? {
                tracking.publish(conv::tracking_error(&e));
                n += 1;
            }
            if let Some(t) = teleop.as_mut() {
                n += t.forward()?;
            }
            if n == 0 {
                std::thread::sleep(IDLE);
            }
        }
        Ok(())
    })();
    let lost = poses.gaps.lost + fixes.gaps.lost + errors.gaps.lost;
    let refused = odom.refused + fix.refused + tf.refused + tracking.refused;
    eprintln!(
        "ros2-bridge: published {} /odom, {} /fix, {} /tf, {} /furrow/tracking_error ({refused} \
         refused by DDS); {lost} lost on the bus{}",
        odom.published,
        fix.published,
        tf.published,
        tracking.published,
        teleop.as_ref().map_or(String::new(), |t| {
            let c = &t.counts;
            format!(
                "; took {} /cmd_vel ({} superseded, {} stale), {} source switches ({} refused), \
                 {} undecodable",
                c.taken, c.superseded, c.stale, c.switches, c.refused_switches, c.undecodable
            )
        })
    );
    result
}
