//! `furrow hw-io`: the hardware side. Publishes encoder readings, GPS fixes and the period's
//! closing message each period — the true pose for the simulated hardware, a [`TickMsg`] for
//! real devices — and applies wheel commands through the watchdog.

use anyhow::{bail, Result};
use std::time::Duration;

use furrow_hw_io::serial_hardware::SerialHardware;
use furrow_hw_io::sim_hardware::SimHardware;
use furrow_runtime::config::HwKind;
use furrow_runtime::geometry::Twist;
use furrow_runtime::ipc::Receiver;
use furrow_runtime::msg::{
    process, state, status_flags, topic, CommandMsg, DeviceStatusMsg, GpsFixMsg, LatencyMsg,
    PoseMsg, StatusMsg, TickMsg, WheelsMsg,
};
use furrow_runtime::watchdog::{CommandWatchdog, WatchdogState};

use super::clock::{apply_realtime, monotonic_ns, realtime_ns, sleep_until, ClockMode};
use super::common::{Node, NodeArgs};

/// How far (periods) hw-io may run ahead of the logger in lockstep; below `ipc::BUFFER`.
const LOG_WINDOW: u64 = 256;

/// Runs the hw-io process until the scenario's duration is done or a stop is requested.
pub fn run(args: NodeArgs) -> Result<()> {
    let node = Node::start(&args, process::HW_IO)?;
    match node.cfg.hw.kind {
        HwKind::Sim => run_sim(node),
        HwKind::Serial => run_serial(node),
    }
}

/// Period 0 starts at the launcher's origin (CLOCK_REALTIME), on CLOCK_MONOTONIC.
fn realtime_start(node: &Node) -> u64 {
    let (rt, mono) = (realtime_ns(), monotonic_ns());
    if node.origin_ns < rt {
        eprintln!(
            "warning: hw-io: connected {} ms after the run's origin; starting now",
            (rt - node.origin_ns) / 1_000_000
        );
    }
    mono + node.origin_ns.saturating_sub(rt)
}

/// Real time: takes every command that arrives until just before `next_tick`; the one of
/// period `k` (whose pose was valid at `valid_ns`) is measured.
fn wait_command_realtime(
    wake: &mut furrow_runtime::wakeup::PeriodicWait,
    cmd_rx: &Receiver<CommandMsg>,
    watchdog: &mut CommandWatchdog,
    k: u64,
    valid_ns: u64,
    next_tick: u64,
) -> Result<LatencyMsg> {
    let mut lat = LatencyMsg {
        seq: k,
        valid_ns,
        pose_to_command_ns: -1,
        command_to_applied_ns: -1,
        deadline_miss: true,
        ..Default::default()
    };
    loop {
        let left = next_tick.saturating_sub(monotonic_ns() + 100_000);
        if left == 0 {
            return Ok(lat);
        }
        // Short waits: the listener's timed wait can overshoot by milliseconds, a late tick
        // costs more than a few extra wake-ups.
        if let Some(c) = wake.wait(cmd_rx, Duration::from_nanos(left.min(500_000)))? {
            let taken = realtime_ns();
            if watchdog.on_command(&c, taken) && c.seq == k {
                lat.pose_to_command_ns = c.publish_ns as i64 - c.valid_ns as i64;
                lat.command_to_applied_ns = taken as i64 - c.publish_ns as i64;
                lat.deadline_miss = false;
                // This period's command is in; sleep precisely to the next tick.
                return Ok(lat);
            }
        }
    }
}

/// The control period in s and ns.
fn period(cfg: &furrow_runtime::config::Config) -> (f64, u64) {
    let dt = cfg.sim.control_period_s;
    (dt, (dt * 1e9).round() as u64)
}

fn command_watchdog(cfg: &furrow_runtime::config::Config) -> CommandWatchdog {
    CommandWatchdog::new(
        cfg.runtime.command_timeout_s,
        cfg.robot.track_width_m,
        cfg.robot.max_wheel_accel_mps2,
    )
}

/// The watchdog's flag and the matching state.
fn watchdog_status(st: WatchdogState) -> (u32, u32) {
    if st == WatchdogState::Stopped {
        (status_flags::COMMAND_WATCHDOG, state::DEGRADED)
    } else {
        (0, state::RUNNING)
    }
}

fn run_sim(mut node: Node) -> Result<()> {
    let cfg = node.cfg.clone();
    let wheels_tx = node.bus.sender::<WheelsMsg>(topic::WHEELS)?;
    let gps_tx = node.bus.sender::<GpsFixMsg>(topic::GPS)?;
    let truth_tx = node.bus.sender::<PoseMsg>(topic::POSE_TRUTH)?;
    let cmd_rx = node.bus.receiver::<CommandMsg>(topic::COMMAND)?;
    let latency_tx = node.bus.sender::<LatencyMsg>(topic::LATENCY)?;
    let logged_rx = node.bus.receiver::<StatusMsg>(topic::LOGGED)?;
    let mut logged = 0u64;
    let mut hw = SimHardware::new(&cfg, node.origin_ns).map_err(anyhow::Error::msg)?;
    let (dt, dt_ns) = period(&cfg);
    let mut watchdog = command_watchdog(&cfg);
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
    let start_mono = match node.clock {
        ClockMode::Lockstep => monotonic_ns(),
        ClockMode::Realtime => realtime_start(&node),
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
                let next_tick = start_mono + (k + 1) * dt_ns;
                latency = Some(wait_command_realtime(
                    &mut node.wake,
                    &cmd_rx,
                    &mut watchdog,
                    k,
                    s.truth.valid_ns,
                    next_tick,
                )?);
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
        let (flags, st) = watchdog_status(st);
        node.status.flags = flags;
        node.set_state(st)?;
        hw.actuate(Twist {
            v: tw.v,
            omega: tw.omega,
        });
    }
    finish(&mut node)
}

