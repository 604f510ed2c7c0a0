//! `furrow hw-io`: the hardware side. Each period it publishes the encoder readings and GPS
//! fixes and the period's closing message — the true pose for the simulated hardware, a
//! [`TickMsg`] for real devices — and applies the period's command through the watchdog. One
//! loop for both, over [`Hardware`].

use std::time::Duration;

use furrow_control::config::{CommandSource, Config, HwKind};
use furrow_control::geometry::Twist;
use furrow_control::kinematics::Limits;
use furrow_control::msg::{
    command_source, state, status_flags, topic, CommandMsg, CommandSourceMsg, DeviceStatusMsg,
    GpsFixMsg, LatencyMsg, PoseMsg, Process, StatusMsg, TickMsg, WheelsMsg,
};
use furrow_control::watchdog::{CommandWatchdog, WatchdogState};
use furrow_hw_io::serial_hardware::SerialHardware;
use furrow_hw_io::sim_hardware::SimHardware;
use furrow_hw_io::Hardware;

use super::node::{Node, NodeOptions};
use crate::clock::{monotonic_ns, realtime_ns, sleep_until, ClockMode};
use crate::error::{Error, Result};
use crate::ipc::{Port, Receiver, Sender};
use crate::wakeup::PeriodicWait;

/// The devices whose loss ends a run, each timed on its own.
const DEVICE_BITS: [u32; 2] = [status_flags::GPS_PORT_DOWN, status_flags::MOTOR_PORT_DOWN];

/// How far (periods) hw-io may run ahead of the logger in lockstep; below `ipc::BUFFER`.
const LOG_WINDOW: u64 = 256;

