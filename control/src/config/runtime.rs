//! `[runtime]`: the multi-process stack's timeouts, wake-up, real-time settings and restart
//! policies.

use serde::{Deserialize, Serialize};

use crate::error::{check, Error};
use crate::msg::Process;

/// What the launcher does when a process dies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Stop the whole stack safely.
    #[default]
    Never,
    /// Start the process again (up to `max_restarts` times).
    OnFailure,
}

/// How the processes' channels carry their messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// iceoryx2 shared memory with event wake-ups: the stack's transport.
    #[default]
    Iceoryx2,
    /// Unix domain sockets (sequenced packets), the same messages copied through the kernel: to measure
    /// what shared memory saves (`furrow bench e2e`).
    Unix,
}

/// `[runtime.restart]`: a policy per process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RestartConfig {
    #[serde(default)]
    pub estimator: RestartPolicy,
    #[serde(default)]
    pub reference: RestartPolicy,
    #[serde(default)]
    pub controller: RestartPolicy,
    /// How often a process is restarted in one run at most; then its death stops the stack
    /// (a process that keeps dying is not going to recover).
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
}

impl Default for RestartConfig {
    fn default() -> Self {
        RestartConfig {
            estimator: RestartPolicy::default(),
            reference: RestartPolicy::default(),
            controller: RestartPolicy::default(),
            max_restarts: default_max_restarts(),
        }
    }
}

fn default_max_restarts() -> u32 {
    3
}

/// `[runtime]`: the multi-process stack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RuntimeConfig {
    /// hw-io stops the wheels when no command arrived for this long (s).
    #[serde(default = "default_command_timeout")]
    pub command_timeout_s: f64,
    /// The controller commands a stop when the pose is older than this (s).
    #[serde(default = "default_pose_timeout")]
    pub pose_timeout_s: f64,
    /// The controller commands a stop when the pose has been dead-reckoned (no GPS fix
    /// accepted) for longer than this (s): odometry alone drifts on a wet field.
    #[serde(default = "default_max_dead_reckoning")]
    pub max_dead_reckoning_s: f64,
    /// The launcher stops the stack when no control period completed for this long (s), in
    /// either clock, and kills a process that sent no status for this long.
    #[serde(default = "default_stall_timeout")]
    pub stall_timeout_s: f64,
    /// Real-time clock: each process polls for its input from this long (µs) before it is
    /// due until this long after, and blocks otherwise (0: block only).
    #[serde(default)]
    pub spin_us: f64,
    /// Real-time clock: SCHED_FIFO priority (1..=99) of the control processes; absent = normal.
    pub sched_fifo_priority: Option<i32>,
    /// Real-time clock: lock the processes' memory (mlockall).
    #[serde(default)]
    pub mlockall: bool,
    #[serde(default)]
    pub restart: RestartConfig,
    /// Real-time clock: per-process overrides (`[runtime.rt.hw_io]`, …).
    #[serde(default)]
    pub rt: RtProcesses,
    /// Control nodes run in one process, called in sequence on each input with no hand-off
    /// between them (every channel is still published): any of `"estimator"`, `"reference"`,
    /// `"controller"`; empty: a process each.
    #[serde(default)]
    pub compose: Vec<String>,
    /// Real-time clock: a CPU the control path has to itself. The process whose input starts
    /// the path (the estimator, or the composed nodes with it) is pinned to it and polls its
    /// input without ever blocking; hw-io polls for each period's command for up to a quarter
    /// period after sending the sensors. Absent: every input is waited on by blocking
    /// (`spin_us` aside).
    pub spin_cpu: Option<usize>,
    /// How the channels between the processes carry messages: `"iceoryx2"` (shared memory,
    /// the default) or `"unix"` (Unix sockets, for comparison).
    #[serde(default)]
    pub transport: Transport,
}

/// Real-time settings of one process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RtSettings {
    /// SCHED_FIFO priority (1..=99); absent = `runtime.sched_fifo_priority`.
    pub sched_fifo_priority: Option<i32>,
    /// mlockall; absent = `runtime.mlockall`.
    pub mlockall: Option<bool>,
    /// Pin the process to this CPU.
    pub cpu: Option<usize>,
}

