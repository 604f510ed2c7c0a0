//! `furrow run`: starts every process as a child, supervises them and shuts them down.
//!
//! - the run's iceoryx2 prefix is the robot's ([`default_prefix`]), so a run finds what a crashed
//!   run of the same robot left and removes it before it starts; a second live run of the robot
//!   is refused;
//! - starts logger, estimator, reference, controller and hw-io — the nodes of `runtime.compose`
//!   as one process, `furrow composed`, in place of theirs; hw-io waits until every channel is
//!   connected before the first period;
//! - supervises: a child that exits or stops sending its status heartbeat (hung, for
//!   `runtime.stall_timeout_s`) is reported with its exit status; with `restart = "on-failure"`
//!   (estimator, reference, controller) it is started again, up to `max_restarts` (3) times — a restarted
//!   estimator resumes from the last pose its predecessor published — else the rest is stopped;
//!   in real time hw-io's watchdog ramps the wheels down meanwhile;
//! - watches progress: when no control period completed for `runtime.stall_timeout_s` (a lost
//!   message stalls lockstep; a stopped hw-io stalls both clocks) it stops the stack with an
//!   error naming the process that holds the period up and the channel it waits on; a stuck
//!   logger is killed instead and the run goes on without it;
//! - on Ctrl-C/SIGTERM, or when the run is done, sends SIGTERM and, after 3 s, SIGKILL to a child
//!   that ignores it.

//!
//! The children are this same executable run with a process command, `<process>` being
//! [`Process::name`] (or `composed`): `EXE <process> CONFIG [--set K=V]... --clock C --prefix P --origin-ns N`,
//! and `--out DIR` for the logger.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus};
use std::time::Duration;

use furrow_control::config::{HwKind, RestartPolicy};
use furrow_control::msg::{state, topic, PoseMsg, Process, StatusMsg};
use furrow_control::Scenario;
use furrow_log::summary::{CpuSummary, RunSummary};

use crate::clock::{monotonic_ns, realtime_ns, ClockMode};
use crate::error::{Error, Result};
use crate::ipc::{cleanup_dead_nodes, live_nodes, remove_prefix_files, Bus};

/// What `furrow run` runs.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// The scenario (TOML).
    pub config: PathBuf,
    /// Output directory for run.mcap and summary.json.
    pub out: PathBuf,
    /// The clock; `None`: lockstep on the simulated hardware, realtime with
    /// `hw.kind = "serial"`, which only runs in real time.
    pub clock: Option<ClockMode>,
    /// Overrides of config fields (`key=value`).
    pub set: Vec<String>,
    /// iceoryx2 prefix of this run; `None`: the robot's, [`default_prefix`].
    pub prefix: Option<String>,
    /// Serve the live view (`furrow viz`) here.
    pub live: Option<std::net::SocketAddr>,
    /// Run the ROS 2 bridge (`furrow ros2-bridge`) beside the stack.
    pub ros2: bool,
}

/// The live view's address when `--live` names none: Foxglove's default port, on loopback.
pub const LIVE_ADDR: &str = "127.0.0.1:8765";

/// What a finished run wrote.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    pub clock: ClockMode,
    pub summary: RunSummary,
}

/// The order the launcher starts the processes in: consumers first, hw-io (which starts the
/// periods) last.
const START_ORDER: [Process; 5] = [
    Process::Logger,
    Process::Estimator,
    Process::Reference,
    Process::Controller,
    Process::HwIo,
];

/// The iceoryx2 prefix of a robot's runs: the same for every run, so a run finds the services
/// of a crashed one (robot names are letters, digits, `_` and `-`; the trailing `.` keeps robot
/// `r1` from matching `r1_b`'s files).
pub fn default_prefix(robot: &str) -> String {
    format!("furrow_{robot}.")
}

struct Proc {
    /// The process: a node's own, or the first of the composed nodes it hosts.
    id: Process,
    /// The nodes it runs: `id` alone, or the composed ones.
    members: Vec<Process>,
    child: Option<Child>,
    restarts: u32,
    /// When any of its nodes last sent its status.
    last_status_mono: u64,
    exited: Option<ExitStatus>,
    /// CPU time (s) of earlier instances (restarts) and of the current one, last read.
    cpu_s: (f64, f64),
}

