//! `furrow logger`: subscribes to every channel and writes the MCAP log and the summary, as
//! `furrow sim` does. It closes a chunk at least every second, so a crash loses at most the
//! last second; it never blocks a publisher (channels overflow oldest-first and the gaps are
//! counted as drops).

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::time::Duration;

use furrow_runtime::config::HwKind;
use furrow_runtime::msg::{
    process, state, topic, CommandMsg, DeviceStatusMsg, GpsFixMsg, LatencyMsg, PoseMsg,
    ReferenceMsg, StatusMsg, TrackingErrorMsg, WheelsMsg,
};

use super::clock::monotonic_ns;
use super::common::{take_seq, Node, NodeArgs};
use crate::mcap_log::LogWriter;
use crate::record::{Recorder, Step};

/// Arguments of `furrow logger`.
#[derive(clap::Args, Clone, Debug)]
pub struct LoggerArgs {
    #[command(flatten)]
    pub node: NodeArgs,
    /// Output directory for run.mcap and summary.json.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

/// Keeps the one message a receiver handed out early (wheels, GPS: at most one per period).
fn take_until<T: Copy + std::fmt::Debug + furrow_runtime::ipc::ZeroCopySend>(
    rx: &furrow_runtime::ipc::Receiver<T>,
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

pub fn run(args: LoggerArgs) -> Result<()> {
    let mut node = Node::start(&args.node, process::LOGGER)?;
    let cfg = node.cfg.clone();
    let pose_rx = node.bus.receiver::<PoseMsg>(topic::POSE)?;
    let ref_rx = node.bus.receiver::<ReferenceMsg>(topic::REFERENCE)?;
    let err_rx = node
        .bus
        .receiver::<TrackingErrorMsg>(topic::TRACKING_ERROR)?;
    let cmd_rx = node.bus.receiver::<CommandMsg>(topic::COMMAND)?;
    let wheels_rx = node.bus.receiver::<WheelsMsg>(topic::WHEELS)?;
    let gps_rx = node.bus.receiver::<GpsFixMsg>(topic::GPS)?;
    let status_rx = node.bus.receiver::<StatusMsg>(topic::STATUS)?;
    // Created after the others: made first, this port lost its connection to hw-io in about a
    // third of lockstep runs (iceoryx2 0.10; under investigation), after it none in 30.
    // Real hardware has no truth; it has device counters.
    let sim = cfg.hw.kind == HwKind::Sim;
    let truth_rx = if sim {
        Some(node.bus.receiver::<PoseMsg>(topic::POSE_TRUTH)?)
    } else {
        None
    };
    let devices_rx = if sim {
        None
    } else {
        Some(node.bus.receiver::<DeviceStatusMsg>(topic::DEVICES)?)
    };
    let latency_rx = node.bus.receiver::<LatencyMsg>(topic::LATENCY)?;
    let logged_tx = node.bus.sender::<StatusMsg>(topic::LOGGED)?;
    let lockstep = args.node.clock == super::clock::ClockMode::Lockstep;
    let mut pose_to_cmd_us: Vec<f64> = Vec::new();
    let mut cmd_to_applied_us: Vec<f64> = Vec::new();
    let mut pose_to_applied_us: Vec<f64> = Vec::new();
    let mut deadline_misses = 0u64;
    let mut latency_records = 0u64;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let log = LogWriter::create(&args.out.join("run.mcap"), cfg.log.compress)?;
    logged_tx.update_connections()?;
    let mut rec = Recorder::start(&cfg, Some(log), node.origin_ns, args.node.clock.name())?;
    node.set_state(state::RUNNING)?;
    let (mut p_truth, mut p_pose, mut p_ref, mut p_err, mut p_wheels, mut p_gps) =
        (None, None, None, None, None, None);
    let mut dropped = 0u64;
    let mut recorded = 0u64;
    let mut last_flush = monotonic_ns();
    let mut hw_done = false;
    let steps = cfg.steps();
    let result = (|| -> Result<()> {
        while recorded < steps {
            while let Some(s) = status_rx.try_recv()? {
                if s.process == process::HW_IO && s.state == state::STOPPING {
                    hw_done = true;
                }
                rec.status(&s)?;
            }
            while let Some(m) = latency_rx.try_recv()? {
                latency_records += 1;
                if m.deadline_miss {
                    deadline_misses += 1;
                } else {
                    pose_to_cmd_us.push(m.pose_to_command_ns as f64 * 1e-3);
                    cmd_to_applied_us.push(m.command_to_applied_ns as f64 * 1e-3);
                    pose_to_applied_us
                        .push((m.pose_to_command_ns + m.command_to_applied_ns) as f64 * 1e-3);
                }
                rec.latency(&m)?;
            }
            if let Some(rx) = &devices_rx {
                while let Some(m) = rx.try_recv()? {
                    rec.devices(&m)?;
                }
            }
            node.set_state(state::RUNNING)?;
            let Some(c) = cmd_rx.wait(Duration::from_millis(50))? else {
                if node.bus.stop_requested() || hw_done {
                    break;
                }
                continue;
            };
            if c.seq >= u64::MAX / 2 {
                continue; // the controller's stop commands while its input is stale
            }
            let k = c.seq;
            let truth = match &truth_rx {
                Some(rx) => match take_seq(rx, &mut p_truth, k, &mut dropped)? {
                    Some(t) => Some(t),
                    None => {
                        dropped += 1;
                        continue;
                    }
                },
                None => None,
            };
            let pose = take_seq(&pose_rx, &mut p_pose, k, &mut dropped)?;
            let reference = take_seq(&ref_rx, &mut p_ref, k, &mut dropped)?;
            let error = take_seq(&err_rx, &mut p_err, k, &mut dropped)?;
            let (Some(pose), Some(reference), Some(error)) = (pose, reference, error) else {
                dropped += 1;
                continue;
            };
            // The period's sensor messages were published before what closes it: the true
            // pose, or (real hardware) the tick the pose answers.
            let until = truth.map_or(pose.publish_ns, |t| t.publish_ns);
            let wheels = take_until(&wheels_rx, &mut p_wheels, |w| w.publish_ns, until)?;
            let gps = take_until(&gps_rx, &mut p_gps, |g| g.publish_ns, until)?;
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
                    process: process::LOGGER,
                    periods: recorded,
                    ..Default::default()
                };
                logged_tx.send(&m)?;
            }
            if monotonic_ns().saturating_sub(last_flush) >= 1_000_000_000 {
                rec.flush()?;
                last_flush = monotonic_ns();
                node.status.periods = recorded;
                node.status.dropped = dropped;
                node.set_state(state::RUNNING)?;
            }
        }
        // hw-io's last latency record follows the last command: take it before closing.
        let until = monotonic_ns() + 500_000_000;
        while !lockstep && !hw_done && monotonic_ns() < until {
            while let Some(m) = latency_rx.try_recv()? {
                latency_records += 1;
                rec.latency(&m)?;
            }
            // Woken by hw-io's final status (STOPPING), which follows its last record.
            if let Some(s) = status_rx.wait(Duration::from_millis(20))? {
                hw_done |= s.process == process::HW_IO && s.state == state::STOPPING;
                rec.status(&s)?;
            }
        }
        if let Some(rx) = &devices_rx {
            while let Some(m) = rx.try_recv()? {
                rec.devices(&m)?;
            }
        }
        while let Some(m) = latency_rx.try_recv()? {
            latency_records += 1;
            rec.latency(&m)?;
        }
        Ok(())
    })();
    let summary = rec.finish();
    result?;
    let summary = summary?;
    node.status.periods = recorded;
    node.status.dropped = dropped;
    node.status.state = state::STOPPING;
    node.publish_status()?;
    let mut json = serde_json::to_value(&summary)?;
    if args.node.clock == super::clock::ClockMode::Realtime {
        let pct = |xs: &mut Vec<f64>| {
            xs.sort_by(f64::total_cmp);
            let q = |p: f64| furrow_analysis::stats::percentile_sorted(xs, p);
            serde_json::json!({"p50": q(0.5), "p99": q(0.99), "p999": q(0.999), "max": xs.last().copied().unwrap_or(f64::NAN)})
        };
        json["latency_us"] = pct(&mut pose_to_applied_us);
        json["latency_us_pose_to_command"] = pct(&mut pose_to_cmd_us);
        json["latency_us_command_to_applied"] = pct(&mut cmd_to_applied_us);
        json["deadline_misses"] = serde_json::json!(deadline_misses);
        json["latency_records"] = serde_json::json!(latency_records);
        json["messages_lost"] = serde_json::json!(dropped);
    }
    // Lockstep: the struct itself, so the file is byte for byte `furrow sim`'s.
    let json = if lockstep {
        serde_json::to_string_pretty(&summary)?
    } else {
        serde_json::to_string_pretty(&json)?
    } + "\n";
    std::fs::write(args.out.join("summary.json"), json)
        .with_context(|| format!("cannot write {}/summary.json", args.out.display()))?;
    if dropped > 0 {
        eprintln!(
            "logger: {dropped} messages were lost or out of order; {recorded} periods recorded"
        );
    }
    Ok(())
}
