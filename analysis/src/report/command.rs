//! `furrow report`: reads each log, measures and fits, writes the report files, and shows
//! progress and a line per log on a terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::PathBuf;

use super::analyze::{analyze_into, AnalysisOptions};
use super::write_report;
use crate::error::Error;

/// What `furrow report` was asked for.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// MCAP logs written by `furrow sim`, `furrow run` or a robot.
    pub logs: Vec<PathBuf>,
    /// Output directory.
    pub out: PathBuf,
    /// Settle time (s); `None`: each log's `metrics.settle_s`.
    pub settle_s: Option<f64>,
    /// Band of the settling time (m).
    pub band_m: f64,
    /// No progress bar and no summary on stdout (warnings still go to stderr).
    pub quiet: bool,
}

/// Runs `furrow report`.
pub fn run(opts: &ReportOptions) -> Result<(), Error> {
    if let Some(s) = opts.settle_s {
        if !s.is_finite() || s < 0.0 {
            return Err(Error::Usage(format!(
                "--settle must be a finite time >= 0 s, got {s}"
            )));
        }
    }
    if !opts.band_m.is_finite() || opts.band_m <= 0.0 {
        return Err(Error::Usage(format!(
            "--band must be a finite distance > 0 m, got {}",
            opts.band_m
        )));
    }
    let analysis = AnalysisOptions {
        settle_s: opts.settle_s,
        band_m: opts.band_m,
        source: None,
    };
    let size = |p: &PathBuf| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    let total: u64 = opts.logs.iter().map(size).sum();
    let bar = if opts.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("{msg} [{bar:30}] {bytes}/{total_bytes} ({eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b
    };
    let mut runs = Vec::with_capacity(opts.logs.len());
    let mut done = 0u64;
    for p in &opts.logs {
        bar.set_message(p.display().to_string());
        let base = done;
        let progress = |n: u64| bar.set_position(base + n);
        let r = analyze_into(p, &analysis, Some(&progress), &opts.out)?;
        done += size(p);
        bar.set_position(done);
        for w in &r.warnings {
            bar.suspend(|| eprintln!("warning: {w}"));
        }
        runs.push(r);
    }
    bar.finish_and_clear();
    let written = write_report(&opts.out, &runs)?;
    if !opts.quiet {
        for r in &runs {
            let e = &r.tracking.all;
            println!(
                "{}: {} on {}, after {:.1} s: cross-track bias {:+.4} m, std {:.4} m, |e| p95 {:.4} m; heading RMS {:.4} rad",
                r.log.path.display(),
                r.summary.controller,
                r.summary.reference,
                r.tracking.settle_s,
                e.cross_track_m.bias,
                e.cross_track_m.std,
                e.cross_track_m.p95_abs,
                e.heading_rad.rms
            );
        }
        println!(
            "wrote {} files in {} (report.html, report.md, summary.json, parquet/)",
            written.len(),
            opts.out.display()
        );
    }
    Ok(())
}
