//! `furrow bench restart`: how long a killed control process is gone. The real stack runs
//! (`furrow run`, real-time clock, 100 Hz) with the controller restarted on failure; the
//! benchmark kills it with SIGKILL N times, each [`SPACING`] after the replacement's node
//! appeared, and measures each time from the kill to the first command its replacement
//! published (the log's `/command`, after the killed process was gone, before the next kill).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::json;

use crate::error::{bail, failed, Context, Result};
use furrow_control::msg::{topic, Process};
use furrow_runtime::clock::realtime_ns;

use super::stats::Stats;
use super::table::{us, Table};
use super::{Report, Target};

/// Default kills.
pub const DEFAULT_SAMPLES: u64 = 20;
const CONFIG: &str = include_str!("../../configs/field-circle-7m.toml");
/// Between a replacement publishing and the next kill.
const SPACING: Duration = Duration::from_millis(700);

/// The pid of `robot`'s node `role` under `prefix`, if alive.
fn pid_of(prefix: &str, robot: &str, role: &str) -> Result<Option<u32>> {
    let name = format!("{robot}-{role}");
    Ok(furrow_runtime::ipc::live_nodes(Some(prefix))?
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, pid)| pid))
}

/// Whether process `pid` has ended (gone, or a zombie its parent has not reaped).
fn ended(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(stat) => stat
            .rfind(')')
            .and_then(|i| stat[i + 1..].split_whitespace().next())
            .is_some_and(|state| state == "Z" || state == "X"),
    }
}

/// Polls `what` every millisecond for up to `limit`.
fn wait_for<T>(limit: Duration, mut what: impl FnMut() -> Result<Option<T>>) -> Result<Option<T>> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Some(v) = what()? {
            return Ok(Some(v));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(None)
}

/// The publish times (ns) of every `/command` in the log.
fn command_times(log: &Path) -> Result<Vec<u64>> {
    use furrow_analysis::frame::f64s;
    use furrow_analysis::read::{read_log, ReadOptions};
    let opts = ReadOptions {
        topics: Some(vec![topic::COMMAND.to_string()]),
        ..ReadOptions::default()
    };
    let read = read_log(log, &opts)?;
    let df = read
        .channel(topic::COMMAND)
        .with_context(|| format!("{}: no {} channel", log.display(), topic::COMMAND))?;
    Ok(f64s(df, topic::COMMAND, "publish_ns")?
        .into_iter()
        .map(|t| t as u64)
        .collect())
}