/// Runs the hw-io process until the scenario's duration is done or a stop is requested.
pub fn run(opts: &NodeOptions) -> Result<()> {
    let node = Node::start(opts, Process::HwIo)?;
    let cfg = &node.scenario.config;
    match cfg.hw.kind {
        HwKind::Sim => {
            let hw = SimHardware::new(&node.scenario, node.origin_ns)?;
            run_loop(node, hw)
        }
        HwKind::Serial => {
            if node.clock != ClockMode::Realtime {
                return Err(Error::Run(
                    "hw.kind = \"serial\" drives real devices, which cannot wait for a simulated \
                     clock: run with --clock realtime"
                        .into(),
                ));
            }
            let hw = SerialHardware::new(cfg, realtime_ns)?;
            run_loop(node, hw)
        }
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
/// period `k` (whose pose was valid at `valid_ns`, whose tick's deadline is `tick_ns` on the
/// wall clock, whose sensors were read at `sensed_ns`) is measured, and ends the wait. For
/// the first `poll` it polls for it without blocking (`runtime.spin_cpu`). With `teleop`'s
/// limits (teleop drives: its commands answer no period) it takes each command, within those
/// limits, until the tick.
fn wait_command_realtime(
    wake: &mut PeriodicWait,
    cmd_rx: &Receiver<CommandMsg>,
    watchdog: &mut CommandWatchdog,
    (k, teleop): (u64, Option<&Limits>),
    (valid_ns, tick_ns, sensed_ns): (u64, u64, u64),
    (next_tick, poll): (u64, Duration),
) -> Result<LatencyMsg> {
    // Teleop comes at its own rate, 10–50 Hz: nothing to spin for.
    let poll = if teleop.is_some() {
        Duration::ZERO
    } else {
        poll
    };
    // Never past the moment the loop must stop taking commands for this tick.
    let poll_until = std::time::Instant::now()
        + poll.min(Duration::from_nanos(
            next_tick.saturating_sub(monotonic_ns() + 100_000),
        ));
    let mut lat = LatencyMsg {
        seq: k,
        valid_ns,
        pose_to_command_ns: -1,
        command_to_applied_ns: -1,
        sensed_to_applied_ns: -1,
        deadline_miss: teleop.is_none(),
        source: match teleop {
            Some(_) => command_source::TELEOP,
            None => command_source::CONTROLLER,
        },
        ..Default::default()
    };
    loop {
        let left = next_tick.saturating_sub(monotonic_ns() + 100_000);
        if left == 0 {
            return Ok(lat);
        }
        // Short waits: the listener's timed wait can overshoot by milliseconds, a late tick
        // costs more than a few extra wake-ups.
        let got = if std::time::Instant::now() < poll_until {
            wake.poll_until(cmd_rx, poll_until)?
        } else {
            wake.wait(cmd_rx, Duration::from_nanos(left.min(500_000)))?
        };
        if let Some(c) = got {
            let taken = realtime_ns();
            if let Some(limits) = teleop {
                watchdog.on_command(&furrow_control::teleop::limit(&c, limits), taken);
            } else if watchdog.on_command(&c, taken) && c.seq == k {
                lat.pose_to_command_ns = c.publish_ns as i64 - tick_ns as i64;
                lat.command_to_applied_ns = taken as i64 - c.publish_ns as i64;
                lat.sensed_to_applied_ns = taken as i64 - sensed_ns as i64;
                lat.deadline_miss = false;
                // This period's command is in; sleep precisely to the next tick.
                return Ok(lat);
            }
        }
    }
}

fn command_watchdog(cfg: &Config) -> CommandWatchdog {
    CommandWatchdog::new(
        cfg.runtime.command_timeout_s,
        cfg.robot.track_width_m,
        cfg.robot.max_wheel_accel_mps2,
    )
}

/// Teleop's inputs from the ROS 2 bridge (`[ros2] teleop = true`), the source in force, and
/// the speed limit every teleop command is held to here, whoever published it.
struct TeleopIn {
    commands: Receiver<CommandMsg>,
    switches: Receiver<CommandSourceMsg>,
    source: CommandSource,
    limits: Limits,
}

impl TeleopIn {
    /// Takes the source switches that came, the last of them counting; on a change, hands
    /// the watchdog to the new source with its timeout. Then drains the commands (and the
    /// wake-ups) of the source not in force, so that none is ever applied, nor left queued
    /// for a later switch.
    fn poll(
        &mut self,
        cfg: &Config,
        watchdog: &mut CommandWatchdog,
        controller: &Receiver<CommandMsg>,
        now_ns: u64,
    ) -> Result<()> {
        let mut asked = None;
        while let Some(m) = self.switches.try_recv()? {
            asked = Some(m);
        }
        match asked.map(|m| (m, CommandSource::from_wire(m.source))) {
            // From the moment the switch was asked for (the sender's clock, as the commands
            // that follow it are stamped), not the later one it is taken at: a command sent
            // just after the switch belongs to the new source.
            Some((m, Some(s))) if s != self.source => {
                self.source = s;
                watchdog.switch_source(source_timeout(cfg, s), m.publish_ns.min(now_ns));
                eprintln!("hw-io: the wheels follow the {} from now", s.name());
            }
            Some((m, None)) => eprintln!("hw-io: unknown command source {} ignored", m.source),
            _ => {}
        }
        let idle = match self.source {
            CommandSource::Teleop => controller,
            CommandSource::Controller => &self.commands,
        };
        while idle.try_recv()?.is_some() {}
        idle.drain_wake_ups()?;
        Ok(())
    }

    /// The limits teleop's commands are held to while it drives.
    fn driving(&self) -> Option<&Limits> {
        (self.source == CommandSource::Teleop).then_some(&self.limits)
    }
}

/// The watchdog's timeout while `source` commands.
fn source_timeout(cfg: &Config, source: CommandSource) -> f64 {
    match source {
        CommandSource::Controller => cfg.runtime.command_timeout_s,
        CommandSource::Teleop => cfg.ros2.teleop_timeout_s,
    }
}

/// What closes a period: the simulator's truth, or real hardware's tick.
enum Closer {
    Truth(Sender<PoseMsg>),
    Tick(Sender<TickMsg>),
}

/// The ports of hw-io.
struct Ports {
    wheels: Sender<WheelsMsg>,
    gps: Sender<GpsFixMsg>,
    closer: Closer,
    /// Real devices only.
    devices: Option<Sender<DeviceStatusMsg>>,
    commands: Receiver<CommandMsg>,
    latency: Sender<LatencyMsg>,
    /// The simulator only: the logger's progress, which paces lockstep.
    logged: Option<Receiver<StatusMsg>>,
    teleop: Option<TeleopIn>,
}

impl Ports {
    /// Creates the ports in a fixed order, waits for their receivers and connects.
    fn open(node: &mut Node, simulated: bool) -> Result<Ports> {
        let bus = &node.bus;
        let wheels = bus.sender::<WheelsMsg>(topic::WHEELS)?;
        let gps = bus.sender::<GpsFixMsg>(topic::GPS)?;
        let closer = if simulated {
            Closer::Truth(bus.sender::<PoseMsg>(topic::POSE_TRUTH)?)
        } else {
            Closer::Tick(bus.sender::<TickMsg>(topic::TICK)?)
        };
        let devices = (!simulated)
            .then(|| bus.sender::<DeviceStatusMsg>(topic::DEVICES))
            .transpose()?;
        let commands = bus.receiver::<CommandMsg>(topic::COMMAND)?;
        let latency = bus.sender::<LatencyMsg>(topic::LATENCY)?;
        let logged = simulated
            .then(|| bus.receiver::<StatusMsg>(topic::LOGGED))
            .transpose()?;
        let ros2 = &node.scenario.config.ros2;
        let teleop = if ros2.teleop {
            Some(TeleopIn {
                commands: bus.receiver::<CommandMsg>(topic::TELEOP)?,
                switches: bus.receiver::<CommandSourceMsg>(topic::COMMAND_SOURCE)?,
                source: ros2.command_source,
                limits: Limits::of(&node.scenario.config.robot),
            })
        } else {
            None
        };
        // Estimator and logger read every sensor channel; the estimator the tick, the logger
        // the device counters.
        let mut expected: Vec<(&dyn Port, usize)> = vec![(&wheels, 2), (&gps, 2)];
        match &closer {
            Closer::Truth(t) => expected.push((t, 2)),
            Closer::Tick(t) => expected.push((t, 1)),
        }
        if let Some(d) = &devices {
            expected.push((d, 1));
        }
        node.wait_connected(&expected)?;
        // The logger reads the latency records; it may be gone, so nothing is expected of them.
        latency.update_connections()?;
        Ok(Ports {
            wheels,
            gps,
            closer,
            devices,
            commands,
            latency,
            logged,
            teleop,
        })
    }
}

/// The loop of hw-io on any hardware.
fn run_loop<H: Hardware>(mut node: Node, mut hw: H) -> Result<()> {
    let cfg = node.scenario.config.clone();
    let realtime = node.clock == ClockMode::Realtime;
    cfg.ros2.check_clock(node.clock)?;
    let mut ports = Ports::open(&mut node, hw.simulated())?;
    let dt = cfg.sim.control_period_s;
    let dt_ns = cfg.sim.period_ns();
    let mut watchdog = command_watchdog(&cfg);
    if let Some(t) = &ports.teleop {
        if t.source != CommandSource::Controller {
            // Nothing published before the run's origin drives it.
            watchdog.switch_source(source_timeout(&cfg, t.source), node.origin_ns);
        }
    }
    // With a core for the control path, the command is polled for (a quarter period at most:
    // a command that does not come must not take hw-io's core for the whole period).
    let poll_command = match cfg.runtime.spin_cpu {
        Some(_) if realtime => Duration::from_nanos(dt_ns / 4),
        _ => Duration::ZERO,
    };
    let start_mono = if realtime {
        crate::realtime::apply(Process::HwIo.name(), &cfg.runtime.rt_for(Process::HwIo));
        let start = realtime_start(&node);
        // Up to the origin, in steps that keep the heartbeat going.
        while monotonic_ns() + 100_000_000 < start {
            std::thread::sleep(Duration::from_millis(100));
            node.set_state(node.status.state)?;
        }
        sleep_until(start);
        start
    } else {
        monotonic_ns()
    };
    hw.start();
    // The logger's progress; `None` once it died (lockstep goes on without its window).
    let mut logged = Some(0u64);
    let mut last_devices_mono = 0u64;
    let mut last_device_flags = 0u32;
    let mut last_error: Option<String> = None;
    let mut missed = 0u64;
    let skip_after_ns = (cfg.runtime.command_timeout_s * 1e9) as u64;
    let stall_ns = (cfg.runtime.stall_timeout_s * 1e9) as u64;
    // Since when (monotonic) each device's port has been down: GPS, motor.
    let mut down_since: [Option<u64>; 2] = [None, None];
    let mut k = 0u64;
    while k < cfg.steps() {
        if node.bus.stop_requested() {
            break;
        }
        if realtime {
            // Periods over for longer than the command timeout (this process was stopped or
            // starved) are skipped, not run back to back: their commands are stale, and the
            // robot must get the command of now, never a burst of old ones. A shorter delay is
            // caught up, as any real-time loop does after an overrun.
            let late_ns = monotonic_ns().saturating_sub(start_mono + k * dt_ns);
            if late_ns > skip_after_ns {
                let due = k + late_ns / dt_ns;
                missed += due - k;
                eprintln!(
                    "hw-io: {} periods missed (late by {} ms); resuming at period {due}",
                    due - k,
                    late_ns / 1_000_000
                );
                k = due;
                // On /status now, not only at the end: an operator watching sees the overrun.
                node.status.dropped = missed;
                if k >= cfg.steps() {
                    break;
                }
            }
            sleep_until(start_mono + k * dt_ns);
        } else if let (Some(logged_rx), Some(done)) = (&ports.logged, logged.as_mut()) {
            // Lockstep includes the logger: stay at most LOG_WINDOW periods ahead of what it has
            // recorded, well inside the channels' buffers, so a descheduled logger loses nothing.
            while k >= *done + LOG_WINDOW {
                match logged_rx.wait(Duration::from_millis(100))? {
                    Some(m) => *done = (*done).max(m.periods),
                    None if node.bus.stop_requested() => return finish(&mut node, &mut hw, &ports),
                    None if !node.bus.peer_alive(Process::Logger.name())? => {
                        eprintln!(
                            "hw-io: the logger is gone at period {k}; lockstep goes on without \
                             waiting for it (the log ends at period {done})"
                        );
                        break;
                    }
                    None => node.waiting(logged_rx)?,
                }
            }
            if k >= *done + LOG_WINDOW {
                logged = None;
            } else {
                while let Some(m) = logged_rx.try_recv()? {
                    *done = (*done).max(m.periods);
                }
            }
            node.status.waiting_on = 0;
        }
        let valid_ns = node.origin_ns + k * dt_ns;
        // In real time, the tick's deadline on the wall clock as it reads now, which the
        // latency is measured from: the schedule runs on CLOCK_MONOTONIC, and CLOCK_REALTIME
        // may be slewed or stepped against it (NTP), so the nominal `valid_ns` drifts from the
        // stamps taken with `realtime_ns` (by 0.5 % on the 2-vCPU VM on 2026-12-17).
        let tick_ns = if realtime {
            let late = monotonic_ns().saturating_sub(start_mono + k * dt_ns);
            realtime_ns().saturating_sub(late)
        } else {
            valid_ns
        };
        // In real time: the moment the sensors are read.
        let now = node.now(valid_ns);
        let s = hw.sense(now);
        if let Some(w) = &s.wheels {
            ports.wheels.send(w)?;
        }
        if let Some(g) = &s.gps {
            ports.gps.send(g)?;
        }
        // The closing message follows the period's sensor messages.
        match (&ports.closer, &s.truth) {
            (Closer::Truth(tx), Some(t)) => tx.send(t)?,
            (Closer::Tick(tx), _) => tx.send(&TickMsg {
                seq: k,
                valid_ns,
                publish_ns: realtime_ns(),
            })?,
            (Closer::Truth(_), None) => {
                return Err(Error::Run(
                    "hw-io: the simulated hardware reported no true pose".into(),
                ))
            }
        }
        // A device gone stops the wheels at once, not after the command timeout: the motor
        // controller cannot be commanded, and a pose without a receiver drifts unchecked.
        let down = hw.ports_down();
        watchdog.hold(down != 0, now);
        let latency = if realtime {
            let next_tick = start_mono + (k + 1) * dt_ns;
            let (rx, teleop) = match ports.teleop.as_mut() {
                Some(t) => {
                    t.poll(&cfg, &mut watchdog, &ports.commands, now)?;
                    match t.driving() {
                        Some(limits) => (&t.commands, Some(limits)),
                        None => (&ports.commands, None),
                    }
                }
                None => (&ports.commands, None),
            };
            Some(wait_command_realtime(
                &mut node.wake,
                rx,
                &mut watchdog,
                (k, teleop),
                (valid_ns, tick_ns, now),
                (next_tick, poll_command),
            )?)
        } else {
            // The plant advances only once this period's command has arrived.
            loop {
                match ports.commands.wait(Duration::from_millis(100))? {
                    Some(c) if c.seq == k => {
                        watchdog.on_command(&c, now);
                        break;
                    }
                    Some(_) => continue,
                    None if node.bus.stop_requested() => return finish(&mut node, &mut hw, &ports),
                    // Still alive, just waiting: keep the heartbeat going.
                    None => node.waiting(&ports.commands)?,
                }
            }
            node.status.waiting_on = 0;
            None
        };
        let (tw, wst) = watchdog.output(node.now(now), dt);
        hw.actuate(
            Twist {
                v: tw.v,
                omega: tw.omega,
            },
            wst == WatchdogState::Stopped,
        );
        if let Some(mut lat) = latency {
            lat.applied_v = tw.v;
            lat.applied_omega = tw.omega;
            lat.watchdog = wst as u32;
            lat.publish_ns = realtime_ns();
            ports.latency.send(&lat)?;
        }
        // A device gone for the stall timeout ends the run, once the wheels are at zero. Each
        // has its own clock, so the message names the one that has been gone that long.
        let mono = monotonic_ns();
        for (since, bit) in down_since.iter_mut().zip(DEVICE_BITS) {
            if down & bit == 0 {
                *since = None;
                continue;
            }
            let t0 = *since.get_or_insert(mono);
            if mono - t0 >= stall_ns && tw.v == 0.0 && tw.omega == 0.0 {
                let what = hw.describe_ports(bit);
                node.status.periods = k + 1;
                finish(&mut node, &mut hw, &ports)?;
                return Err(Error::Run(format!(
                    "hw-io: {what} unavailable for {} s (runtime.stall_timeout_s): the wheels \
                     are stopped and the run ends; check the device's cable and power",
                    cfg.runtime.stall_timeout_s
                )));
            }
        }
        let device_flags = hw.flags(now);
        if let Some(e) = hw.take_error() {
            // Each new kind of device error once, not once per period.
            if last_error.as_deref() != Some(e.as_str()) {
                eprintln!("hw-io: {e}");
                last_error = Some(e);
            }
        }
        if let Some(tx) = &ports.devices {
            let mono = monotonic_ns();
            if device_flags != last_device_flags || mono - last_devices_mono >= 1_000_000_000 {
                if device_flags != last_device_flags {
                    report_device_change(last_device_flags, device_flags);
                }
                if let Some(d) = hw.device_status(realtime_ns()) {
                    tx.send(&d)?;
                }
                last_devices_mono = mono;
                last_device_flags = device_flags;
            }
        }
        node.status.watchdog_fired = watchdog.fired;
        node.status.rejected = watchdog.rejected_non_finite;
        node.status.periods = k + 1;
        node.loop_started();
        let watchdog_flag = if wst == WatchdogState::Stopped {
            status_flags::COMMAND_WATCHDOG
        } else {
            0
        };
        let teleop_flag = match ports.teleop.as_ref().and_then(TeleopIn::driving) {
            Some(_) => status_flags::TELEOP,
            None => 0,
        };
        node.set_flags(watchdog_flag | teleop_flag | device_flags)?;
        k += 1;
    }
    node.status.dropped = missed;
    finish(&mut node, &mut hw, &ports)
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

/// Stops the devices, publishes their last counters and the final STOPPING status.
fn finish<H: Hardware>(node: &mut Node, hw: &mut H, ports: &Ports) -> Result<()> {
    hw.shutdown();
    if let Some(tx) = &ports.devices {
        if let Some(d) = hw.device_status(realtime_ns()) {
            tx.send(&d)?;
        }
    }
    if node.clock == ClockMode::Realtime {
        eprintln!(
            "hw-io: {} periods, command watchdog fired {} times",
            node.status.periods, node.status.watchdog_fired
        );
    }
    node.status.state = state::STOPPING;
    node.publish_status()
}