/// `[runtime.rt.<process>]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RtProcesses {
    #[serde(default)]
    pub hw_io: RtSettings,
    #[serde(default)]
    pub estimator: RtSettings,
    #[serde(default)]
    pub reference: RtSettings,
    #[serde(default)]
    pub controller: RtSettings,
    #[serde(default)]
    pub logger: RtSettings,
}

impl RtProcesses {
    /// The settings of `process` (`[runtime.rt.<process>]`).
    pub fn of(&self, process: Process) -> &RtSettings {
        match process {
            Process::HwIo => &self.hw_io,
            Process::Estimator => &self.estimator,
            Process::Reference => &self.reference,
            Process::Controller => &self.controller,
            Process::Logger => &self.logger,
        }
    }
}

impl RestartConfig {
    /// The policy of `process`; hw-io and the logger are never restarted.
    pub fn of(&self, process: Process) -> RestartPolicy {
        match process {
            Process::Estimator => self.estimator,
            Process::Reference => self.reference,
            Process::Controller => self.controller,
            Process::HwIo | Process::Logger => RestartPolicy::Never,
        }
    }
}

impl RuntimeConfig {
    /// The composed nodes in chain order (estimator → reference → controller); empty: none.
    pub fn composed(&self) -> Vec<Process> {
        Process::CHAIN
            .into_iter()
            .filter(|p| self.compose.iter().any(|c| c == p.config_key()))
            .collect()
    }

    /// The process that runs `process`'s node: the composed one when it is composed.
    pub fn host_of(&self, process: Process) -> Process {
        let composed = self.composed();
        match composed.first() {
            Some(&first) if composed.contains(&process) => first,
            _ => process,
        }
    }

    /// The process whose input starts the control path (where `spin_cpu` spins): the
    /// estimator's host.
    pub fn path_start(&self) -> Process {
        self.host_of(Process::Estimator)
    }

    /// How often a process publishes its status at least (s): four times per stall timeout,
    /// so one late heartbeat is never taken for a hang.
    pub fn heartbeat_s(&self) -> f64 {
        (self.stall_timeout_s / 4.0).min(1.0)
    }

    /// The effective real-time settings of `process`: its own, else the runtime-wide priority
    /// and mlockall.
    pub fn rt_for(&self, process: Process) -> RtSettings {
        let own = self.rt.of(process);
        let spin_cpu = self.spin_cpu.filter(|_| process == self.path_start());
        RtSettings {
            sched_fifo_priority: own.sched_fifo_priority.or(self.sched_fifo_priority),
            mlockall: Some(own.mlockall.unwrap_or(self.mlockall)),
            cpu: own.cpu.or(spin_cpu),
        }
    }

    /// Checks the timeouts, the spin window (against the control period) and every process's
    /// real-time settings.
    pub fn validate(&self, control_period_s: f64) -> Result<(), Error> {
        // A message due every period arrives up to a period late on a loaded machine; a timeout
        // within two periods would stop the wheels on one late wake-up.
        for (field, v) in [
            ("runtime.command_timeout_s", self.command_timeout_s),
            ("runtime.pose_timeout_s", self.pose_timeout_s),
        ] {
            check(
                v.is_finite() && v > 2.0 * control_period_s,
                field,
                &format!(
                    "> 2 control periods ({} s; sim.control_period_s = {control_period_s})",
                    2.0 * control_period_s
                ),
                v,
            )?;
        }
        check(
            self.max_dead_reckoning_s > 0.0,
            "runtime.max_dead_reckoning_s",
            "> 0 (inf: never stop for lack of GPS)",
            self.max_dead_reckoning_s,
        )?;
        // Every process reports at least every `heartbeat_s()`, checked each 0.1 s of waiting.
        check(
            self.stall_timeout_s.is_finite() && self.stall_timeout_s >= 0.5,
            "runtime.stall_timeout_s",
            "a finite number of seconds >= 0.5 (processes report every 0.1 s at best)",
            self.stall_timeout_s,
        )?;
        check(
            self.restart.max_restarts <= 1000,
            "runtime.restart.max_restarts",
            "at most 1000",
            self.restart.max_restarts as f64,
        )?;
        check(
            self.spin_us >= 0.0 && self.spin_us * 4e-6 <= control_period_s,
            "runtime.spin_us",
            "in [0, control period / 4] (0: block only)",
            self.spin_us,
        )?;
        self.validate_compose()
    }