/// `furrow bench restart`.
pub fn run(samples: Option<u64>, out: &Path) -> Result<Report> {
    let kills = samples.unwrap_or(DEFAULT_SAMPLES);
    let cfg = out.join("field-circle-7m.toml");
    std::fs::write(&cfg, CONFIG).with_context(|| format!("cannot write {}", cfg.display()))?;
    let robot = furrow_control::Scenario::load(&cfg, &[])?.config.robot.name;
    let dir = out.join("restart");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stderr_path = dir.join("stderr.txt");
    let prefix = format!("furrow-bench-{}-restart-", std::process::id());
    // Start-up (3 s), then up to 1.5 s per kill, and room to finish.
    let duration_s = 3.0 + 1.5 * kills as f64 + 3.0;
    let exe = std::env::current_exe().context("cannot find the furrow executable")?;
    let mut child = Command::new(exe)
        .arg("run")
        .arg(&cfg)
        .arg("--out")
        .arg(&dir)
        .args(["--clock", "realtime", "--quiet", "--prefix", &prefix])
        .args(["--set", &format!("sim.duration_s={duration_s}")])
        .args(["--set", "metrics.settle_s=0.0"])
        .args(["--set", "runtime.restart.controller=on-failure"])
        .args(["--set", &format!("runtime.restart.max_restarts={kills}")])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        // A file, not a pipe: a pipe nobody reads until the end could fill and block the
        // launcher's supervision.
        .stderr(
            std::fs::File::create(&stderr_path)
                .with_context(|| format!("cannot create {}", stderr_path.display()))?,
        )
        .spawn()
        .context("cannot start furrow run")?;
    let role = Process::Controller.name();
    // (kill time, when the killed process was gone), CLOCK_REALTIME ns.
    let mut killed = Vec::new();
    let result = (|| -> Result<()> {
        // The stack runs from period 0, 3 s after launch.
        std::thread::sleep(Duration::from_secs(4));
        for i in 0..kills {
            super::progress(&format!("restart: kill {} of {kills}", i + 1));
            let pid = wait_for(Duration::from_secs(5), || pid_of(&prefix, &robot, role))?
                .ok_or_else(|| failed!("no controller running before kill {}", i + 1))?;
            let at = realtime_ns();
            // SAFETY: kill(2) on a pid we just read; a pid reused in between would be the
            // only harm, and the controller is alive (its node is).
            if unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) } != 0 {
                bail!(
                    "cannot kill the controller ({pid}): {}",
                    std::io::Error::last_os_error()
                );
            }
            wait_for(Duration::from_secs(5), || Ok(ended(pid).then_some(())))?
                .ok_or_else(|| failed!("the killed controller ({pid}) did not end"))?;
            killed.push((at, realtime_ns()));
            // Its replacement's node, then time for it to publish.
            wait_for(Duration::from_secs(5), || {
                Ok(pid_of(&prefix, &robot, role)?.filter(|&p| p != pid))
            })?
            .ok_or_else(|| failed!("no controller came back after kill {}", i + 1))?;
            std::thread::sleep(SPACING);
        }
        Ok(())
    })();
    super::progress_done();
    if result.is_err() {
        // Nothing more to measure: no need to wait out the run.
        let _ = child.kill();
    }
    let status = child.wait().context("cannot wait for furrow run")?;
    furrow_runtime::ipc::remove_prefix_files(&prefix);
    result?;
    if !status.success() {
        bail!(
            "furrow run failed ({status}): {}",
            std::fs::read_to_string(&stderr_path).unwrap_or_default()
        );
    }
    let mut commands = command_times(&dir.join("run.mcap"))?;
    commands.sort_unstable();
    let mut gone_ns = Vec::new();
    for (k, &(at, dead)) in killed.iter().enumerate() {
        let i = commands.partition_point(|&t| t <= dead);
        let first = *commands
            .get(i)
            .ok_or_else(|| failed!("no command after the kill at {at} ns"))?;
        // A command after the next kill would be the next replacement's.
        if killed.get(k + 1).is_some_and(|&(next, _)| first >= next) {
            bail!(
                "the controller killed at {at} ns had no replacement publishing before the next \
                 kill, {} ms later",
                SPACING.as_millis()
            );
        }
        gone_ns.push(first - at);
    }
    let stats = Stats::of_ns(&mut gone_ns).ok_or_else(|| failed!("no kill measured"))?;
    let mut table = Table::new(&[
        "kill -9 → replacement's first command (ms)",
        "kills",
        "p50",
        "p90",
        "p99",
        "p99.9",
        "max",
    ]);
    let mut cells = vec!["controller".to_string(), stats.count.to_string()];
    // Milliseconds, with the table's µs formatting of a number.
    cells.extend(stats.row().iter().map(|&v| us(v * 1e-3)));
    table.row(cells);
    let targets = vec![Target::at_most(
        "kill -9 of a supervised process → its replacement publishing, p99 (ms)",
        100.0,
        stats.p99_us * 1e-3,
        "ms",
    )];
    let text = format!(
        "furrow run configs/field-circle-7m.toml --clock realtime, the controller restarted on \
         failure and killed {kills} times ({} ms after its replacement appeared); from the kill \
         to the replacement's first /command\n{}",
        SPACING.as_millis(),
        table.render()
    );
    Ok(Report {
        name: "restart",
        text,
        results: json!({"kills": kills, "gone": stats, "config": "configs/field-circle-7m.toml"}),
        targets,
    })
}
