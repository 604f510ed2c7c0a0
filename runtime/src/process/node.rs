//! What every process shares: its options, scenario, bus, clock and status reporting.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use furrow_control::msg::{state, topic, Process, Stamped, StatusMsg};
use furrow_control::Scenario;

use crate::clock::{monotonic_ns, realtime_ns, ClockMode};
use crate::error::{Error, Result};
use crate::ipc::{Bus, Port, Receiver, Sender, ZeroCopySend};
use crate::wakeup::PeriodicWait;

/// What starts a process (`furrow hw-io|estimator|reference|controller|logger CONFIG …`).
#[derive(Clone, Debug)]
pub struct NodeOptions {
    /// The scenario (TOML).
    pub config: PathBuf,
    /// Overrides of config fields (`key=value`).
    pub set: Vec<String>,
    /// The clock of the run.
    pub clock: ClockMode,
    /// iceoryx2 `global.prefix` (the launcher gives each run its own).
    pub prefix: Option<String>,
    /// Origin of the run clock (ns since the Unix epoch); `None`: the config's epoch.
    pub origin_ns: Option<u64>,
    /// Estimator only: the last pose of its predecessor, to resume from.
    pub resume_pose: Option<furrow_control::msg::PoseMsg>,
}

/// Messages lost on a channel that one publisher numbers, from the gaps in `seq`.
#[derive(Debug, Default, Clone, Copy)]
pub struct SeqGaps {
    next: Option<u64>,
    /// Numbers skipped so far: overwritten in a full channel, or never sent.
    pub lost: u64,
}

impl SeqGaps {
    /// A message numbered `seq` arrived.
    #[inline]
    pub fn seen(&mut self, seq: u64) {
        if let Some(next) = self.next {
            self.lost += seq.saturating_sub(next);
        }
        self.next = Some(seq + 1);
    }
}

/// Periods of start-up: the first sends of each channel (iceoryx2's lazy connections) and the
/// recycling allocator's free lists filling up.
pub const WARM_UP_PERIODS: u64 = 100;

/// A started process: scenario, bus, clock and status publisher.
pub struct Node {
    pub process: Process,
    pub scenario: Scenario,
    pub bus: Bus,
    pub clock: ClockMode,
    pub origin_ns: u64,
    status_tx: Sender<StatusMsg>,
    pub status: StatusMsg,
    last_status_mono: u64,
    /// Flags of the last published status: a change is published at once.
    published_flags: u32,
    /// How this process waits for its periodic input.
    pub wake: PeriodicWait,
    /// Status at least this often (ns), for the launcher's hang detection.
    heartbeat_ns: u64,
    /// The process's allocations when its loop began ([`Node::loop_started`]).
    heap_base: Option<crate::recycling_alloc::Counts>,
}

impl Node {
    /// Loads the scenario and joins the robot's bus as `process`.
    pub fn start(opts: &NodeOptions, process: Process) -> Result<Self> {
        Self::join(opts, Scenario::load(&opts.config, &opts.set)?, process)
    }

    /// Joins the robot's bus as `process`, on a loaded scenario. The real-time settings are
    /// applied by the process's host only (a composed node shares its host's).
    pub fn join(opts: &NodeOptions, scenario: Scenario, process: Process) -> Result<Self> {
        let cfg = &scenario.config;
        let name = process.name();
        let bus = Bus::new(&cfg.robot.name, name, opts.prefix.as_deref())
            .map_err(|e| {
                e.within(format!(
                    "{name}: cannot join the bus of robot '{}'",
                    cfg.robot.name
                ))
            })?
            .over(cfg.runtime.transport);
        let origin_ns = opts.origin_ns.unwrap_or(cfg.sim.origin_ns());
        let status_tx = bus.sender::<StatusMsg>(topic::STATUS)?;
        let realtime = opts.clock == ClockMode::Realtime;
        let wake =
            if realtime && cfg.runtime.spin_cpu.is_some() && process == cfg.runtime.path_start() {
                PeriodicWait::polling()
            } else {
                PeriodicWait::new(
                    Duration::from_secs_f64(cfg.sim.control_period_s),
                    match opts.clock {
                        // Lockstep has no period in wall time to predict from.
                        ClockMode::Lockstep => Duration::ZERO,
                        ClockMode::Realtime => Duration::from_secs_f64(cfg.runtime.spin_us * 1e-6),
                    },
                )
            };
        let status = StatusMsg {
            process: process as u32,
            state: state::STARTING,
            ..Default::default()
        };
        let heartbeat_ns = (cfg.runtime.heartbeat_s() * 1e9) as u64;
        let mut n = Node {
            process,
            scenario,
            bus,
            clock: opts.clock,
            origin_ns,
            status_tx,
            status,
            last_status_mono: 0,
            published_flags: 0,
            wake,
            heartbeat_ns,
            heap_base: None,
        };
        // hw-io applies its settings itself once connected, just before its first tick.
        if realtime && process != Process::HwIo && cfg_host(&n.scenario, process) {
            crate::realtime::apply(name, &n.scenario.config.runtime.rt_for(process));
        }
        n.publish_status()?;
        Ok(n)
    }

    /// The process's current time: simulated (`sim_ns`) in lockstep, CLOCK_REALTIME otherwise.
    pub fn now(&self, sim_ns: u64) -> u64 {
        match self.clock {
            ClockMode::Lockstep => sim_ns,
            ClockMode::Realtime => realtime_ns(),
        }
    }

