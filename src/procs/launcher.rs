//! `furrow run`: starts every process as a child, supervises them and shuts them down.
//!
//! - cleans up what dead iceoryx2 nodes of an earlier crash left under the run's prefix;
//! - starts logger, estimator, reference, controller and hw-io; hw-io waits until every channel
//!   is connected before the first period;
//! - supervises: a child that exits or stops sending its status heartbeat (hung, 3 s) is
//!   reported with its exit status; with `restart = "on-failure"` (estimator, reference,
//!   controller) it is started again, up to 3 times, else the rest is stopped — in real time
//!   hw-io's watchdog ramps the wheels down meanwhile;
//! - on Ctrl-C/SIGTERM, or when the run is done, sends SIGTERM and, after 3 s, SIGKILL to a child
//!   that ignores it.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus};
use std::time::Duration;

use furrow_runtime::config::{self, RestartPolicy};
use furrow_runtime::ipc::{cleanup_dead_nodes, remove_prefix_files, Bus};
use furrow_runtime::msg::{process, topic, StatusMsg};

use super::clock::{monotonic_ns, realtime_ns, ClockMode};

/// Arguments of `furrow run`.
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// The scenario (TOML).
    pub config: PathBuf,
    /// Output directory for run.mcap and summary.json.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Clock mode (default: lockstep on the simulated hardware, realtime with
    /// `hw.kind = "serial"`, which only runs in real time).
    #[arg(long, value_enum)]
    pub clock: Option<ClockMode>,
    /// Override a config field (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// iceoryx2 prefix of this run (default: one per robot and launcher process).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Do not print the human summary.
    #[arg(long)]
    pub quiet: bool,
}

struct Proc {
    id: u32,
    child: Option<Child>,
    restarts: u32,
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

/// Adds `cpu_s` (CPU seconds per process, and the launcher's) and `cpu_wall_s` (the launcher's
/// run time) to a real-time run's summary.json.
fn add_cpu(path: &std::path::Path, procs: &[Proc], wall_s: f64) -> Result<()> {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    let mut cpu = serde_json::Map::new();
    for p in procs {
        cpu.insert(
            process::NAMES[p.id as usize].into(),
            (p.cpu_s.0 + p.cpu_s.1).into(),
        );
    }
    // SAFETY: getrusage fills the struct we own.
    let me = unsafe {
        let mut r: libc::rusage = std::mem::zeroed();
        libc::getrusage(libc::RUSAGE_SELF, &mut r);
        let t = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        t(r.ru_utime) + t(r.ru_stime)
    };
    cpu.insert("launcher".into(), me.into());
    v["cpu_s"] = cpu.into();
    v["cpu_wall_s"] = wall_s.into();
    std::fs::write(path, serde_json::to_string_pretty(&v)? + "\n")?;
    Ok(())
}

fn describe(s: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(sig)) => format!("signal {sig}"),
        _ => "unknown status".into(),
    }
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as libc::pid_t, sig) };
}

