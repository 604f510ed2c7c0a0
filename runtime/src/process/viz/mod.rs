//! `furrow viz`: the live view of `furrow run --live`, a process of its own so that the
//! WebSocket server and its tokio runtime never share a process with the control path.
//!
//! It subscribes to the bus like the logger does, and streams each channel to a Foxglove
//! WebSocket server with the log's own schemas (the same topics, names and protobuf
//! descriptors, `furrow_log::schema::schema_of`), plus the Foxglove views of the log
//! (`/foxglove/robot`, …, the path re-sent every [`PATH_EVERY_NS`] so a late client sees it).
//! `[live] every` streams one message in N of a channel.
//!
//! Nothing here can slow the robot: the bus overwrites the oldest message of a receiver that
//! falls behind (counted here as lost, from the sequence numbers), and the server drops a slow
//! client's oldest messages once its `[live] backlog` is full (the Foxglove SDK does, without
//! telling; a client sees the gaps in the messages' `seq`). On SIGTERM it writes
//! `live.json` (what it forwarded and lost, per channel) and stops.
//!
//! A client that subscribed to parameter updates gets each change when the controller has
//! applied it (from `/params`), whoever asked for it: another client, or `[[params]]`.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use foxglove::schemas::SceneUpdate;
use foxglove::websocket::Parameter;
use foxglove::{ChannelBuilder, Context, Encode, PartialMetadata, RawChannel, Schema};
use furrow_control::config::HwKind;
use furrow_control::msg::{
    param_source, topic, CommandMsg, DeviceStatusMsg, GpsFixMsg, LatencyMsg, ParamMsg, PoseMsg,
    ReferenceMsg, Stamped, StatusMsg, TrackingErrorMsg, WheelsMsg,
};
use furrow_control::Scenario;
use furrow_log::schema::schema_of;
use furrow_log::views;

mod params;

use super::node::{NodeOptions, SeqGaps};
use crate::clock::{monotonic_ns, realtime_ns};
use crate::error::{Error, Result};
use crate::ipc::{Bus, Receiver, ZeroCopySend};

/// The path's scene is sent again this often (wall time), for clients that join late.
pub const PATH_EVERY_NS: u64 = 2_000_000_000;
/// Sleep between two polls of the bus when nothing came: the view needs no lower latency,
/// and the bus buffers [`crate::ipc::BUFFER`] messages, 1 s at 1 kHz.
const IDLE: Duration = Duration::from_millis(2);

/// What `furrow viz` runs.
#[derive(Clone, Debug)]
pub struct VizOptions {
    pub node: NodeOptions,
    /// Where the WebSocket server listens.
    pub addr: SocketAddr,
    /// Where `live.json` goes at the end (none: not written).
    pub out: Option<PathBuf>,
}

/// A streamed channel's counters.
#[derive(Default, serde::Serialize)]
struct Counts {
    /// Messages handed to the server.
    forwarded: u64,
    /// Messages received from the bus.
    received: u64,
    /// Messages the bus overwrote before they were read (gaps in `seq`).
    lost_on_bus: u64,
}

/// A channel of the live view: where its messages go, one in `every`, and its counters.
struct Out {
    channel: Arc<RawChannel>,
    every: u64,
    seen: u64,
    counts: Counts,
}

impl Out {
    fn new<T: Encode>(ctx: &Arc<Context>, scenario: &Scenario, topic: &str) -> Result<Out> {
        let (name, encoding, data) = schema_of::<T>(topic)?;
        let channel = ChannelBuilder::new(topic)
            .message_encoding(T::get_message_encoding())
            .schema(Schema::new(name, encoding, data))
            .context(ctx)
            .build_raw()
            .map_err(|e| Error::Run(format!("live view: cannot add channel {topic}: {e}")))?;
        Ok(Out {
            channel,
            every: u64::from(scenario.config.live.every(topic)),
            seen: 0,
            counts: Counts::default(),
        })
    }

    /// Streams `msg` if it is the one in `every`, at `log_ns`.
    fn offer<T: Encode>(&mut self, msg: &T, log_ns: u64, buf: &mut Vec<u8>) {
        let due = self.seen.is_multiple_of(self.every);
        self.seen += 1;
        if !due || !self.channel.has_sinks() {
            return;
        }
        buf.clear();
        if msg.encode(buf).is_ok() {
            self.channel
                .log_with_meta(buf, PartialMetadata::with_log_time(log_ns));
            self.counts.forwarded += 1;
        }
    }
}

/// How a view is made of a bus message.
type View<T, V> = fn(&T) -> V;

