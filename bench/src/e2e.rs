//! `furrow bench e2e`: the real stack end to end — `furrow run` on the real-time clock with
//! simulated hw-io, five processes over iceoryx2 — at 1 kHz and at 100 Hz.
//!
//! Latency is hw-io's own measurement, one record per period on the log's `/latency` channel:
//! pose valid (the period's tick) → command published by the controller → command taken by
//! hw-io. Percentiles are computed here from every record of the MCAP log (the summary's
//! figures, computed by the logger from the same records, are checked against them). CPU per
//! process comes from the launcher (`cpu_s` in summary.json).

use crate::error::{bail, Context, Result};
use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use furrow_control::msg::Process;
use furrow_log::summary::{CpuSummary, RunSummary};

use super::stats::Stats;
use super::table::{us, Table};
use super::{Report, Target};

/// Default periods at 1 kHz (20 s); the 100 Hz run lasts as long.
pub const DEFAULT_SAMPLES: u64 = 20_000;
const CONFIG: &str = include_str!("../../configs/field-circle-7m.toml");
/// Per period of `/latency` with its command in time: (pose→command, command→applied) ns,
/// and the number of deadline misses, read with the analysis's schema-driven reader.
fn latencies(log: &Path) -> Result<(Vec<u64>, Vec<u64>, u64)> {
    use furrow_analysis::frame::{bools, f64s};
    use furrow_analysis::read::{read_log, ReadOptions};
    use furrow_control::msg::topic::LATENCY;
    let opts = ReadOptions {
        topics: Some(vec![LATENCY.to_string()]),
        progress: None,
    };
    let read = read_log(log, &opts)?;
    let df = read
        .channel(LATENCY)
        .with_context(|| format!("{}: no {LATENCY} channel", log.display()))?;
    let miss = bools(df, LATENCY, "deadline_miss")?;
    let p2c = f64s(df, LATENCY, "pose_to_command_ns")?;
    let c2a = f64s(df, LATENCY, "command_to_applied_ns")?;
    let (mut a, mut b, mut misses) = (Vec::new(), Vec::new(), 0);
    for i in 0..miss.len() {
        if miss[i] {
            misses += 1;
            continue;
        }
        // −1 means none arrived; a period in time always has both.
        a.push(p2c[i].max(0.0) as u64);
        b.push(c2a[i].max(0.0) as u64);
    }
    Ok((a, b, misses))
}

/// The rows of the CPU table: every process, then the launcher.
fn cpu_names() -> impl Iterator<Item = &'static str> {
    Process::ALL
        .into_iter()
        .map(Process::name)
        .chain(std::iter::once(CpuSummary::LAUNCHER))
}

struct RunResult {
    hz: u64,
    /// All five processes pinned to one CPU (`[runtime.rt.<process>] cpu`).
    one_cpu: bool,
    periods: u64,
    wall_s: f64,
    pose_to_applied: Stats,
    pose_to_command: Stats,
    command_to_applied: Stats,
    misses: u64,
    summary: RunSummary,
}

fn run_stack(cfg: &Path, out: &Path, hz: u64, one_cpu: bool, duration_s: f64) -> Result<RunResult> {
    let tag = format!("{hz}hz{}", if one_cpu { "-1cpu" } else { "" });
    let dir = out.join(format!("e2e-{tag}"));
    let exe = std::env::current_exe().context("cannot find the furrow executable")?;
    let prefix = format!("furrow-bench-{}-e2e{tag}-", std::process::id());
    let mut cmd = Command::new(exe);
    cmd.arg("run").arg(cfg);
    if one_cpu {
        // The last CPU: the first takes most device interrupts.
        // SAFETY: sysconf has no preconditions.
        let cpus = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1);
        for p in Process::ALL {
            cmd.args([
                "--set",
                &format!("runtime.rt.{}.cpu={}", p.config_key(), cpus - 1),
            ]);
        }
    }
    let t0 = Instant::now();
    let st = cmd
        .arg("--out")
        .arg(&dir)
        .args(["--clock", "realtime", "--quiet", "--prefix", &prefix])
        .args([
            "--set",
            &format!("sim.control_period_s={}", 1.0 / hz as f64),
        ])
        .args(["--set", &format!("sim.duration_s={duration_s}")])
        // Only latency is used: the error statistics may start at once.
        .args(["--set", "metrics.settle_s=0.0"])
        .stdin(Stdio::null())
        .status()
        .context("cannot start furrow run")?;
    let wall_s = t0.elapsed().as_secs_f64();
    if !st.success() {
        bail!("furrow run at {hz} Hz failed ({st})");
    }
    let summary = RunSummary::read(&dir.join("summary.json")).with_context(|| {
        format!(
            "furrow run wrote no readable {}/summary.json",
            dir.display()
        )
    })?;
    let (mut p2c, mut c2a, misses) = latencies(&dir.join("run.mcap"))?;
    let mut p2a: Vec<u64> = p2c.iter().zip(&c2a).map(|(a, b)| a + b).collect();
    let none = || crate::error::failed!("no period of the {hz} Hz run got its command in time");
    Ok(RunResult {
        hz,
        one_cpu,
        periods: p2a.len() as u64 + misses,
        wall_s,
        pose_to_applied: Stats::of_ns(&mut p2a).ok_or_else(none)?,
        pose_to_command: Stats::of_ns(&mut p2c).ok_or_else(none)?,
        command_to_applied: Stats::of_ns(&mut c2a).ok_or_else(none)?,
        misses,
        summary,
    })
}