pub fn run(args: RunArgs) -> Result<()> {
    let cfg = config::load(&args.config, &args.set)?;
    let serial = cfg.hw.kind == furrow_runtime::config::HwKind::Serial;
    let clock = match (args.clock, serial) {
        (None, false) => ClockMode::Lockstep,
        (None, true) | (Some(ClockMode::Realtime), _) => ClockMode::Realtime,
        (Some(ClockMode::Lockstep), true) => anyhow::bail!(
            "{}: hw.kind = \"serial\" drives real devices, which cannot wait for a simulated \
             clock: use --clock realtime (the default for serial hardware)",
            args.config.display()
        ),
        (Some(ClockMode::Lockstep), false) => ClockMode::Lockstep,
    };
    let started_mono = monotonic_ns();
    let prefix = args
        .prefix
        .clone()
        .unwrap_or_else(|| format!("furrow_{}_{}_", cfg.robot.name, std::process::id()));
    let cleaned = cleanup_dead_nodes(Some(&prefix))?;
    if cleaned > 0 {
        eprintln!(
            "run: removed the resources of {cleaned} dead iceoryx2 node(s) of an earlier run"
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let origin_ns = match clock {
        ClockMode::Lockstep => cfg.sim.epoch_unix_s.saturating_mul(1_000_000_000),
        // Period 0 starts 3 s from now, time for every process to connect.
        ClockMode::Realtime => realtime_ns() + 3_000_000_000,
    };
    let bus = Bus::new(&cfg.robot.name, "launcher", Some(&prefix))?;
    let status_rx = bus.receiver::<StatusMsg>(topic::STATUS)?;
    let exe = std::env::current_exe().context("cannot find the furrow executable")?;
    let spawn = |id: u32| -> Result<Child> {
        let name = process::NAMES[id as usize];
        let mut c = Command::new(&exe);
        c.arg(name).arg(&args.config);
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
        if id == process::LOGGER {
            c.arg("--out").arg(&args.out);
        }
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
        c.spawn().with_context(|| format!("cannot start {name}"))
    };
    let order = [
        process::LOGGER,
        process::ESTIMATOR,
        process::REFERENCE,
        process::CONTROLLER,
        process::HW_IO,
    ];
    let mut procs: Vec<Proc> = Vec::new();
    for id in order {
        procs.push(Proc {
            id,
            child: Some(spawn(id)?),
            restarts: 0,
            last_status_mono: monotonic_ns(),
            exited: None,
            cpu_s: (0.0, 0.0),
        });
    }
    let policy = |id: u32| match id {
        process::ESTIMATOR => cfg.runtime.restart.estimator,
        process::REFERENCE => cfg.runtime.restart.reference,
        process::CONTROLLER => cfg.runtime.restart.controller,
        _ => RestartPolicy::Never,
    };
    let mut failure: Option<String> = None;
    let mut hw_done = false;
    let mut logger_failed = false;
    let mut hw_done_at = 0;
    loop {
        std::thread::sleep(Duration::from_millis(20));
        let now = monotonic_ns();
        while let Some(s) = status_rx.try_recv()? {
            if let Some(p) = procs.iter_mut().find(|p| p.id == s.process) {
                p.last_status_mono = now;
            }
        }
        if bus.stop_requested() {
            failure.get_or_insert_with(|| "interrupted".into());
            break;
        }
        for p in procs.iter_mut() {
            let name = process::NAMES[p.id as usize];
            let Some(child) = p.child.as_mut() else {
                continue;
            };
            p.cpu_s.1 = cpu_seconds(child.id()).unwrap_or(p.cpu_s.1);
            let status = child.try_wait()?;
            let hung = status.is_none()
                && now.saturating_sub(p.last_status_mono) > 3_000_000_000
                && !hw_done;
            if hung {
                eprintln!("run: {name} stopped answering (no status for 3 s); killing it");
                signal(child, libc::SIGKILL);
                continue; // reaped as an exit next round
            }
            let Some(st) = status else { continue };
            p.child = None;
            p.exited = Some(st);
            if p.id == process::HW_IO && st.success() {
                hw_done = true;
                hw_done_at = now;
                continue;
            }
            // The logger ends by itself once it has recorded the last period. If it dies, the
            // robot is not at risk: report it and let the run go on (the log stays readable up
            // to its last flushed chunk).
            if p.id == process::LOGGER {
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
            if policy(p.id) == RestartPolicy::OnFailure && p.restarts < 3 {
                p.restarts += 1;
                eprintln!("run: restarting {name} (restart {} of 3)", p.restarts);
                p.child = Some(spawn(p.id)?);
                p.cpu_s = (p.cpu_s.0 + p.cpu_s.1, 0.0);
                p.last_status_mono = now;
                p.exited = None;
            } else {
                failure.get_or_insert_with(|| format!("{name} died ({})", describe(&st)));
            }
        }
        if failure.is_some() {
            break;
        }
        let logger_done = procs
            .iter()
            .any(|p| p.id == process::LOGGER && p.exited.is_some());
        if hw_done && (logger_done || now.saturating_sub(hw_done_at) > 30_000_000_000) {
            break;
        }
    }
    // A process died: hw-io's watchdog brings the robot to a stop within the command timeout
    // plus the ramp down from full speed; keep hw-io and the logger running that long so the
    // stop happens, and is logged, before the stack goes down.
    if failure.as_deref().is_some_and(|f| f != "interrupted") && !hw_done {
        let ramp = match (
            cfg.robot.max_wheel_speed_mps,
            cfg.robot.max_wheel_accel_mps2,
        ) {
            (Some(v), Some(a)) => v / a,
            _ => 0.0,
        };
        let wait = cfg.runtime.command_timeout_s + ramp + 0.3;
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
    let deadline = monotonic_ns() + 3_000_000_000;
    for p in procs.iter_mut() {
        let Some(c) = p.child.as_mut() else { continue };
        loop {
            p.cpu_s.1 = cpu_seconds(c.id()).unwrap_or(p.cpu_s.1);
            if let Some(st) = c.try_wait()? {
                p.exited = Some(st);
                break;
            }
            if monotonic_ns() > deadline {
                ignored.push(process::NAMES[p.id as usize]);
                let _ = c.kill();
                p.exited = c.wait().ok();
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        p.child = None;
    }
    for name in &ignored {
        eprintln!("run: {name} ignored SIGTERM for 3 s; killed");
    }
    drop(status_rx);
    drop(bus);
    let _ = cleanup_dead_nodes(Some(&prefix));
    remove_prefix_files(&prefix);
    if logger_failed && failure.is_none() {
        failure = Some("the logger died; run.mcap holds what it had flushed".into());
    }
    if let Some(f) = failure {
        bail!(
            "{f}; the stack was stopped (log so far in {})",
            args.out.display()
        );
    }
    let summary_path = args.out.join("summary.json");
    if clock == ClockMode::Realtime {
        let wall_s = monotonic_ns().saturating_sub(started_mono) as f64 * 1e-9;
        if let Err(e) = add_cpu(&summary_path, &procs, wall_s) {
            eprintln!("run: no CPU times in {}: {e:#}", summary_path.display());
        }
    }
    if !args.quiet {
        let text = std::fs::read_to_string(&summary_path)
            .with_context(|| format!("the logger wrote no {}", summary_path.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text)?;
        println!(
            "{} on {} ({} clock): {} periods; cross-track p95 {:.4} m, max {:.4} m; wrote {}/run.mcap and summary.json",
            v["controller"].as_str().unwrap_or("?"),
            v["reference"].as_str().unwrap_or("?"),
            clock.name(),
            v["steps"],
            v["cross_track_error_m"]["p95"].as_f64().unwrap_or(f64::NAN),
            v["cross_track_error_m"]["max"].as_f64().unwrap_or(f64::NAN),
            args.out.display()
        );
    }
    Ok(())
}
