//! `furrow bench sim`: control steps per second of `furrow sim` (the field scenario, 100 Hz)
//! without a log and with the full log (every channel and the Foxglove views, zstd), over 1 min,
//! 10 min and 1 h of robot time, and the peak memory of each run.
//!
//! Each run is a child (`furrow bench sim-worker`, the same `sim::simulate` as `furrow sim`),
//! so its peak RSS is its own (wait4's rusage); the child times `simulate` alone, without
//! process start-up. Every (variant, length) runs three times, alternated; medians are quoted.

use crate::error::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use super::table::{rate, Table};
use super::{Report, Target};
use furrow_log::LogWriter;
use furrow_runtime::sim::simulate;

/// Default steps of the longest scenario: 1 h at 100 Hz.
pub const DEFAULT_SAMPLES: u64 = 360_000;
pub const CONFIG: &str = include_str!("../../configs/field-circle-7m.toml");
const REPEATS: usize = 3;
/// The scenario's control period (s).
pub const PERIOD_S: f64 = 0.01;

/// What the hidden `furrow bench sim-worker CONFIG --steps N [--log DIR]` runs.
#[derive(Debug, Clone)]
pub struct WorkerOptions {
    pub config: PathBuf,
    pub steps: u64,
    /// Write the full MCAP log here (DIR/run.mcap); none when absent.
    pub log: Option<PathBuf>,
}

#[derive(Debug, Serialize, Deserialize)]
struct WorkerResult {
    steps: u64,
    seconds: f64,
}

/// The overrides for a scenario of `steps` control periods.
pub fn sets(steps: u64) -> Vec<String> {
    vec![
        format!("sim.duration_s={}", steps as f64 * PERIOD_S),
        // Error statistics from the start, so even a tiny scenario has samples.
        "metrics.settle_s=0.0".into(),
    ]
}

/// `furrow bench sim-worker`: one simulation, timed; prints its JSON result.
pub fn worker(a: WorkerOptions) -> Result<()> {
    let scenario = furrow_control::Scenario::load(&a.config, &sets(a.steps))?;
    let t0 = std::time::Instant::now();
    match &a.log {
        None => simulate(&scenario, None::<LogWriter<std::fs::File>>)?,
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            let log = LogWriter::create(&dir.join("run.mcap"), scenario.config.log.compress)?;
            simulate(&scenario, Some(log))?
        }
    };
    let r = WorkerResult {
        steps: scenario.config.steps(),
        seconds: t0.elapsed().as_secs_f64(),
    };
    println!("{}", serde_json::to_string(&r)?);
    Ok(())
}

/// Runs `cmd` to its end; its stdout and its peak resident memory (MiB, from wait4).
pub fn run_measured(cmd: &mut Command, what: &str) -> Result<(String, f64)> {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| format!("cannot start {what}"))?;
    let mut out = String::new();
    if let Some(mut s) = child.stdout.take() {
        s.read_to_string(&mut out)
            .with_context(|| format!("cannot read the output of {what}"))?;
    }
    let mut status = 0;
    // SAFETY: wait4 on our own child (not yet reaped: `child` is never waited on), into a
    // zeroed rusage we own.
    let (pid, ru) = unsafe {
        let mut ru: libc::rusage = std::mem::zeroed();
        let pid = libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut ru);
        (pid, ru)
    };
    if pid < 0 {
        bail!(
            "cannot wait for {what}: {}",
            std::io::Error::last_os_error()
        );
    }
    if !libc::WIFEXITED(status) || libc::WEXITSTATUS(status) != 0 {
        bail!("{what} failed (wait status {status})");
    }
    // ru_maxrss is in KiB on Linux.
    Ok((out, ru.ru_maxrss as f64 / 1024.0))
}

/// The three scenario lengths: 1/60, 1/6 and all of `n` steps (1 min, 10 min, 1 h by default).
pub fn lengths(n: u64) -> [u64; 3] {
    [(n / 60).max(1), (n / 6).max(1), n]
}

/// A scenario length as robot time.
pub fn robot_time(steps: u64) -> String {
    let s = steps as f64 * PERIOD_S;
    if s >= 3600.0 {
        format!("{:.3} h", s / 3600.0)
    } else if s >= 60.0 {
        format!("{:.3} min", s / 60.0)
    } else {
        format!("{s:.2} s")
    }
}

/// The median of `xs` (sorted in place), by the one percentile definition.
pub fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    furrow_log::stats::percentile_sorted(xs, 0.5)
}