/// User + system CPU time (s) of a process, all threads, from /proc/<pid>/stat; readable until
/// it is reaped, so reading it just before `try_wait` catches a child's final figure.
fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name (which may hold spaces), from field 3: utime is 14, stime 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    Some(ticks / hz)
}

impl Proc {
    /// Its name in messages and in `cpu_s`: the node's, or the composed nodes' joined by `+`.
    fn name(&self) -> String {
        let names: Vec<&str> = self.members.iter().map(|m| m.name()).collect();
        names.join("+")
    }

    /// The restart policy: on failure only when every node it runs has it.
    fn restart(&self, cfg: &furrow_control::config::RestartConfig) -> RestartPolicy {
        if self
            .members
            .iter()
            .all(|&m| cfg.of(m) == RestartPolicy::OnFailure)
        {
            RestartPolicy::OnFailure
        } else {
            RestartPolicy::Never
        }
    }
}

/// The newest status of each node (by [`Process`] wire value), of its current instance.
type Statuses = [StatusMsg; Process::ALL.len()];

/// A process beside the stack (the live view, the ROS 2 bridge): not supervised.
struct Companion {
    /// What it is, in messages.
    what: &'static str,
    /// Its command name, its name in `cpu_s`.
    role: &'static str,
    child: Child,
    /// CPU seconds, as last read (until it is reaped).
    cpu_s: f64,
}

/// CPU seconds per process (all its instances), of the companions that ran to the end, and
/// the launcher's, over `wall_s`.
fn cpu_summary(procs: &[Proc], companions: &[(&str, f64)], wall_s: f64) -> CpuSummary {
    let mut cpu_s = BTreeMap::new();
    for p in procs {
        cpu_s.insert(p.name(), p.cpu_s.0 + p.cpu_s.1);
    }
    for (role, s) in companions {
        cpu_s.insert(role.to_string(), *s);
    }
    // SAFETY: getrusage fills the struct we own.
    let me = unsafe {
        let mut r: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut r);
        let t = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        t(r.ru_utime) + t(r.ru_stime)
    };
    cpu_s.insert(CpuSummary::LAUNCHER.into(), me);
    CpuSummary {
        cpu_s,
        cpu_wall_s: wall_s,
    }
}

fn describe(s: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        // iceoryx2 maps its shared memory sparsely: a page that a full /dev/shm cannot back
        // faults on first touch.
        (None, Some(libc::SIGBUS)) => format!(
            "signal {} (SIGBUS: shared memory exhausted? /dev/shm has {} MiB free)",
            libc::SIGBUS,
            free_bytes(SHM_DIR).unwrap_or(0) >> 20
        ),
        (None, Some(sig)) => format!("signal {sig}"),
        _ => "unknown status".into(),
    }
}

/// Where iceoryx2 keeps its shared memory.
const SHM_DIR: &str = "/dev/shm";

/// Shared memory a run may touch: the stack's channels map 16.7 MiB (measured on the simulated
/// stack: 1024-message buffers of every channel), of which a run touches about 2; twice the
/// mapped size leaves room for a second robot's clean-up and for growth.
const SHM_NEEDED_BYTES: u64 = 32 << 20;

/// Bytes free for an unprivileged writer on the file system of `path`.
fn free_bytes(path: &str) -> Option<u64> {
    let c = std::ffi::CString::new(path).ok()?;
    // SAFETY: statvfs fills the struct we own from a NUL-terminated path.
    unsafe {
        let mut st: libc::statvfs = std::mem::zeroed();
        (libc::statvfs(c.as_ptr(), &mut st) == 0).then(|| st.f_bavail as u64 * st.f_frsize as u64)
    }
}

