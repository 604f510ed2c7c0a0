//! `furrow bench analysis`: MCAP messages per second through `furrow report`, on logs of 1 min,
//! 10 min and 1 h of robot time at 100 Hz written by `furrow sim` (every channel, Foxglove
//! views, zstd chunks), with the peak memory of the report process.
//!
//! The rate counts every message in the file (the log's MCAP statistics) over the whole
//! `furrow report` process: start, read and decode, metrics, fits, plots, Parquet, report files.
//! Three alternated repeats per log; medians are quoted. `--samples 3600000` makes the longest
//! log ten hours (the Python reader then takes about five minutes on it).
//!
//! The peer is the reader a user would otherwise write: the Python `mcap` package with
//! `mcap-protobuf-support`, decoding every message of the longest log
//! (`tests/support/decode_mcap.py`, decode only, once). Its interpreter is `$FURROW_BENCH_PYTHON`
//! (the tests' virtual environment has both packages), else `python3`; without the packages the
//! row says so and the ratio is not measured.

use crate::error::{Context, Result};
use serde_json::json;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use super::sim::{lengths, median, robot_time, run_measured, sets, CONFIG, DEFAULT_SAMPLES};
use super::table::{rate, Table};
use super::{Report, Target};

const REPEATS: usize = 3;
const DECODE_PY: &str = include_str!("../../tests/support/decode_mcap.py");

/// What the Python reader did with a log: messages/s, or why it did not run.
fn python_decode(log: &Path, out: &Path) -> std::result::Result<(u64, f64), String> {
    let py = std::env::var("FURROW_BENCH_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = out.join("decode_mcap.py");
    std::fs::write(&script, DECODE_PY)
        .map_err(|e| format!("cannot write {}: {e}", script.display()))?;
    let o = Command::new(&py)
        .arg(&script)
        .arg(log)
        .output()
        .map_err(|e| format!("cannot run {py}: {e}"))?;
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        let last = err.lines().last().unwrap_or("").to_string();
        return Err(format!(
            "{py} could not decode it ({last}); set FURROW_BENCH_PYTHON to an interpreter with \
             the mcap and mcap-protobuf-support packages (tests/support/requirements.txt)"
        ));
    }
    let v: serde_json::Value = serde_json::from_slice(&o.stdout)
        .map_err(|e| format!("{py}: its output is not the JSON expected: {e}"))?;
    match (v["messages"].as_u64(), v["seconds"].as_f64()) {
        (Some(n), Some(s)) if s > 0.0 => Ok((n, s)),
        _ => Err(format!("{py}: no count or time in {v}")),
    }
}

/// Messages and chunks in an MCAP file, from its summary section.
///
/// The file is mapped, not read: `Summary::read` touches its ends only. Reading it whole would
/// raise this process's peak RSS to the log's size, and a child's `ru_maxrss` starts from its
/// parent's peak (Linux keeps it across the exec of a vfork-ed child), so every report measured
/// after would seem to need at least that much.
fn counts(log: &Path) -> Result<(u64, u64)> {
    let file =
        std::fs::File::open(log).with_context(|| format!("cannot open {}", log.display()))?;
    // SAFETY: a read-only mapping of a file this benchmark wrote and nothing changes meanwhile.
    let bytes = unsafe { memmap2::Mmap::map(&file) }
        .with_context(|| format!("cannot map {}", log.display()))?;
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
    let (mut longest, mut longest_mib) = (0.0, 0.0);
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
        (longest, longest_mib) = (r, mm);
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
    let (_, longest_dir, longest_messages, ..) = logs.last().expect("three logs");
    super::progress("analysis: the Python mcap reader on the longest log");
    let python = python_decode(&longest_dir.join("run.mcap"), out);
    super::progress_done();
    let mut targets = vec![
        Target::at_least(
            "furrow report on the longest log (messages/s)",
            3e6,
            longest,
            "msgs/s",
        ),
        Target::at_most(
            "peak memory of furrow report on the longest log",
            200.0,
            longest_mib,
            "MiB",
        ),
    ];
    let python_json = match &python {
        Ok((n, s)) => {
            let py_rate = *n as f64 / s;
            table.row(vec![
                // Its own timer: reading and decoding, without the interpreter's start.
                "Python mcap, decode only (wall s: its decode loop)".into(),
                n.to_string(),
                String::new(),
                format!("{s:.2}"),
                rate(py_rate),
                String::new(),
                String::new(),
                String::new(),
            ]);
            targets.push(Target::at_least(
                "furrow report (all outputs) over the Python reader's decoding alone, longest log",
                30.0,
                longest / py_rate,
                "×",
            ));
            json!({"messages": n, "seconds": s, "messages_per_s": py_rate,
                   "same_count": n == longest_messages, "report_over_python": longest / py_rate})
        }
        Err(why) => json!({"not_run": why}),
    };
    for (_, dir, ..) in &logs {
        let _ = std::fs::remove_dir_all(dir);
    }
    let text = format!(
        "logs of configs/field-circle-7m.toml written by furrow sim (all channels, views, zstd); \
         whole furrow report process, {REPEATS} alternated repeats; the Python mcap reader \
         (mcap + mcap-protobuf-support) decoding the longest log once{}\n{}",
        python
            .as_ref()
            .err()
            .map_or(String::new(), |why| format!(" — not run: {why}")),
        table.render()
    );
    Ok(Report {
        name: "analysis",
        text,
        results: json!({"repeats": REPEATS, "logs": rows, "python": python_json}),
        targets,
    })
}
