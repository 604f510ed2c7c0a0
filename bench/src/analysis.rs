//! `furrow bench analysis`: MCAP messages per second through `furrow report`, on logs of 1 min,
//! 10 min and 1 h of robot time at 100 Hz written by `furrow sim` (every channel, Foxglove
//! views, zstd chunks), with the peak memory of the report process.
//!
//! The rate counts every message in the file (the log's MCAP statistics) over the whole
//! `furrow report` process: start, read and decode, metrics, fits, plots, Parquet, report files.
//! Three alternated repeats per log; medians are quoted.

use crate::error::{Context, Result};
use serde_json::json;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use super::sim::{lengths, median, robot_time, run_measured, sets, CONFIG, DEFAULT_SAMPLES};
use super::table::{rate, Table};
use super::{Report, Target};

const REPEATS: usize = 3;

/// Messages and chunks in an MCAP file, from its summary section.
fn counts(log: &Path) -> Result<(u64, u64)> {
    let bytes = std::fs::read(log).with_context(|| format!("cannot read {}", log.display()))?;
    let s = mcap::Summary::read(&bytes)?
        .with_context(|| format!("{} has no summary section", log.display()))?;
    let st = s
        .stats
        .with_context(|| format!("{} has no statistics record", log.display()))?;
    Ok((st.message_count, s.chunk_indexes.len() as u64))
}

/// `furrow bench analysis`.
pub fn run(samples: Option<u64>, out: &Path) -> Result<Report> {
    let n = samples.unwrap_or(DEFAULT_SAMPLES);
    let cfg = out.join("field-circle-7m.toml");
    std::fs::write(&cfg, CONFIG).with_context(|| format!("cannot write {}", cfg.display()))?;
    let exe = std::env::current_exe().context("cannot find the furrow executable")?;
    let mut logs = Vec::new();
    for steps in lengths(n) {
        let dir = out.join(format!("analysis-log-{steps}"));
        eprintln!("analysis: furrow sim, {} of robot time", robot_time(steps));
        let mut c = Command::new(&exe);
        c.arg("sim").arg(&cfg).arg("--out").arg(&dir).arg("--quiet");
        for s in sets(steps) {
            c.args(["--set", &s]);
        }
        run_measured(&mut c, "furrow sim")?;
        let log = dir.join("run.mcap");
        let (messages, chunks) = counts(&log)?;
        let bytes = std::fs::metadata(&log)?.len();
        logs.push((steps, dir, messages, chunks, bytes));
    }
    let mut got = vec![Vec::new(); logs.len()];
    for rep in 0..REPEATS {
        for (i, (steps, dir, ..)) in logs.iter().enumerate() {
            super::progress(&format!(
                "analysis: repeat {}/{REPEATS}, furrow report on {steps} steps",
                rep + 1
            ));
            let mut c = Command::new(&exe);
            c.arg("report").arg(dir.join("run.mcap"));
            c.arg("--out").arg(dir.join("report")).arg("--quiet");
            let t0 = Instant::now();
            let (_, mib) = run_measured(&mut c, "furrow report")?;
            got[i].push((t0.elapsed().as_secs_f64(), mib));
        }
    }
    super::progress_done();
    let mut table = Table::new(&[
        "furrow report",
        "messages",
        "MCAP MiB",
        "wall s",
        "msgs/s (median)",
        "min",
        "max",
        "peak RSS MiB",
    ]);
    let mut rows = Vec::new();
    let mut longest = 0.0;
    for ((steps, _, messages, chunks, bytes), xs) in logs.iter().zip(&got) {
        let mut w: Vec<f64> = xs.iter().map(|x| x.0).collect();
        let mut m: Vec<f64> = xs.iter().map(|x| x.1).collect();
        let rates: Vec<f64> = w.iter().map(|s| *messages as f64 / s).collect();
        let (lo, hi) = (
            rates.iter().copied().fold(f64::INFINITY, f64::min),
            rates.iter().copied().fold(0.0, f64::max),
        );
        let (wm, mm) = (median(&mut w), median(&mut m));
        let r = *messages as f64 / wm;
        longest = r;
        table.row(vec![
            robot_time(*steps),
            messages.to_string(),
            format!("{:.1}", *bytes as f64 / 1048576.0),
            format!("{wm:.2}"),
            rate(r),
            rate(lo),
            rate(hi),
            format!("{mm:.0}"),
        ]);
        rows.push(json!({
            "steps": steps, "robot_time_s": *steps as f64 * super::sim::PERIOD_S,
            "messages": messages, "chunks": chunks, "mcap_bytes": bytes,
            "seconds_median": wm, "messages_per_s_median": r, "messages_per_s_min": lo,
            "messages_per_s_max": hi, "peak_rss_mib_median": mm,
            "repeats": xs.iter().map(|x| json!({"seconds": x.0, "peak_rss_mib": x.1})).collect::<Vec<_>>(),
        }));
    }
    for (_, dir, ..) in &logs {
        let _ = std::fs::remove_dir_all(dir);
    }
    let targets = vec![Target::at_least(
        "furrow report on the longest log (messages/s)",
        1e6,
        longest,
        "msgs/s",
    )];
    let text = format!(
        "logs of configs/field-circle-7m.toml written by furrow sim (all channels, views, zstd); \
         whole furrow report process, {REPEATS} alternated repeats\n{}",
        table.render()
    );
    Ok(Report {
        name: "analysis",
        text,
        results: json!({"repeats": REPEATS, "logs": rows}),
        targets,
    })
}