/// Real devices, real time: wheel feedback and fixes in, wheel speeds out, device counters
/// on `/status/devices`.
fn run_serial(mut node: Node) -> Result<()> {
    if node.clock != ClockMode::Realtime {
        bail!(
            "hw.kind = \"serial\" drives real devices, which cannot wait for a simulated clock: \
             run with --clock realtime"
        );
    }
    let cfg = node.cfg.clone();
    let wheels_tx = node.bus.sender::<WheelsMsg>(topic::WHEELS)?;
    let gps_tx = node.bus.sender::<GpsFixMsg>(topic::GPS)?;
    let tick_tx = node.bus.sender::<TickMsg>(topic::TICK)?;
    let devices_tx = node.bus.sender::<DeviceStatusMsg>(topic::DEVICES)?;
    let cmd_rx = node.bus.receiver::<CommandMsg>(topic::COMMAND)?;
    let latency_tx = node.bus.sender::<LatencyMsg>(topic::LATENCY)?;
    let mut hw = SerialHardware::new(&cfg, realtime_ns).map_err(anyhow::Error::msg)?;
    let (dt, dt_ns) = period(&cfg);
    let mut watchdog = command_watchdog(&cfg);
    node.wait_connected(&[
        ("wheels", &|| wheels_tx.receivers(), 2),
        ("gps", &|| gps_tx.receivers(), 2),
        ("tick", &|| tick_tx.receivers(), 1),
        ("status/devices", &|| devices_tx.receivers(), 1),
    ])?;
    wheels_tx.update_connections()?;
    gps_tx.update_connections()?;
    tick_tx.update_connections()?;
    devices_tx.update_connections()?;
    latency_tx.update_connections()?;
    apply_realtime("hw-io", &cfg.runtime.rt_for("hw-io"));
    let start_mono = realtime_start(&node);
    sleep_until(start_mono);
    hw.discard_fixes();
    let mut last_devices_mono = 0u64;
    let mut last_device_flags = 0u32;
    let mut last_error: Option<String> = None;
    for k in 0..cfg.steps() {
        if node.bus.stop_requested() {
            break;
        }
        sleep_until(start_mono + k * dt_ns);
        let now = realtime_ns();
        let s = hw.sense(now);
        if let Some(w) = &s.wheels {
            wheels_tx.send(w)?;
        }
        if let Some(g) = &s.gps {
            gps_tx.send(g)?;
        }
        let valid_ns = node.origin_ns + k * dt_ns;
        tick_tx.send(&TickMsg {
            seq: k,
            valid_ns,
            publish_ns: realtime_ns(),
        })?;
        let next_tick = start_mono + (k + 1) * dt_ns;
        let mut lat = wait_command_realtime(
            &mut node.wake,
            &cmd_rx,
            &mut watchdog,
            k,
            valid_ns,
            next_tick,
        )?;
        let (tw, wst) = watchdog.output(realtime_ns(), dt);
        hw.actuate(
            Twist {
                v: tw.v,
                omega: tw.omega,
            },
            wst == WatchdogState::Stopped,
        );
        lat.applied_v = tw.v;
        lat.applied_omega = tw.omega;
        lat.watchdog = wst as u32;
        lat.publish_ns = realtime_ns();
        latency_tx.send(&lat)?;
        let device_flags = hw.flags(now);
        let (wflags, mut st) = watchdog_status(wst);
        if device_flags != 0 {
            st = state::DEGRADED;
        }
        if let Some(e) = hw.last_error.take() {
            // Each new kind of device error once, not once per period.
            if last_error.as_deref() != Some(e.as_str()) {
                eprintln!("hw-io: {e}");
                last_error = Some(e);
            }
        }
        let mono = monotonic_ns();
        if device_flags != last_device_flags || mono - last_devices_mono >= 1_000_000_000 {
            if device_flags != last_device_flags {
                report_device_change(last_device_flags, device_flags);
            }
            devices_tx.send(&hw.status(realtime_ns()))?;
            last_devices_mono = mono;
            last_device_flags = device_flags;
        }
        node.status.watchdog_fired = watchdog.fired;
        node.status.rejected = watchdog.rejected_non_finite;
        node.status.periods = k + 1;
        node.status.flags = wflags | device_flags;
        node.set_state(st)?;
    }
    hw.shutdown();
    devices_tx.send(&hw.status(realtime_ns()))?;
    finish(&mut node)
}

/// One line per device state change, for the operator.
fn report_device_change(old: u32, new: u32) {
    for (bit, what) in [
        (
            status_flags::GPS_PORT_DOWN,
            "GPS port down (reopening with backoff)",
        ),
        (status_flags::GPS_SILENT, "no GPS fix for 1 s"),
        (
            status_flags::MOTOR_PORT_DOWN,
            "motor controller down or not armed",
        ),
    ] {
        if new & bit != 0 && old & bit == 0 {
            eprintln!("hw-io: {what}");
        } else if new & bit == 0 && old & bit != 0 {
            eprintln!("hw-io: {what}: recovered");
        }
    }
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