/// `furrow bench sim`.
pub fn run(samples: Option<u64>, out: &Path) -> Result<Report> {
    let n = samples.unwrap_or(DEFAULT_SAMPLES);
    let cfg = out.join("field-circle-7m.toml");
    std::fs::write(&cfg, CONFIG).with_context(|| format!("cannot write {}", cfg.display()))?;
    let exe = std::env::current_exe().context("cannot find the furrow executable")?;
    let variants = [("no log", false), ("full log", true)];
    let lens = lengths(n);
    // (variant, length) → per repeat (steps/s, peak MiB)
    let mut got = vec![vec![Vec::new(); lens.len()]; variants.len()];
    for rep in 0..REPEATS {
        for (li, &steps) in lens.iter().enumerate() {
            for (vi, (name, log)) in variants.iter().enumerate() {
                super::progress(&format!(
                    "sim: repeat {}/{REPEATS}, {name}, {steps} steps",
                    rep + 1
                ));
                let mut c = Command::new(&exe);
                c.args(["bench", "sim-worker"]).arg(&cfg);
                c.args(["--steps", &steps.to_string()]);
                let dir = out.join("sim-log");
                if *log {
                    c.arg("--log").arg(&dir);
                }
                let (stdout, mib) = run_measured(&mut c, "the sim worker")?;
                let r: WorkerResult = serde_json::from_str(stdout.trim())
                    .context("the sim worker's output is not its JSON result")?;
                got[vi][li].push((r.steps as f64 / r.seconds, mib, r.seconds));
            }
        }
    }
    super::progress(&format!("sim: the floor, {} steps", lens[1]));
    let floor = super::floor::measure(&furrow_control::Scenario::load(&cfg, &sets(lens[1]))?)?;
    super::progress_done();
    let _ = std::fs::remove_dir_all(out.join("sim-log"));
    let mut table = Table::new(&[
        "furrow sim",
        "robot time",
        "steps",
        "wall s",
        "steps/s (median)",
        "min",
        "max",
        "peak RSS MiB",
    ]);
    let mut json_rows = Vec::new();
    let mut at_longest = [0.0; 2];
    // The unlogged median on the floor's scenario (the 10 min one).
    let mut at_floor = 0.0;
    for (vi, (name, _)) in variants.iter().enumerate() {
        for (li, &steps) in lens.iter().enumerate() {
            let xs = &got[vi][li];
            let mut r: Vec<f64> = xs.iter().map(|x| x.0).collect();
            let mut m: Vec<f64> = xs.iter().map(|x| x.1).collect();
            let mut w: Vec<f64> = xs.iter().map(|x| x.2).collect();
            let (lo, hi) = (
                r.iter().copied().fold(f64::INFINITY, f64::min),
                r.iter().copied().fold(0.0, f64::max),
            );
            let (rm, mm, wm) = (median(&mut r), median(&mut m), median(&mut w));
            if li == lens.len() - 1 {
                at_longest[vi] = rm;
            }
            if vi == 0 && li == 1 {
                at_floor = rm;
            }
            table.row(vec![
                name.to_string(),
                robot_time(steps),
                steps.to_string(),
                format!("{wm:.3}"),
                rate(rm),
                rate(lo),
                rate(hi),
                format!("{mm:.1}"),
            ]);
            json_rows.push(json!({
                "variant": name, "steps": steps, "robot_time_s": steps as f64 * PERIOD_S,
                "seconds_median": wm, "steps_per_s_median": rm, "steps_per_s_min": lo,
                "steps_per_s_max": hi, "peak_rss_mib_median": mm,
                "repeats": xs.iter().map(|x| json!({"steps_per_s": x.0, "peak_rss_mib": x.1, "seconds": x.2})).collect::<Vec<_>>(),
            }));
        }
    }
    let floor_rate = 1e9 / floor.total_ns;
    table.row(vec![
        "floor: stages alone".into(),
        robot_time(floor.steps),
        floor.steps.to_string(),
        format!("{:.3}", floor.total_ns * floor.steps as f64 * 1e-9),
        rate(floor_rate),
        String::new(),
        String::new(),
        String::new(),
    ]);
    let over_floor = floor_rate / at_floor;
    let targets = vec![
        Target::at_least(
            "furrow sim without logging (steps/s)",
            2e6,
            at_longest[0],
            "steps/s",
        ),
        Target::at_most(
            "furrow sim without logging: time per step over the floor's (10 min scenario)",
            1.3,
            over_floor,
            "×",
        ),
        Target::at_least(
            "furrow sim with full logging (steps/s)",
            3e5,
            at_longest[1],
            "steps/s",
        ),
    ];
    let text = format!(
        "configs/field-circle-7m.toml at 100 Hz (gps_odometry estimator, 5 Hz GPS), {REPEATS} \
         alternated repeats; time of sim::simulate alone, peak RSS of the whole process\n{}\n\
         floor per step: plant and sensors {:.0} ns + estimator {:.0} ns + reference {:.0} ns + \
         controller {:.0} ns = {:.0} ns (each stage alone on the run's inputs, best of 3); \
         without logging, a step takes {over_floor:.2}× the floor",
        table.render(),
        floor.plant_ns,
        floor.estimator_ns,
        floor.reference_ns,
        floor.controller_ns,
        floor.total_ns,
    );
    Ok(Report {
        name: "sim",
        text,
        results: json!({"config": "configs/field-circle-7m.toml", "repeats": REPEATS, "runs": json_rows,
                        "floor": floor, "no_log_over_floor": over_floor}),
        targets,
    })
}
