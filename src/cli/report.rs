//! `furrow report LOG... [--out DIR] [--settle S] [--band M] [--quiet]`.

use std::path::PathBuf;

use furrow_analysis::report::command::{self, ReportOptions};

/// Arguments of `furrow report`.
#[derive(clap::Args)]
pub struct ReportArgs {
    /// MCAP logs written by `furrow sim`, `furrow run` or a robot.
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "report")]
    out: PathBuf,
    /// Settle time (s): statistics leave out samples before it [default: the log's
    /// `metrics.settle_s`].
    #[arg(long)]
    settle: Option<f64>,
    /// Band of the settling time (m): the first time after which |cross-track| stays below it.
    #[arg(long, default_value_t = 0.05)]
    band: f64,
    /// No progress bar and no summary on stdout (warnings still go to stderr).
    #[arg(long)]
    quiet: bool,
}

/// Runs `furrow report`.
pub fn run(a: ReportArgs) -> anyhow::Result<()> {
    Ok(command::run(&ReportOptions {
        logs: a.logs,
        out: a.out,
        settle_s: a.settle,
        band_m: a.band,
        quiet: a.quiet,
    })?)
}
