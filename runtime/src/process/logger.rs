//! `furrow logger`: subscribes to every channel and writes the MCAP log and the summary, as
//! `furrow sim` does. It closes a chunk every half second of wall time, whether periods are
//! recorded or not, so a crash, or a full disk that fails the chunk being written, loses at
//! most the last half second; it never blocks a publisher (channels
//! overflow oldest-first and the gaps are counted as losses, by channel). The controller's stop
//! commands, which answer no period, are logged too. On SIGTERM it writes what it has and a
//! summary saying the log ended early.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use furrow_control::config::HwKind;
use furrow_control::msg::{
    state, topic, CommandMsg, CommandSourceMsg, DeviceStatusMsg, GpsFixMsg, LatencyMsg, ParamMsg,
    PoseMsg, Process, ReferenceMsg, StatusMsg, TrackingErrorMsg, WheelsMsg,
};
use furrow_log::summary::{LatencyRecorder, RunSummary};
use furrow_log::{LogWriter, Recorder, Step};

use super::node::{take_seq, Node, NodeOptions};
use crate::clock::{monotonic_ns, ClockMode};
use crate::error::{Error, Result};
use crate::ipc::{Receiver, ZeroCopySend};
use furrow_control::msg::STOP_SEQ;

/// Keeps the one message a receiver handed out early (wheels, GPS: at most one per period).
fn take_until<T: Copy + std::fmt::Debug + ZeroCopySend>(
    rx: &Receiver<T>,
    pending: &mut Option<T>,
    publish_ns: impl Fn(&T) -> u64,
    until_ns: u64,
) -> Result<Option<T>> {
    let mut found = None;
    loop {
        let m = match pending.take() {
            Some(m) => m,
            None => match rx.try_recv()? {
                Some(m) => m,
                None => return Ok(found),
            },
        };
        if publish_ns(&m) > until_ns {
            *pending = Some(m);
            return Ok(found);
        }
        found = Some(m);
    }
}

/// How often a chunk is closed (wall time): a crash, or a full disk that cannot take the chunk
/// being closed, loses at most this much of the log.
const FLUSH_EVERY_NS: u64 = 500_000_000;

/// Messages the logger missed, by channel.
#[derive(Default)]
struct Losses {
    by: BTreeMap<&'static str, u64>,
    /// The next sequence number expected on each channel with one message per number.
    next_seq: BTreeMap<&'static str, u64>,
}

impl Losses {
    fn count(&mut self, channel: &'static str) -> &mut u64 {
        self.by.entry(channel).or_default()
    }

    /// A message `seq` arrived on `channel`: the numbers skipped since the last were lost
    /// (overwritten in a full channel, or never sent).
    fn seen(&mut self, channel: &'static str, seq: u64) {
        let next = self.next_seq.entry(channel).or_insert(seq);
        let gap = seq.saturating_sub(*next);
        *next = seq + 1;
        if gap > 0 {
            *self.count(channel) += gap;
        }
    }

    fn total(&self) -> u64 {
        self.by.values().sum()
    }

    fn by_channel(&self) -> BTreeMap<String, u64> {
        self.by.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    }
}