/// Before anything starts: room in /dev/shm for the channels, and an output directory that
/// takes a file — failing later would lose the run, or kill a process with SIGBUS.
fn preflight(out: &std::path::Path) -> Result<()> {
    if let Some(free) = free_bytes(SHM_DIR) {
        if free < SHM_NEEDED_BYTES {
            return Err(Error::Run(format!(
                "{SHM_DIR} has {} KiB free, a run needs {} MiB for its channels: remove what \
                 is left there (`ls -la {SHM_DIR}`; earlier runs' files start with furrow_) or \
                 enlarge it (mount -o remount,size=… {SHM_DIR})",
                free >> 10,
                SHM_NEEDED_BYTES >> 20
            )));
        }
    }
    std::fs::create_dir_all(out).map_err(Error::os(format!("cannot create {}", out.display())))?;
    let probe = out.join(".furrow-write-probe");
    std::fs::write(&probe, b"furrow")
        .and_then(|_| std::fs::remove_file(&probe))
        .map_err(Error::os(format!(
            "cannot write to the output directory {} (choose another with --out, or make room)",
            out.display()
        )))?;
    Ok(())
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as libc::pid_t, sig) };
}

/// Before a run: removes what dead nodes of an earlier run under `prefix` left, refuses to
/// start beside a live run of the robot (its nodes are `<robot>-<role>`), and then, unless
/// another robot runs under the same prefix, removes every file left under the prefix (a run
/// killed with SIGKILL leaves its launcher's node).
fn clean_before_start(prefix: &str, robot: &str) -> Result<()> {
    let cleaned = cleanup_dead_nodes(Some(prefix))?;
    if cleaned > 0 {
        eprintln!(
            "run: removed the resources of {cleaned} dead iceoryx2 node(s) of an earlier run"
        );
    }
    let live = live_nodes(Some(prefix))?;
    if let Some((name, pid)) = live.iter().find(|(n, _)| own_node(robot, n)) {
        return Err(Error::Run(format!(
            "robot '{robot}' is already running (iceoryx2 node {name}, process {pid}): stop that \
             run, or give this one its own --prefix"
        )));
    }
    if live.is_empty() {
        let files = remove_prefix_files(prefix);
        if files > 0 {
            eprintln!("run: removed {files} file(s) an earlier run left under prefix {prefix}");
        }
    }
    Ok(())
}

/// Whether the iceoryx2 node `name` is one of `robot`'s (`<robot>-<role>`), by its whole
/// name: a robot's name may hold a '-', so `row` must not take `row-b-launcher` for its own.
fn own_node(robot: &str, name: &str) -> bool {
    std::iter::once("launcher")
        .chain(Process::ALL.iter().map(|p| p.name()))
        .any(|role| name.strip_prefix(robot).and_then(|r| r.strip_prefix('-')) == Some(role))
}

/// Who holds up a stalled stack, and a sentence saying so. hw-io has done `periods` periods:
/// in lockstep it waits for the command of period `periods`, which needs that period's pose
/// (estimator), reference and command (controller) in turn; or it waits for the logger.
fn stalled(statuses: &Statuses, periods: u64) -> (Process, String) {
    let of = |id: Process| statuses[id as usize];
    let waits = |s: &StatusMsg| {
        topic::from_code(s.waiting_on).map_or(String::new(), |t| format!(", waiting on {t}"))
    };
    let hw = of(Process::HwIo);
    let culprit = if topic::from_code(hw.waiting_on) == Some(topic::LOGGED) {
        Process::Logger
    } else {
        [Process::Estimator, Process::Reference, Process::Controller]
            .into_iter()
            .find(|&id| of(id).periods <= periods)
            .unwrap_or(Process::HwIo)
    };
    let c = of(culprit);
    let why = format!(
        "no control period completed for the stall timeout: hw-io did {periods} periods{}; {} did {}{}",
        waits(&hw),
        culprit.name(),
        c.periods,
        waits(&c)
    );
    (culprit, why)
}