    /// Publishes the status now.
    pub fn publish_status(&mut self) -> Result<()> {
        let ns = realtime_ns();
        self.status.seq += 1;
        self.status.valid_ns = ns;
        self.status.publish_ns = ns;
        self.status_tx.send(&self.status)?;
        self.published_flags = self.status.flags;
        self.last_status_mono = monotonic_ns();
        Ok(())
    }

    /// A period is done: from the end of start-up on ([`WARM_UP_PERIODS`]), what the process
    /// allocates is reported on `/status`.
    pub fn loop_started(&mut self) {
        if self.status.periods >= WARM_UP_PERIODS {
            self.heap_base
                .get_or_insert_with(crate::recycling_alloc::process_counts);
        }
    }

    /// Sets the state, publishing on change and at least every `runtime.heartbeat_s()`.
    pub fn set_state(&mut self, s: u32) -> Result<()> {
        if let Some(b) = self.heap_base {
            let now = crate::recycling_alloc::process_counts();
            self.status.heap_system = now.system - b.system;
            self.status.heap_recycled = (now.calls - b.calls) - self.status.heap_system;
        }
        if s != self.status.state
            || self.status.flags != self.published_flags
            || monotonic_ns().saturating_sub(self.last_status_mono) > self.heartbeat_ns
        {
            self.status.state = s;
            self.publish_status()?;
        }
        Ok(())
    }

    /// Sets the flags and the state they imply (degraded while any is set).
    pub fn set_flags(&mut self, flags: u32) -> Result<()> {
        self.status.flags = flags;
        let s = if flags != 0 {
            state::DEGRADED
        } else {
            state::RUNNING
        };
        self.set_state(s)
    }

    /// Still waiting on `rx` after a wait timed out: says so in the heartbeat.
    pub fn waiting<T: Copy + std::fmt::Debug + ZeroCopySend>(
        &mut self,
        rx: &Receiver<T>,
    ) -> Result<()> {
        self.status.waiting_on = rx.code();
        self.set_state(self.status.state)
    }

    /// Waits until every sender has at least its expected number of receivers, connects
    /// them (iceoryx2 connects lazily; the first send of each must then reach them all) and
    /// reports RUNNING. Gives up after 20 s with an error naming the channel.
    pub fn wait_connected(&mut self, expected: &[(&dyn Port, usize)]) -> Result<()> {
        let deadline = monotonic_ns() + 20_000_000_000;
        for (port, want) in expected {
            while port.receivers() < *want {
                if self.bus.stop_requested() {
                    return Err(Error::Run(format!(
                        "stopped while waiting for receivers of {}",
                        port.name()
                    )));
                }
                if monotonic_ns() > deadline {
                    return Err(Error::Run(format!(
                        "{}: only {} of {want} receivers connected after 20 s",
                        port.name(),
                        port.receivers()
                    )));
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        for (port, want) in expected {
            port.connect(*want)?;
        }
        self.set_state(state::RUNNING)
    }
}

/// Whether `process` runs in a process of its own or hosts the composed nodes.
fn cfg_host(scenario: &Scenario, process: Process) -> bool {
    scenario.config.runtime.host_of(process) == process
}

/// How long the message of a period already answered downstream may still be on its way.
/// A sender delivers to its receivers one after another (iceoryx2 writes the sample into each
/// connection's queue in turn), so when it is preempted between two deliveries, the receiver
/// served first can answer, and its answer reach a third process, before the message itself
/// reaches that third process: the controller's command of period k can be in the logger's
/// queue before the reference of period k is. A preempted sender runs again within a few
/// scheduler slices; a message not there after this long is not coming (its sender died
/// mid-send).
pub const IN_FLIGHT: Duration = Duration::from_millis(250);

/// Drains `rx` until a message with `seq` is found (older ones are skipped and counted);
/// `pending` keeps a newer message for the next call. The caller knows that `seq` was sent
/// (an answer to it arrived), so an empty channel is waited on for up to [`IN_FLIGHT`].
pub fn take_seq<T: Copy + std::fmt::Debug + Stamped + ZeroCopySend>(
    rx: &Receiver<T>,
    pending: &mut Option<T>,
    seq: u64,
    skipped: &mut u64,
) -> Result<Option<T>> {
    let mut deadline = None;
    loop {
        let m = match pending.take() {
            Some(m) => m,
            None => match rx.try_recv()? {
                Some(m) => m,
                None => {
                    let until = *deadline.get_or_insert_with(|| Instant::now() + IN_FLIGHT);
                    match rx.wait(until.saturating_duration_since(Instant::now()))? {
                        Some(m) => m,
                        None => return Ok(None),
                    }
                }
            },
        };
        if m.seq() == seq {
            return Ok(Some(m));
        }
        if m.seq() > seq {
            *pending = Some(m);
            return Ok(None);
        }
        *skipped += 1;
    }
}

/// Waits on `rx` for up to 100 ms at a time until a message arrives or a stop is requested,
/// keeping the status heartbeat going meanwhile.
pub fn next<T: Copy + std::fmt::Debug + ZeroCopySend>(
    node: &mut Node,
    rx: &Receiver<T>,
) -> Result<Option<T>> {
    loop {
        if let Some(m) = node.wake.wait(rx, Duration::from_millis(100))? {
            node.status.waiting_on = 0;
            return Ok(Some(m));
        }
        if node.bus.stop_requested() {
            return Ok(None);
        }
        node.waiting(rx)?;
    }
}