    fn validate_compose(&self) -> Result<(), Error> {
        let names: Vec<&str> = Process::CHAIN.iter().map(|p| p.config_key()).collect();
        for (i, c) in self.compose.iter().enumerate() {
            if !names.contains(&c.as_str()) {
                return Err(Error::invalid(format!(
                    "runtime.compose[{i}] = \"{c}\" is not a control node: use any of {}",
                    names
                        .iter()
                        .map(|n| format!("\"{n}\""))
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            if self.compose[..i].contains(c) {
                return Err(Error::invalid(format!(
                    "runtime.compose names \"{c}\" twice: list each node once"
                )));
            }
        }
        if let Some(spin) = self.spin_cpu {
            let start = self.path_start();
            if self.rt_for(start).sched_fifo_priority.is_some() {
                return Err(Error::invalid(format!(
                    "runtime.spin_cpu with SCHED_FIFO for {}: a real-time process that never \
                     blocks takes its CPU from the kernel's own work on it (timers, RCU, \
                     interrupts' bottom halves); poll with normal scheduling, or drop spin_cpu",
                    start.name()
                )));
            }
            // Nodes composed with the poller share its process (and its CPU).
            for p in Process::ALL
                .into_iter()
                .filter(|&p| self.host_of(p) != start)
            {
                if self.rt.of(p).cpu == Some(spin) {
                    return Err(Error::invalid(format!(
                        "runtime.rt.{}.cpu = {spin} is runtime.spin_cpu, the CPU {} polls on: \
                         pin {} elsewhere",
                        p.config_key(),
                        start.name(),
                        p.name()
                    )));
                }
            }
        }
        if let (Some(spin), Some(own)) = (self.spin_cpu, self.rt.of(self.path_start()).cpu) {
            if spin != own {
                return Err(Error::invalid(format!(
                    "runtime.spin_cpu = {spin} pins {} there, but runtime.rt.{}.cpu = {own}: \
                     give one CPU (or drop one of the two)",
                    self.path_start().name(),
                    self.path_start().config_key()
                )));
            }
        }
        Ok(())
    }

    /// Checks `[runtime.rt.<process>]` and the runtime-wide priority.
    pub fn validate_rt(&self) -> Result<(), Error> {
        for p in Process::ALL {
            let r = self.rt.of(p);
            let name = p.config_key();
            if let Some(prio) = r.sched_fifo_priority {
                check(
                    (1..=99).contains(&prio),
                    &format!("runtime.rt.{name}.sched_fifo_priority"),
                    "in 1..=99",
                    prio as f64,
                )?;
            }
            if let Some(c) = r.cpu {
                check(
                    c < 1024,
                    &format!("runtime.rt.{name}.cpu"),
                    "a CPU index below 1024",
                    c as f64,
                )?;
            }
        }
        if let Some(c) = self.spin_cpu {
            check(
                c < 1024,
                "runtime.spin_cpu",
                "a CPU index below 1024",
                c as f64,
            )?;
        }
        if let Some(p) = self.sched_fifo_priority {
            check(
                (1..=99).contains(&p),
                "runtime.sched_fifo_priority",
                "in 1..=99",
                p as f64,
            )?;
        }
        Ok(())
    }
}

fn default_stall_timeout() -> f64 {
    2.0
}
fn default_command_timeout() -> f64 {
    0.2
}
fn default_pose_timeout() -> f64 {
    0.3
}
fn default_max_dead_reckoning() -> f64 {
    1.0
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        RuntimeConfig {
            command_timeout_s: default_command_timeout(),
            pose_timeout_s: default_pose_timeout(),
            stall_timeout_s: default_stall_timeout(),
            max_dead_reckoning_s: default_max_dead_reckoning(),
            spin_us: 0.0,
            sched_fifo_priority: None,
            mlockall: false,
            restart: RestartConfig::default(),
            rt: RtProcesses::default(),
            compose: Vec::new(),
            spin_cpu: None,
            transport: Transport::default(),
        }
    }
}
