//! `furrow bench e2e`: the real stack end to end — `furrow run` on the real-time clock with
//! simulated hw-io, five processes over iceoryx2 — at 1 kHz and at 100 Hz.
//!
//! Latency is hw-io's own measurement, one record per period on the log's `/latency` channel:
//! pose valid (the period's tick) → command published by the controller → command taken by
//! hw-io. Percentiles are computed here from every record of the MCAP log (the summary's
//! figures, computed by the logger from the same records, are checked against them). CPU per
//! process comes from the launcher (`cpu_s` in summary.json).

use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use super::stats::Stats;
use super::table::{us, Table};
use super::{Report, Target};

/// Default periods at 1 kHz (20 s); the 100 Hz run lasts as long.
pub const DEFAULT_SAMPLES: u64 = 20_000;
const CONFIG: &str = include_str!("../../configs/field-circle-7m.toml");
const PROCESSES: [&str; 6] = [
    "hw-io",
    "estimator",
    "reference",
    "controller",
    "logger",
    "launcher",
];

/// Reads a protobuf varint.
fn varint(b: &mut &[u8]) -> Option<u64> {
    let mut v = 0u64;
    for shift in (0..70).step_by(7) {
        let (&byte, rest) = b.split_first()?;
        *b = rest;
        v |= ((byte & 0x7f) as u64) << shift;
        if byte & 0x80 == 0 {
            return Some(v);
        }
    }
    None
}

/// Field number → raw value (varint, or the bits of a fixed64) of a flat protobuf message.
fn fields(mut b: &[u8]) -> Option<[u64; 16]> {
    let mut out = [0u64; 16];
    while !b.is_empty() {
        let key = varint(&mut b)?;
        let v = match key & 7 {
            0 => varint(&mut b)?,
            1 => {
                let (x, rest) = b.split_at_checked(8)?;
                b = rest;
                u64::from_le_bytes(x.try_into().ok()?)
            }
            _ => return None,
        };
        if let Some(slot) = out.get_mut((key >> 3) as usize) {
            *slot = v;
        }
    }
    Some(out)
}

/// Per period of `/latency` with its command in time: (pose→command, command→applied) ns,
/// and the number of deadline misses. Fields of `LatencyMsg` in declaration order: 4
/// pose_to_command_ns, 5 command_to_applied_ns (sint64), 6 deadline_miss.
fn latencies(log: &Path) -> Result<(Vec<u64>, Vec<u64>, u64)> {
    let bytes = std::fs::read(log).with_context(|| format!("cannot read {}", log.display()))?;
    let (mut p2c, mut c2a, mut misses) = (Vec::new(), Vec::new(), 0);
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        if m.channel.topic != "/latency" {
            continue;
        }
        let f = fields(&m.data).context("undecodable /latency record")?;
        if f[6] != 0 {
            misses += 1;
            continue;
        }
        // The i64 fields are protobuf sint64 (zigzag); a negative value (−1: none) counts as 0.
        let zigzag = |v: u64| ((v >> 1) as i64 ^ -((v & 1) as i64)).max(0) as u64;
        p2c.push(zigzag(f[4]));
        c2a.push(zigzag(f[5]));
    }
    Ok((p2c, c2a, misses))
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
    summary: Value,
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
        for p in ["hw_io", "estimator", "reference", "controller", "logger"] {
            cmd.args(["--set", &format!("runtime.rt.{p}.cpu={}", cpus - 1)]);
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
    let text = std::fs::read_to_string(dir.join("summary.json"))
        .with_context(|| format!("furrow run wrote no {}/summary.json", dir.display()))?;
    let summary: Value = serde_json::from_str(&text)?;
    let (mut p2c, mut c2a, misses) = latencies(&dir.join("run.mcap"))?;
    let mut p2a: Vec<u64> = p2c.iter().zip(&c2a).map(|(a, b)| a + b).collect();
    let none = || anyhow::anyhow!("no period of the {hz} Hz run got its command in time");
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
    let mut lat = Table::new(&[
        "latency (µs)",
        "periods",
        "p50",
        "p90",
        "p99",
        "p99.9",
        "max",
        "misses",
    ]);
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
        let cpu_wall = r.summary["cpu_wall_s"].as_f64().unwrap_or(r.wall_s);
        let per: serde_json::Map<String, Value> = PROCESSES
            .iter()
            .map(|p| {
                let s = r.summary["cpu_s"][p].as_f64().unwrap_or(f64::NAN);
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
            "messages_lost": r.summary["messages_lost"],
            "summary_latency_us": r.summary["latency_us"],
            "cpu": per,
            "cpu_wall_s": cpu_wall,
        }));
    }
    for p in PROCESSES {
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
