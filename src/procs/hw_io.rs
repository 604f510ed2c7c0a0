//! `furrow hw-io`: the hardware side. Publishes encoder readings, GPS fixes and (simulated
//! hardware only) the true pose each period; applies wheel commands through the watchdog.

use anyhow::Result;
use std::time::Duration;

use furrow_hw_io::sim_hardware::SimHardware;
use furrow_runtime::geometry::Twist;
use furrow_runtime::msg::{process, state, topic, CommandMsg, GpsFixMsg, PoseMsg, WheelsMsg};
use furrow_runtime::watchdog::{CommandWatchdog, WatchdogState};

use super::clock::{apply_realtime, monotonic_ns, realtime_ns, sleep_until, ClockMode};
use super::common::{Node, NodeArgs};

/// Runs the hw-io process until the scenario's duration is done or a stop is requested.
pub fn run(args: NodeArgs) -> Result<()> {
    let mut node = Node::start(&args, process::HW_IO)?;
    let cfg = node.cfg.clone();
    let wheels_tx = node.bus.sender::<WheelsMsg>(topic::WHEELS)?;
    let gps_tx = node.bus.sender::<GpsFixMsg>(topic::GPS)?;
    let truth_tx = node.bus.sender::<PoseMsg>(topic::POSE_TRUTH)?;
    let cmd_rx = node.bus.receiver::<CommandMsg>(topic::COMMAND)?;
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
    if node.clock == ClockMode::Realtime {
        apply_realtime(
            "hw-io",
            cfg.runtime.sched_fifo_priority,
            cfg.runtime.mlockall,
        );
    }
    let start_mono = monotonic_ns();
    for k in 0..cfg.steps() {
        if node.bus.stop_requested() {
            break;
        }
        if node.clock == ClockMode::Realtime {
            sleep_until(start_mono + k * dt_ns);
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
                        None => continue,
                    }
                }
            }
            ClockMode::Realtime => {
                // Take every command that arrives until just before the next tick.
                let next_tick = start_mono + (k + 1) * dt_ns;
                loop {
                    let left = next_tick.saturating_sub(monotonic_ns() + 100_000);
                    if left == 0 {
                        break;
                    }
                    if let Some(c) = cmd_rx.wait(Duration::from_nanos(left))? {
                        watchdog.on_command(&c, realtime_ns());
                    }
                }
            }
        }
        let (tw, st) = watchdog.output(now, dt);
        node.status.watchdog_fired = watchdog.fired;
        node.status.rejected = watchdog.rejected_non_finite;
        node.status.periods = k + 1;
        node.set_state(if st == WatchdogState::Stopped {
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
    node.status.state = state::STOPPING;
    node.publish_status()
}