/// A bus channel streamed as itself, and optionally as a view.
struct Stream<T: ZeroCopySend + Copy + std::fmt::Debug + 'static, V> {
    rx: Receiver<T>,
    out: Out,
    view: Option<(Out, View<T, V>)>,
    /// Where one publisher numbers the channel, its losses.
    gaps: Option<SeqGaps>,
}

/// What the loop needs of a stream, whatever its message type.
trait Drain {
    /// Streams what the bus has; the number of messages taken.
    fn drain(&mut self, buf: &mut Vec<u8>) -> Result<usize>;
    /// The channels it feeds.
    fn outs(&self) -> Vec<&Out>;
}

impl<T, V> Drain for Stream<T, V>
where
    T: ZeroCopySend + Copy + std::fmt::Debug + Stamped + Encode + 'static,
    V: Encode,
{
    fn drain(&mut self, buf: &mut Vec<u8>) -> Result<usize> {
        let mut n = 0;
        while let Some(m) = self.rx.try_recv()? {
            n += 1;
            self.out.counts.received += 1;
            if let Some(g) = self.gaps.as_mut() {
                g.seen(m.seq());
                self.out.counts.lost_on_bus = g.lost;
            }
            let ns = m.publish_ns();
            self.out.offer(&m, ns, buf);
            if let Some((v, f)) = self.view.as_mut() {
                v.offer(&f(&m), ns, buf);
            }
        }
        Ok(n)
    }

    fn outs(&self) -> Vec<&Out> {
        std::iter::once(&self.out)
            .chain(self.view.as_ref().map(|(o, _)| o))
            .collect()
    }
}

/// A stream of `topic`, and of `view` through `f` when the config has views.
fn stream<T, V: Encode + 'static>(
    bus: &Bus,
    ctx: &Arc<Context>,
    sc: &Scenario,
    topic: &str,
    view: Option<(&str, View<T, V>)>,
) -> Result<Box<dyn Drain>>
where
    T: ZeroCopySend + Copy + std::fmt::Debug + Stamped + Encode + 'static,
{
    let view = match view.filter(|_| sc.config.log.views) {
        Some((t, f)) => Some((Out::new::<V>(ctx, sc, t)?, f)),
        None => None,
    };
    Ok(Box::new(Stream {
        rx: bus.receiver::<T>(topic)?,
        out: Out::new::<T>(ctx, sc, topic)?,
        view,
        // Every process publishes its status: their numbers interleave.
        gaps: (topic != topic::STATUS).then(SeqGaps::default),
    }))
}

/// A stream of `topic` with no view.
fn plain<T>(bus: &Bus, ctx: &Arc<Context>, sc: &Scenario, topic: &str) -> Result<Box<dyn Drain>>
where
    T: ZeroCopySend + Copy + std::fmt::Debug + Stamped + Encode + 'static,
{
    stream::<T, T>(bus, ctx, sc, topic, None)
}

