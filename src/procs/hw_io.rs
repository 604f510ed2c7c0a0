//! `furrow hw-io`: the hardware side. Publishes encoder readings, GPS fixes and (simulated
//! hardware only) the true pose each period; applies wheel commands through the watchdog.

use anyhow::Result;
use std::time::Duration;

use furrow_hw_io::sim_hardware::SimHardware;
use furrow_runtime::geometry::Twist;
use furrow_runtime::msg::{
    process, state, topic, CommandMsg, GpsFixMsg, LatencyMsg, PoseMsg, StatusMsg, WheelsMsg,
};
use furrow_runtime::watchdog::{CommandWatchdog, WatchdogState};

use super::clock::{apply_realtime, monotonic_ns, realtime_ns, sleep_until, ClockMode};
use super::common::{Node, NodeArgs};

/// How far (periods) hw-io may run ahead of the logger in lockstep; below `ipc::BUFFER`.
const LOG_WINDOW: u64 = 256;

/// Runs the hw-io process until the scenario's duration is done or a stop is requested.
pub fn run(args: NodeArgs) -> Result<()> {
    let mut node = Node::start(&args, process::HW_IO)?;
    let cfg = node.cfg.clone();
    let wheels_tx = node.bus.sender::<WheelsMsg>(topic::WHEELS)?;
    let gps_tx = node.bus.sender::<GpsFixMsg>(topic::GPS)?;
    let truth_tx = node.bus.sender::<PoseMsg>(topic::POSE_TRUTH)?;
    let cmd_rx = node.bus.receiver::<CommandMsg>(topic::COMMAND)?;
    let latency_tx = node.bus.sender::<LatencyMsg>(topic::LATENCY)?;
    let logged_rx = node.bus.receiver::<StatusMsg>(topic::LOGGED)?;
    let mut logged = 0u64;
    let mut hw = SimHardware::new(&cfg, node.origin_ns).map_err(anyhow::Error::msg)?;
    let dt = cfg.sim.control_period_s;
    let dt_ns = (dt * 1e9).round() as u64;
    let mut watchdog = CommandWatchdog::new(
        cfg.runtime.command_timeout_s,
        cfg.robot.track_width_m,
        cfg.robot.max_wheel_accel_mps2,
    );
    // Estimator and logger read every sensor channel.
    node.wait_connected(&[
        ("wheels", &|| wheels_tx.receivers(), 2),
        ("gps", &|| gps_tx.receivers(), 2),
        ("pose/truth", &|| truth_tx.receivers(), 2),
    ])?;
    // Connect to every receiver now, before the first message (iceoryx2 connects lazily).
    wheels_tx.update_connections()?;
    gps_tx.update_connections()?;
    truth_tx.update_connections()?;
    latency_tx.update_connections()?;

    if node.clock == ClockMode::Realtime {
        apply_realtime("hw-io", &cfg.runtime.rt_for("hw-io"));
    }
    // Realtime: period 0 starts at the launcher's origin (CLOCK_REALTIME), on CLOCK_MONOTONIC.
    let start_mono = match node.clock {
        ClockMode::Lockstep => monotonic_ns(),
        ClockMode::Realtime => {
            let (rt, mono) = (realtime_ns(), monotonic_ns());
            if node.origin_ns < rt {
                eprintln!(
                    "warning: hw-io: connected {} ms after the run's origin; starting now",
                    (rt - node.origin_ns) / 1_000_000
                );
            }
            mono + node.origin_ns.saturating_sub(rt)
        }
    };
    for k in 0..cfg.steps() {
        if node.bus.stop_requested() {
            break;
        }
        if node.clock == ClockMode::Realtime {
            sleep_until(start_mono + k * dt_ns);
        } else {
            // Lockstep includes the logger: stay at most LOG_WINDOW periods ahead of what it has
            // recorded, well inside the channels' buffers, so a descheduled logger loses nothing.
            while k >= logged + LOG_WINDOW {
                match logged_rx.wait(Duration::from_millis(100))? {
                    Some(m) => logged = logged.max(m.periods),
                    None if node.bus.stop_requested() => return finish(&mut node),
                    None => node.set_state(node.status.state)?,
                }
            }
            while let Some(m) = logged_rx.try_recv()? {
                logged = logged.max(m.periods);
            }
        }
        let now = node.now(hw.now_ns());
        let mut s = hw.sense();
        if node.clock == ClockMode::Realtime {
            s.truth.publish_ns = now;
            if let Some(w) = s.wheels.as_mut() {
                w.publish_ns = now;
            }
            if let Some(g) = s.gps.as_mut() {
                g.publish_ns = now;
            }
        }
        if let Some(w) = &s.wheels {
            wheels_tx.send(w)?;
        }
        if let Some(g) = &s.gps {
            gps_tx.send(g)?;
        }
        // The true pose closes the period's sensor messages.
        truth_tx.send(&s.truth)?;
        let mut latency = None;
        match node.clock {
            ClockMode::Lockstep => {
                // The plant advances only once this period's command has arrived.
                loop {
                    match cmd_rx.wait(Duration::from_millis(100))? {
                        Some(c) if c.seq == k => {
                            watchdog.on_command(&c, now);
                            break;
                        }
                        Some(_) => continue,
                        None if node.bus.stop_requested() => return finish(&mut node),
                        // Still alive, just waiting: keep the heartbeat going.
                        None => node.set_state(node.status.state)?,
                    }
                }
            }
            ClockMode::Realtime => {
                // Take every command that arrives until just before the next tick; the one of
                // this period is measured.
                let next_tick = start_mono + (k + 1) * dt_ns;
                let mut lat = LatencyMsg {
                    seq: k,
                    valid_ns: s.truth.valid_ns,
                    pose_to_command_ns: -1,
                    command_to_applied_ns: -1,
                    deadline_miss: true,
                    ..Default::default()
                };
                loop {
                    let left = next_tick.saturating_sub(monotonic_ns() + 100_000);
                    if left == 0 {
                        break;
                    }
                    // Short waits: the listener's timed wait can overshoot by milliseconds, a
                    // late tick costs more than a few extra wake-ups.
                    if let Some(c) = cmd_rx.wait(Duration::from_nanos(left.min(500_000)))? {
                        let taken = realtime_ns();
                        if watchdog.on_command(&c, taken) && c.seq == k {
                            lat.pose_to_command_ns = c.publish_ns as i64 - c.valid_ns as i64;
                            lat.command_to_applied_ns = taken as i64 - c.publish_ns as i64;
                            lat.deadline_miss = false;
                            // This period's command is in; sleep precisely to the next tick.
                            break;
                        }
                    }
                }
                latency = Some(lat);
            }
        }
        let (tw, st) = watchdog.output(node.now(now), dt);
        if let Some(mut lat) = latency {
            lat.applied_v = tw.v;
            lat.applied_omega = tw.omega;
            lat.watchdog = st as u32;
            lat.publish_ns = realtime_ns();
            latency_tx.send(&lat)?;
        }
        node.status.watchdog_fired = watchdog.fired;
        node.status.rejected = watchdog.rejected_non_finite;
        node.status.periods = k + 1;
        let stopped = st == WatchdogState::Stopped;
        node.status.flags = if stopped {
            furrow_runtime::msg::status_flags::COMMAND_WATCHDOG
        } else {
            0
        };
        node.set_state(if stopped {
            state::DEGRADED
        } else {
            state::RUNNING
        })?;
        hw.actuate(Twist {
            v: tw.v,
            omega: tw.omega,
        });
    }
    finish(&mut node)
}

fn finish(node: &mut Node) -> Result<()> {
    if node.clock == ClockMode::Realtime {
        eprintln!(
            "hw-io: {} periods, command watchdog fired {} times",
            node.status.periods, node.status.watchdog_fired
        );
    }
    node.status.state = state::STOPPING;
    node.publish_status()
}