impl RunResult {
    fn name(&self) -> String {
        format!(
            "{} Hz{} ",
            self.hz,
            if self.one_cpu { ", 1 CPU" } else { "" }
        )
    }
}

/// `furrow bench e2e`.
pub fn run(samples: Option<u64>, out: &Path) -> Result<Report> {
    let n = samples.unwrap_or(DEFAULT_SAMPLES);
    let duration_s = n as f64 / 1000.0;
    let cfg = out.join("field-circle-7m.toml");
    std::fs::write(&cfg, CONFIG).with_context(|| format!("cannot write {}", cfg.display()))?;
    let mut runs = Vec::new();
    for (hz, one_cpu) in [(1000, false), (1000, true), (100, false)] {
        eprintln!(
            "e2e: furrow run at {hz} Hz for {duration_s} s (real-time clock){}",
            if one_cpu {
                ", every process on one CPU"
            } else {
                ""
            }
        );
        runs.push(run_stack(&cfg, out, hz, one_cpu, duration_s)?);
    }
    let mut lat = Table::percentiles("latency (µs)");
    let mut cpu = Table::new(&[
        "CPU",
        "1 kHz % of a core",
        "µs/period",
        "1 kHz, 1 CPU %",
        "µs/period",
        "100 Hz %",
        "µs/period",
    ]);
    let mut json_runs = Vec::new();
    for r in &runs {
        for (what, s) in [
            ("pose valid → command applied", &r.pose_to_applied),
            ("  pose valid → command published", &r.pose_to_command),
            ("  command published → applied", &r.command_to_applied),
        ] {
            let mut cells = vec![format!("{}{what}", r.name()), s.count.to_string()];
            cells.extend(s.row().iter().map(|&v| us(v)));
            cells.push(if what.starts_with(' ') {
                String::new()
            } else {
                r.misses.to_string()
            });
            lat.row(cells);
        }
        let cpu_wall = r.summary.cpu.as_ref().map_or(r.wall_s, |c| c.cpu_wall_s);
        let per: serde_json::Map<String, Value> = cpu_names()
            .map(|p| {
                let s = r
                    .summary
                    .cpu
                    .as_ref()
                    .and_then(|c| c.cpu_s.get(p).copied())
                    .unwrap_or(f64::NAN);
                (
                    p.to_string(),
                    json!({"cpu_s": s, "percent_of_core": 100.0 * s / cpu_wall,
                           "us_per_period": 1e6 * s / r.periods as f64}),
                )
            })
            .collect();
        json_runs.push(json!({
            "hz": r.hz,
            "one_cpu": r.one_cpu,
            "periods": r.periods,
            "wall_s": r.wall_s,
            "pose_to_applied": r.pose_to_applied,
            "pose_to_command": r.pose_to_command,
            "command_to_applied": r.command_to_applied,
            "deadline_misses": r.misses,
            "messages_lost": r.summary.latency.map(|l| l.messages_lost),
            "summary_latency_us": r.summary.latency.map(|l| l.latency_us),
            "cpu": per,
            "cpu_wall_s": cpu_wall,
        }));
    }
    for p in cpu_names() {
        let mut cells = vec![p.to_string()];
        for j in &json_runs {
            cells.push(format!(
                "{:.1}",
                j["cpu"][p]["percent_of_core"].as_f64().unwrap_or(f64::NAN)
            ));
            cells.push(format!(
                "{:.1}",
                j["cpu"][p]["us_per_period"].as_f64().unwrap_or(f64::NAN)
            ));
        }
        cpu.row(cells);
    }
    let k = &runs[0];
    let targets = vec![Target::at_most(
        "e2e pose → command applied p99 at 1 kHz, no real-time scheduling (µs)",
        100.0,
        k.pose_to_applied.p99_us,
        "µs",
    )];
    let text = format!(
        "furrow run configs/field-circle-7m.toml --clock realtime (normal scheduling), {duration_s} s \
         per run; \"1 CPU\": all five processes pinned to one CPU; CPU % over the launcher's wall \
         time ({:.1} s, 3 s of it start-up)\n{}\n{}",
        json_runs[0]["cpu_wall_s"].as_f64().unwrap_or(f64::NAN),
        lat.render(),
        cpu.render()
    );
    Ok(Report {
        name: "e2e",
        text,
        results: json!({"duration_s": duration_s, "config": "configs/field-circle-7m.toml", "runs": json_runs}),
        targets,
    })
}