/// Runs the stack: starts every process, supervises them until the run is done, stops them,
/// and returns the summary the logger wrote (with the CPU times in real time).
pub fn run(args: &RunOptions) -> Result<RunOutcome> {
    let scenario = Scenario::load(&args.config, &args.set)?;
    let cfg = &scenario.config;
    let serial = cfg.hw.kind == HwKind::Serial;
    let clock = match (args.clock, serial) {
        (None, false) => ClockMode::Lockstep,
        (None, true) | (Some(ClockMode::Realtime), _) => ClockMode::Realtime,
        (Some(ClockMode::Lockstep), true) => {
            return Err(Error::Run(format!(
                "{}: hw.kind = \"serial\" drives real devices, which cannot wait for a simulated \
                 clock: use --clock realtime (the default for serial hardware)",
                args.config.display()
            )))
        }
        (Some(ClockMode::Lockstep), false) => ClockMode::Lockstep,
    };
    cfg.ros2
        .check_clock(clock)
        .map_err(|e| e.within(args.config.display().to_string()))?;
    let started_mono = monotonic_ns();
    let prefix = args
        .prefix
        .clone()
        .unwrap_or_else(|| default_prefix(&cfg.robot.name));
    clean_before_start(&prefix, &cfg.robot.name)?;
    preflight(&args.out)?;
    let origin_ns = match clock {
        ClockMode::Lockstep => cfg.sim.origin_ns(),
        // Period 0 starts 3 s from now, time for every process to connect.
        ClockMode::Realtime => realtime_ns() + 3_000_000_000,
    };
    if let (ClockMode::Realtime, Some(cpu)) = (clock, cfg.runtime.spin_cpu) {
        // The control path's core is its own: every other process, this one included, stays
        // off it.
        crate::realtime::keep_off(cpu);
    }
    let bus = Bus::new(&cfg.robot.name, "launcher", Some(&prefix))?.over(cfg.runtime.transport);
    let status_rx = bus.receiver::<StatusMsg>(topic::STATUS)?;
    let exe = std::env::current_exe().map_err(Error::os("cannot find the furrow executable"))?;
    let composed = cfg.runtime.composed();
    // `furrow <command> CONFIG --set … --clock … --prefix … --origin-ns …`, a child that dies
    // with the launcher.
    let command = |command: &str| -> Command {
        let mut c = Command::new(&exe);
        c.arg(command).arg(&args.config);
        for s in &args.set {
            c.arg("--set").arg(s);
        }
        c.args([
            "--clock",
            clock.name(),
            "--prefix",
            &prefix,
            "--origin-ns",
            &origin_ns.to_string(),
        ]);
        // A child must not outlive the launcher (killed, or its terminal gone): it gets
        // SIGTERM when the launcher dies.
        // SAFETY: prctl in the forked child before exec; async-signal-safe.
        unsafe {
            use std::os::unix::process::CommandExt;
            c.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        c
    };
    let spawn = |id: Process, resume: Option<&PoseMsg>| -> Result<Child> {
        let name = id.name();
        let mut c = command(if composed.contains(&id) {
            "composed"
        } else {
            name
        });
        if let Some(p) = resume {
            c.arg("--resume-pose").arg(crate::resume::encode(p));
        }
        if id == Process::Logger {
            c.arg("--out").arg(&args.out);
        }
        c.spawn().map_err(Error::os(format!("cannot start {name}")))
    };
    // The live view and the ROS 2 bridge first, so they subscribe before the first period;
    // they are not supervised: if one dies the run goes on without it.
    let mut companions: Vec<Companion> = Vec::new();
    if let Some(addr) = args.live {
        let mut c = command("viz");
        c.arg("--live")
            .arg(addr.to_string())
            .arg("--out")
            .arg(&args.out);
        companions.push(Companion {
            what: "the live view",
            role: "viz",
            child: c
                .spawn()
                .map_err(Error::os("cannot start the live view (viz)"))?,
            cpu_s: 0.0,
        });
    }
    if args.ros2 {
        let role = crate::process::ros2_bridge::ROLE;
        companions.push(Companion {
            what: "the ROS 2 bridge",
            role,
            child: command(role)
                .spawn()
                .map_err(Error::os("cannot start the ROS 2 bridge"))?,
            cpu_s: 0.0,
        });
    }
    let mut procs: Vec<Proc> = Vec::new();
    // Composed nodes run in the process of the first of them.
    for id in START_ORDER
        .into_iter()
        .filter(|&p| cfg.runtime.host_of(p) == p)
    {
        let members = Process::ALL
            .into_iter()
            .filter(|&m| cfg.runtime.host_of(m) == id)
            .collect();
        procs.push(Proc {
            id,
            members,
            child: Some(spawn(id, None)?),
            restarts: 0,
            last_status_mono: monotonic_ns(),
            exited: None,
            cpu_s: (0.0, 0.0),
        });
    }
    let mut statuses: Statuses = Default::default();
    let mut failure: Option<String> = None;
    let mut hw_done = false;
    let mut logger_failed = false;
    let mut hw_done_at = 0;
    let stall_ns = (cfg.runtime.stall_timeout_s * 1e9) as u64;
    // hw-io's periods and when they last grew; armed once hw-io runs (in real time, from the
    // origin of period 0).
    let mut progress: Option<(u64, u64)> = None;
    let origin_mono = match clock {
        ClockMode::Lockstep => 0,
        ClockMode::Realtime => monotonic_ns() + origin_ns.saturating_sub(realtime_ns()),
    };
    // Every pose, for a restarted estimator to resume from; subscribed once the stack runs.
    let mut pose_rx = None;
    let mut last_pose: Option<PoseMsg> = None;
    loop {
        std::thread::sleep(Duration::from_millis(20));
        let now = monotonic_ns();
        while let Some(s) = status_rx.try_recv()? {
            let Some(node) = Process::from_wire(s.process) else {
                continue;
            };
            if let Some(p) = procs.iter_mut().find(|p| p.members.contains(&node)) {
                p.last_status_mono = now;
                statuses[node as usize] = s;
                if p.id == Process::HwIo {
                    match progress {
                        Some((n, _)) if s.periods > n => progress = Some((s.periods, now)),
                        None if s.state == state::RUNNING || s.state == state::DEGRADED => {
                            progress = Some((s.periods, now.max(origin_mono)));
                            pose_rx = Some(bus.receiver::<PoseMsg>(topic::POSE)?);
                        }
                        _ => {}
                    }
                }
            }
        }
        if let Some(rx) = &pose_rx {
            while let Some(p) = rx.try_recv()? {
                last_pose = Some(p);
            }
        }
        companions.retain_mut(|c| match c.child.try_wait() {
            Ok(Some(st)) => {
                eprintln!(
                    "run: {} stopped ({}); the run goes on without it",
                    c.what,
                    describe(&st)
                );
                false
            }
            _ => true,
        });
        if bus.stop_requested() {
            failure.get_or_insert_with(|| "interrupted".into());
            break;
        }
        for p in procs.iter_mut() {
            let name = p.name();
            let Some(child) = p.child.as_mut() else {
                continue;
            };
            p.cpu_s.1 = cpu_seconds(child.id()).unwrap_or(p.cpu_s.1);
            let status = child
                .try_wait()
                .map_err(Error::os(format!("cannot wait for {name}")))?;
            let hung =
                status.is_none() && now.saturating_sub(p.last_status_mono) > stall_ns && !hw_done;
            if hung {
                eprintln!(
                    "run: {name} stopped answering (no status for {} s); killing it",
                    cfg.runtime.stall_timeout_s
                );
                signal(child, libc::SIGKILL);
                continue; // reaped as an exit next round
            }
            let Some(st) = status else { continue };
            p.child = None;
            p.exited = Some(st);
            if p.id == Process::HwIo && st.success() {
                hw_done = true;
                hw_done_at = now;
                continue;
            }
            // The logger ends by itself once it has recorded the last period. If it dies, the
            // robot is not at risk: report it and let the run go on (the log stays readable up
            // to its last flushed chunk).
            if p.id == Process::Logger {
                if !st.success() {
                    eprintln!(
                        "run: logger died ({}); the run goes on without a log",
                        describe(&st)
                    );
                    logger_failed = true;
                }
                continue;
            }
            if hw_done {
                if !st.success() {
                    eprintln!("run: {name} ended with {} after the run", describe(&st));
                }
                continue;
            }
            eprintln!("run: {name} died ({})", describe(&st));
            let max = cfg.runtime.restart.max_restarts;
            if p.restart(&cfg.runtime.restart) == RestartPolicy::OnFailure && p.restarts < max {
                p.restarts += 1;
                eprintln!("run: restarting {name} (restart {} of {max})", p.restarts);
                let resume = last_pose
                    .as_ref()
                    .filter(|_| p.members.contains(&Process::Estimator));
                if let Some(r) = resume {
                    eprintln!(
                        "run: the estimator resumes from the last pose ({:.3}, {:.3}) of period {}",
                        r.x, r.y, r.seq
                    );
                }
                p.child = Some(spawn(p.id, resume)?);
                p.cpu_s = (p.cpu_s.0 + p.cpu_s.1, 0.0);
                p.last_status_mono = now;
                for &m in &p.members {
                    statuses[m as usize] = StatusMsg::default();
                }
                p.exited = None;
            } else {
                failure.get_or_insert_with(|| format!("{name} died ({})", describe(&st)));
            }
        }
        if let Some((periods, since)) = progress {
            if failure.is_none() && !hw_done && now > since + stall_ns {
                let (culprit, why) = stalled(&statuses, periods);
                if culprit == Process::Logger {
                    eprintln!("run: {why}; killing the logger, the run goes on without a log");
                    if let Some(c) = procs
                        .iter()
                        .find(|p| p.id == Process::Logger)
                        .and_then(|p| p.child.as_ref())
                    {
                        signal(c, libc::SIGKILL);
                    }
                    progress = Some((periods, now));
                } else {
                    eprintln!("run: {why}; stopping the stack");
                    failure = Some(why);
                }
            }
        }
        if failure.is_some() {
            break;
        }
        let logger_done = procs
            .iter()
            .any(|p| p.id == Process::Logger && p.exited.is_some());
        if hw_done && (logger_done || now.saturating_sub(hw_done_at) > 30_000_000_000) {
            break;
        }
    }
    // A process died: hw-io's watchdog brings the robot to a stop within the command timeout
    // plus the ramp down from full speed; keep hw-io and the logger running that long so the
    // stop happens, and is logged, before the stack goes down.
    if failure.as_deref().is_some_and(|f| f != "interrupted") && !hw_done {
        let wait = cfg.runtime.command_timeout_s + cfg.robot.stop_ramp_s() + 0.3;
        eprintln!("run: stopping the robot ({wait:.1} s for the watchdog and the ramp)");
        std::thread::sleep(Duration::from_secs_f64(wait));
    }
    // Stop whatever is still running: SIGTERM, then SIGKILL after 3 s.
    let mut ignored = Vec::new();
    for p in procs.iter() {
        if let Some(c) = &p.child {
            signal(c, libc::SIGTERM);
        }
    }
    for c in &companions {
        signal(&c.child, libc::SIGTERM);
    }
    let deadline = monotonic_ns() + 3_000_000_000;
    for p in procs.iter_mut() {
        let name = p.name();
        let Some(c) = p.child.as_mut() else { continue };
        loop {
            p.cpu_s.1 = cpu_seconds(c.id()).unwrap_or(p.cpu_s.1);
            if let Some(st) = c
                .try_wait()
                .map_err(Error::os(format!("cannot wait for {name}")))?
            {
                p.exited = Some(st);
                break;
            }
            if monotonic_ns() > deadline {
                ignored.push(name);
                let _ = c.kill();
                p.exited = c.wait().ok();
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        p.child = None;
    }
    let mut companion_cpu = Vec::new();
    for mut c in companions {
        loop {
            c.cpu_s = cpu_seconds(c.child.id()).unwrap_or(c.cpu_s);
            match c.child.try_wait() {
                Ok(Some(_)) | Err(_) => break,
                Ok(None) if monotonic_ns() > deadline => {
                    ignored.push(c.what.to_string());
                    let _ = c.child.kill();
                    let _ = c.child.wait();
                    break;
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(10)),
            }
        }
        companion_cpu.push((c.role, c.cpu_s));
    }
    for name in &ignored {
        eprintln!("run: {name} ignored SIGTERM for 3 s; killed");
    }
    drop(pose_rx);
    drop(status_rx);
    drop(bus);
    let _ = cleanup_dead_nodes(Some(&prefix));
    // Another robot's run under the same prefix keeps the files until it ends.
    if live_nodes(Some(&prefix)).map_or(true, |l| l.is_empty()) {
        remove_prefix_files(&prefix);
    }
    if logger_failed && failure.is_none() {
        failure = Some("the logger died; run.mcap holds what it had flushed".into());
    }
    if let Some(f) = failure {
        return Err(Error::Run(format!(
            "{f}; the stack was stopped (log so far in {})",
            args.out.display()
        )));
    }
    let summary_path = args.out.join("summary.json");
    let mut summary = RunSummary::read(&summary_path)
        .map_err(|e| Error::from(e).within("the logger wrote no readable summary"))?;
    if clock == ClockMode::Realtime {
        let wall_s = monotonic_ns().saturating_sub(started_mono) as f64 * 1e-9;
        summary.cpu = Some(cpu_summary(&procs, &companion_cpu, wall_s));
        summary.write(&summary_path)?;
    }
    Ok(RunOutcome { clock, summary })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot's own nodes are `<robot>-<role>` for its six roles, and no other robot's, even
    /// one whose name starts with its name and a '-'.
    #[test]
    fn a_robot_knows_its_own_nodes_by_their_whole_names() {
        for role in [
            "launcher",
            "hw-io",
            "estimator",
            "reference",
            "controller",
            "logger",
        ] {
            assert!(own_node("row", &format!("row-{role}")));
            assert!(!own_node("row", &format!("row-b-{role}")), "{role}");
            assert!(own_node("row-b", &format!("row-b-{role}")));
        }
        assert!(!own_node("row", "row-") && !own_node("row", "rowlauncher"));
        assert!(!own_node("field", "row-launcher"));
    }

    fn procs(of: &[(Process, u64, &str)]) -> Statuses {
        let mut statuses = Statuses::default();
        for &(id, periods, waits) in of {
            statuses[id as usize] = StatusMsg {
                periods,
                waiting_on: topic::code(waits),
                ..Default::default()
            };
        }
        statuses
    }

    #[test]
    fn a_stall_is_put_on_the_first_process_short_of_the_period() {
        // Lockstep, period 812: the estimator published its pose (813 done), the reference
        // answered it, the controller got the reference but not the pose (a lost message).
        let p = procs(&[
            (Process::HwIo, 812, topic::COMMAND),
            (Process::Estimator, 813, topic::POSE_TRUTH),
            (Process::Reference, 813, topic::POSE),
            (Process::Controller, 812, topic::POSE),
            (Process::Logger, 800, topic::COMMAND),
        ]);
        let (who, why) = stalled(&p, 812);
        assert_eq!(who, Process::Controller);
        assert_eq!(
            why,
            "no control period completed for the stall timeout: hw-io did 812 periods, waiting \
             on /command; controller did 812, waiting on /pose"
        );
        // The estimator never got the period's truth: it is first in the chain.
        let p = procs(&[
            (Process::HwIo, 812, topic::COMMAND),
            (Process::Estimator, 812, topic::POSE_TRUTH),
            (Process::Reference, 812, topic::POSE),
            (Process::Controller, 812, topic::REFERENCE),
        ]);
        assert_eq!(stalled(&p, 812).0, Process::Estimator);
        // hw-io held back by the logger's window: the logger.
        let p = procs(&[
            (Process::HwIo, 900, topic::LOGGED),
            (Process::Estimator, 900, topic::POSE_TRUTH),
            (Process::Reference, 900, topic::POSE),
            (Process::Controller, 900, topic::REFERENCE),
            (Process::Logger, 644, topic::COMMAND),
        ]);
        assert_eq!(stalled(&p, 900).0, Process::Logger);
        // Everyone answered and hw-io waits for nothing it names: hw-io itself (stopped).
        let p = procs(&[
            (Process::HwIo, 900, ""),
            (Process::Estimator, 901, topic::POSE_TRUTH),
            (Process::Reference, 901, topic::POSE),
            (Process::Controller, 901, topic::REFERENCE),
        ]);
        assert_eq!(stalled(&p, 900).0, Process::HwIo);
    }
}