/// Runs the logger until the last period is recorded (or a stop is requested), writing
/// `out/run.mcap` and `out/summary.json`.
pub fn run(opts: &NodeOptions, out: &Path) -> Result<()> {
    let mut node = Node::start(opts, Process::Logger)?;
    let cfg = node.scenario.config.clone();
    // Real hardware has no truth; it has device counters.
    let sim = cfg.hw.kind == HwKind::Sim;
    let truth_rx = if sim {
        Some(node.bus.receiver::<PoseMsg>(topic::POSE_TRUTH)?)
    } else {
        None
    };
    let pose_rx = node.bus.receiver::<PoseMsg>(topic::POSE)?;
    let ref_rx = node.bus.receiver::<ReferenceMsg>(topic::REFERENCE)?;
    let err_rx = node
        .bus
        .receiver::<TrackingErrorMsg>(topic::TRACKING_ERROR)?;
    let cmd_rx = node.bus.receiver::<CommandMsg>(topic::COMMAND)?;
    let wheels_rx = node.bus.receiver::<WheelsMsg>(topic::WHEELS)?;
    let gps_rx = node.bus.receiver::<GpsFixMsg>(topic::GPS)?;
    let status_rx = node.bus.receiver::<StatusMsg>(topic::STATUS)?;
    let devices_rx = if sim {
        None
    } else {
        Some(node.bus.receiver::<DeviceStatusMsg>(topic::DEVICES)?)
    };
    let latency_rx = node.bus.receiver::<LatencyMsg>(topic::LATENCY)?;
    let params_rx = node.bus.receiver::<ParamMsg>(topic::PARAMS)?;
    // Teleop's commands as the bridge sent them, and the source switches.
    let teleop_rx = if cfg.ros2.teleop {
        Some((
            node.bus.receiver::<CommandMsg>(topic::TELEOP)?,
            node.bus
                .receiver::<CommandSourceMsg>(topic::COMMAND_SOURCE)?,
        ))
    } else {
        None
    };
    let logged_tx = node.bus.sender::<StatusMsg>(topic::LOGGED)?;
    let lockstep = opts.clock == ClockMode::Lockstep;
    let mut latency = LatencyRecorder::default();
    std::fs::create_dir_all(out).map_err(Error::os(format!("cannot create {}", out.display())))?;
    let log = LogWriter::create(&out.join("run.mcap"), cfg.log.compress)?;
    logged_tx.update_connections()?;
    let mut rec = Recorder::start(&node.scenario, Some(log), node.origin_ns, opts.clock)?;
    node.set_state(state::RUNNING)?;
    let (mut p_truth, mut p_pose, mut p_ref, mut p_err, mut p_wheels, mut p_gps) =
        (None, None, None, None, None, None);
    let mut lost = Losses::default();
    let mut recorded = 0u64;
    let mut last_flush = monotonic_ns();
    let mut hw_done = false;
    let mut stopped = false;
    let steps = cfg.steps();
    let result = (|| -> Result<()> {
        while recorded < steps {
            if monotonic_ns().saturating_sub(last_flush) >= FLUSH_EVERY_NS {
                rec.flush()?;
                last_flush = monotonic_ns();
                node.status.periods = recorded;
                node.status.dropped = lost.total();
            }
            while let Some(s) = status_rx.try_recv()? {
                if Process::from_wire(s.process) == Some(Process::HwIo)
                    && s.state == state::STOPPING
                {
                    hw_done = true;
                }
                rec.status(&s)?;
            }
            while let Some(m) = latency_rx.try_recv()? {
                latency.record(&m);
                rec.latency(&m)?;
            }
            if let Some(rx) = &devices_rx {
                while let Some(m) = rx.try_recv()? {
                    rec.devices(&m)?;
                }
            }
            if let Some((commands, switches)) = &teleop_rx {
                while let Some(m) = commands.try_recv()? {
                    lost.seen(topic::TELEOP, m.seq);
                    rec.teleop(&m)?;
                }
                while let Some(m) = switches.try_recv()? {
                    rec.command_source(&m)?;
                }
            }
            node.set_state(state::RUNNING)?;
            // Once hw-io is done, only what is queued is left (the controller may go on
            // sending stops for its stale input).
            let next = if hw_done {
                cmd_rx.try_recv()?
            } else {
                cmd_rx.wait(Duration::from_millis(50))?
            };
            let Some(c) = next else {
                if node.bus.stop_requested() {
                    stopped = true;
                    break;
                }
                if hw_done {
                    break;
                }
                continue;
            };
            // The controller sends a period's parameter changes before its command.
            while let Some(m) = params_rx.try_recv()? {
                rec.params(&m)?;
            }
            if c.seq >= STOP_SEQ {
                // The controller's stop while its input is stale: the command hw-io gets.
                lost.seen("/command (stops)", c.seq);
                rec.stop_command(&c)?;
                continue;
            }
            let k = c.seq;
            let truth = match &truth_rx {
                Some(rx) => match take_seq(rx, &mut p_truth, k, lost.count(topic::POSE_TRUTH))? {
                    Some(t) => Some(t),
                    None => {
                        *lost.count(topic::POSE_TRUTH) += 1;
                        continue;
                    }
                },
                None => None,
            };
            let pose = take_seq(&pose_rx, &mut p_pose, k, lost.count(topic::POSE))?;
            let reference = take_seq(&ref_rx, &mut p_ref, k, lost.count(topic::REFERENCE))?;
            let error = take_seq(&err_rx, &mut p_err, k, lost.count(topic::TRACKING_ERROR))?;
            let (Some(pose), Some(reference), Some(error)) = (pose, reference, error) else {
                for (ch, missing) in [
                    (topic::POSE, pose.is_none()),
                    (topic::REFERENCE, reference.is_none()),
                    (topic::TRACKING_ERROR, error.is_none()),
                ] {
                    if missing {
                        *lost.count(ch) += 1;
                    }
                }
                continue;
            };
            // The period's sensor messages were published before what closes it: the true
            // pose, or (real hardware) the tick the pose answers.
            let until = truth.map_or(pose.publish_ns, |t| t.publish_ns);
            let wheels = take_until(&wheels_rx, &mut p_wheels, |w| w.publish_ns, until)?;
            let gps = take_until(&gps_rx, &mut p_gps, |g| g.publish_ns, until)?;
            if let Some(w) = &wheels {
                lost.seen(topic::WHEELS, w.seq);
            }
            if let Some(g) = &gps {
                lost.seen(topic::GPS, g.seq);
            }
            rec.step(&Step {
                wheels,
                gps,
                truth,
                pose,
                reference,
                error,
                command: c,
            })?;
            recorded += 1;
            if lockstep && recorded.is_multiple_of(32) {
                let m = StatusMsg {
                    process: Process::Logger as u32,
                    periods: recorded,
                    ..Default::default()
                };
                logged_tx.send(&m)?;
            }
        }
        // hw-io's last latency record follows the last command: take it before closing.
        let until = monotonic_ns() + 500_000_000;
        while !lockstep && !hw_done && monotonic_ns() < until {
            while let Some(m) = latency_rx.try_recv()? {
                latency.record_late();
                rec.latency(&m)?;
            }
            // Woken by hw-io's final status (STOPPING), which follows its last record.
            if let Some(s) = status_rx.wait(Duration::from_millis(20))? {
                hw_done |= Process::from_wire(s.process) == Some(Process::HwIo)
                    && s.state == state::STOPPING;
                rec.status(&s)?;
            }
        }
        if let Some(rx) = &devices_rx {
            while let Some(m) = rx.try_recv()? {
                rec.devices(&m)?;
            }
        }
        while let Some(m) = latency_rx.try_recv()? {
            latency.record_late();
            rec.latency(&m)?;
        }
        Ok(())
    })();
    let summary = rec.finish();
    result?;
    let summary = summary?;
    let dropped = lost.total();
    node.status.periods = recorded;
    node.status.dropped = dropped;
    node.status.state = state::STOPPING;
    node.publish_status()?;
    let mut summary = RunSummary::new(summary);
    if !lockstep {
        summary.latency = Some(latency.finish(dropped));
    }
    summary.messages_lost_by_channel = Some(lost.by_channel());
    if recorded < steps {
        summary.ended_early = Some(if stopped {
            format!("stop requested (SIGTERM or SIGINT) after {recorded} of {steps} periods")
        } else {
            format!("hw-io stopped after {recorded} of {steps} periods")
        });
    }
    summary.write(&out.join("summary.json"))?;
    if dropped > 0 {
        eprintln!(
            "logger: {dropped} messages were lost or out of order ({:?}); {recorded} periods recorded",
            lost.by
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::{Bus, Port, Sender};
    use furrow_control::msg::Stamped;
    use std::sync::mpsc;

    const PERIODS: u64 = 10;

    /// A stamped message of period `k` (1 ms periods, published when valid).
    fn at<T: Stamped + Default>(k: u64) -> T {
        let mut m = T::default();
        m.stamp(k, (k + 1) * 1_000_000, (k + 1) * 1_000_000);
        m
    }

    /// The senders of the other processes, as the logger's peers, each connected to it.
    struct Peers {
        truth: Sender<PoseMsg>,
        wheels: Sender<WheelsMsg>,
        pose: Sender<PoseMsg>,
        reference: Sender<ReferenceMsg>,
        error: Sender<TrackingErrorMsg>,
        command: Sender<CommandMsg>,
        status: Sender<StatusMsg>,
    }

    /// Runs the real logger (lockstep, `PERIODS` periods) against peers on a bus of its own,
    /// `late` being the period whose reference is sent only 100 ms after its command, or never:
    /// what the logger sees when the reference process is preempted between its delivery to the
    /// controller and its delivery to the logger. Returns the run's summary.
    fn run_with_reference_late(name: &str, late: u64, never: bool) -> serde_json::Value {
        let prefix = format!("furrow_test_logger_{name}_{}_", std::process::id());
        let dir = std::env::temp_dir().join(&prefix);
        let _ = std::fs::remove_dir_all(&dir);
        let opts = NodeOptions {
            config: std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../configs/paper-circle.toml"),
            set: vec![
                format!("sim.duration_s={}", PERIODS as f64 * 1e-3),
                "metrics.settle_s=0".into(),
            ],
            clock: ClockMode::Lockstep,
            prefix: Some(prefix.clone()),
            origin_ns: Some(0),
            resume_pose: None,
        };
        let robot = furrow_control::Scenario::load(&opts.config, &opts.set)
            .unwrap()
            .config
            .robot
            .name;
        let bus = Bus::new(&robot, "peers", Some(&prefix)).unwrap();
        let peers = Peers {
            truth: bus.sender(topic::POSE_TRUTH).unwrap(),
            wheels: bus.sender(topic::WHEELS).unwrap(),
            pose: bus.sender(topic::POSE).unwrap(),
            reference: bus.sender(topic::REFERENCE).unwrap(),
            error: bus.sender(topic::TRACKING_ERROR).unwrap(),
            command: bus.sender(topic::COMMAND).unwrap(),
            status: bus.sender(topic::STATUS).unwrap(),
        };
        let (done_tx, done_rx) = mpsc::channel();
        let (o, d) = (opts.clone(), dir.clone());
        std::thread::spawn(move || done_tx.send(run(&o, &d).map_err(|e| e.to_string())));
        let ports: [&dyn Port; 7] = [
            &peers.truth,
            &peers.wheels,
            &peers.pose,
            &peers.reference,
            &peers.error,
            &peers.command,
            &peers.status,
        ];
        for p in ports {
            while p.receivers() < 1 {
                std::thread::sleep(Duration::from_millis(2));
            }
            p.connect(1).unwrap();
        }
        for k in 0..PERIODS {
            peers.wheels.send(&at(k)).unwrap();
            peers.truth.send(&at(k)).unwrap();
            peers.pose.send(&at(k)).unwrap();
            if k != late {
                peers.reference.send(&at(k)).unwrap();
            }
            peers.error.send(&at(k)).unwrap();
            peers.command.send(&at(k)).unwrap();
            if k == late && !never {
                std::thread::sleep(Duration::from_millis(100));
                peers.reference.send(&at(k)).unwrap();
            }
        }
        // hw-io's end, which ends a logger still short of the last period.
        let stopping = StatusMsg {
            process: Process::HwIo as u32,
            state: state::STOPPING,
            ..Default::default()
        };
        peers.status.send(&stopping).unwrap();
        let ended = done_rx.recv_timeout(Duration::from_secs(20));
        drop(peers);
        drop(bus);
        crate::ipc::remove_prefix_files(&prefix);
        ended
            .expect("the logger ends")
            .expect("the logger succeeds");
        let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        serde_json::from_str(&text).unwrap()
    }

    /// The root cause of the lockstep runs that lost `/reference` twice and `/wheels` once: the
    /// logger took a period's command while that period's reference was still on its way (see
    /// [`super::super::node::IN_FLIGHT`]), counted the reference missing, skipped the period,
    /// then counted the late reference as skipped and the period's wheels as overwritten.
    #[test]
    fn a_reference_that_arrives_after_its_command_is_logged() {
        let s = run_with_reference_late("late", 4, false);
        assert_eq!(s["steps"], PERIODS, "{s}");
        let lost = s["messages_lost_by_channel"].as_object().unwrap();
        assert!(lost.values().all(|n| n == 0), "{lost:?}");
        assert!(s.get("ended_early").is_none_or(|e| e.is_null()), "{s}");
    }

    /// A reference that never comes (its sender died mid-send) costs its period, counted on its
    /// channel, and does not hang the logger.
    #[test]
    fn a_reference_that_never_arrives_is_counted_lost() {
        let s = run_with_reference_late("never", 4, true);
        assert_eq!(s["steps"], PERIODS - 1, "{s}");
        let lost = s["messages_lost_by_channel"].as_object().unwrap();
        assert_eq!(lost["/reference"], 1, "{lost:?}");
        // The period's wheels are taken with the next period's, the older one overwritten.
        assert_eq!(lost["/wheels"], 1, "{lost:?}");
    }
}
