//! `furrow report`: the log analysis (issue 5). Reads each log, measures and fits, and writes
//! `report.md`, `report.html`, `summary.json` and the Parquet tables into the output directory
//! (see `furrow_analysis::report`).

use anyhow::Result;
use furrow_analysis::indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use furrow_analysis::report::analyze::{analyze, AnalysisOptions};
use furrow_analysis::report::write_report;
use std::path::PathBuf;

/// Arguments of `furrow report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// MCAP logs written by `furrow sim`, `furrow run` or a robot.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Settle time (s): statistics leave out samples before it [default: the log's
    /// `metrics.settle_s`].
    #[arg(long)]
    pub settle: Option<f64>,
    /// Band of the settling time (m): the first time after which |cross-track| stays below it.
    #[arg(long, default_value_t = 0.05)]
    pub band: f64,
    /// No progress bar and no summary on stdout (warnings still go to stderr).
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `furrow report`.
pub fn run(args: ReportArgs) -> Result<()> {
    if let Some(s) = args.settle {
        if !s.is_finite() || s < 0.0 {
            anyhow::bail!("--settle must be a finite time >= 0 s, got {s}");
        }
    }
    if !args.band.is_finite() || args.band <= 0.0 {
        anyhow::bail!("--band must be a finite distance > 0 m, got {}", args.band);
    }
    let opts = AnalysisOptions {
        settle_s: args.settle,
        band_m: args.band,
    };
    let total: u64 = args
        .logs
        .iter()
        .map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0))
        .sum();
    let bar = if args.quiet {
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
    let mut runs = Vec::with_capacity(args.logs.len());
    let mut done = 0u64;
    for p in &args.logs {
        bar.set_message(p.display().to_string());
        let base = done;
        let progress = |n: u64| bar.set_position(base + n);
        let r = analyze(p, &opts, Some(&progress)).map_err(anyhow::Error::msg)?;
        done += std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        bar.set_position(done);
        for w in &r.warnings {
            bar.suspend(|| eprintln!("warning: {w}"));
        }
        runs.push(r);
    }
    bar.finish_and_clear();
    let written = write_report(&args.out, &runs).map_err(anyhow::Error::msg)?;
    if !args.quiet {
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
            args.out.display()
        );
    }
    Ok(())
}