/// Runs the live view until SIGTERM.
pub fn run(opts: &VizOptions) -> Result<()> {
    let scenario = Scenario::load(&opts.node.config, &opts.node.set)?;
    let cfg = &scenario.config;
    let bus =
        Bus::new(&cfg.robot.name, "viz", opts.node.prefix.as_deref())?.over(cfg.runtime.transport);
    let ctx = Context::new();
    let sc = &scenario;
    let pose_view: fn(&PoseMsg) -> _ = views::pose_in_frame;
    let mut streams = vec![
        stream(
            &bus,
            &ctx,
            sc,
            topic::POSE,
            Some((topic::VIEW_ROBOT, pose_view)),
        )?,
        stream(
            &bus,
            &ctx,
            sc,
            topic::REFERENCE,
            Some((
                topic::VIEW_REFERENCE,
                views::reference_in_frame as fn(&ReferenceMsg) -> _,
            )),
        )?,
        stream(
            &bus,
            &ctx,
            sc,
            topic::GPS,
            Some((topic::VIEW_GPS, views::location_fix as fn(&GpsFixMsg) -> _)),
        )?,
        plain::<CommandMsg>(&bus, &ctx, sc, topic::COMMAND)?,
        plain::<WheelsMsg>(&bus, &ctx, sc, topic::WHEELS)?,
        plain::<TrackingErrorMsg>(&bus, &ctx, sc, topic::TRACKING_ERROR)?,
        plain::<StatusMsg>(&bus, &ctx, sc, topic::STATUS)?,
        plain::<LatencyMsg>(&bus, &ctx, sc, topic::LATENCY)?,
        plain::<ParamMsg>(&bus, &ctx, sc, topic::PARAMS)?,
    ];
    match cfg.hw.kind {
        HwKind::Sim => streams.push(stream(
            &bus,
            &ctx,
            sc,
            topic::POSE_TRUTH,
            Some((topic::VIEW_ROBOT_TRUTH, pose_view)),
        )?),
        HwKind::Serial => streams.push(plain::<DeviceStatusMsg>(&bus, &ctx, sc, topic::DEVICES)?),
    }
    let mut path = if cfg.log.views {
        Some(Out::new::<SceneUpdate>(&ctx, sc, topic::VIEW_PATH)?)
    } else {
        None
    };
    let scene = views::path_scene(scenario.path.as_ref(), 0.0, scenario.path.length(), 0);

    let params_tx = bus.sender::<ParamMsg>(topic::PARAMS_SET)?;
    // The changes as the controller applied them, for the clients subscribed to updates.
    let applied_rx = bus.receiver::<ParamMsg>(topic::PARAMS)?;
    let (to_loop, from_handler) = std::sync::mpsc::channel();
    let handler = Arc::new(params::LiveParams::new(
        opts.node.config.clone(),
        &scenario,
        to_loop,
    ));
    let server = ctx
        .websocket_server()
        .name(format!("furrow {}", cfg.robot.name))
        .capabilities([foxglove::websocket::Capability::Parameters])
        .parameter_handler(handler.clone())
        .bind(opts.addr.ip().to_string(), opts.addr.port())
        .message_backlog_size(cfg.live.backlog)
        .start_blocking()
        .map_err(|e| {
            Error::Run(format!(
                "cannot serve the live view on {}: {e} (choose another address with \
                 --live ADDR:PORT)",
                opts.addr
            ))
        })?;
    eprintln!(
        "viz: live view on ws://{}:{}",
        opts.addr.ip(),
        server.port()
    );

    let mut buf = Vec::with_capacity(4096);
    let mut path_sent: Option<u64> = None;
    let mut clients_max = 0usize;
    let mut param_seq = 0;
    let result = (|| -> Result<()> {
        while !bus.stop_requested() {
            let mut n = 0;
            for s in streams.iter_mut() {
                n += s.drain(&mut buf)?;
            }
            while let Ok((param, value, asked_ns)) = from_handler.try_recv() {
                let ns = realtime_ns();
                params_tx.send(&ParamMsg {
                    seq: param_seq,
                    valid_ns: ns,
                    publish_ns: ns,
                    value,
                    asked_ns,
                    param,
                    source: param_source::LIVE,
                })?;
                param_seq += 1;
            }
            while let Some(m) = applied_rx.try_recv()? {
                if let Some(name) = furrow_control::params::name(m.param) {
                    handler.applied(name, m.value);
                    server.publish_parameter_values(vec![Parameter::float64(name, m.value)]);
                }
            }
            let now = monotonic_ns();
            if let Some(p) = path.as_mut() {
                if path_sent.is_none_or(|t| now.saturating_sub(t) >= PATH_EVERY_NS) {
                    // The path is one message, sent again: never decimated.
                    p.seen = 0;
                    p.offer(&scene, realtime_ns(), &mut buf);
                    path_sent = Some(now);
                }
            }
            clients_max = clients_max.max(server.client_count());
            if n == 0 {
                std::thread::sleep(IDLE);
            }
        }
        Ok(())
    })();
    let outs: Vec<&Out> = streams
        .iter()
        .flat_map(|s| s.outs())
        .chain(path.as_ref())
        .collect();
    let lost: u64 = outs.iter().map(|o| o.counts.lost_on_bus).sum();
    let forwarded: u64 = outs.iter().map(|o| o.counts.forwarded).sum();
    eprintln!(
        "viz: forwarded {forwarded} messages to at most {clients_max} clients; {lost} lost on \
         the bus"
    );
    if let Some(out) = &opts.out {
        let channels: BTreeMap<&str, &Counts> = outs
            .iter()
            .map(|o| (o.channel.topic(), &o.counts))
            .collect();
        let v = serde_json::json!({
            "clients_max": clients_max,
            "channels": channels,
            "params": handler.counts(),
        });
        let file = out.join("live.json");
        std::fs::create_dir_all(out)
            .and_then(|_| std::fs::write(&file, format!("{v:#}\n")))
            .map_err(Error::os(format!("cannot write {}", file.display())))?;
    }
    let _ = server.stop();
    result
}
