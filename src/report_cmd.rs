//! `furrow report`: the log analysis (issue 5). Placeholder until the analysis lands.

use anyhow::Result;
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
}

/// Runs `furrow report`.
pub fn run(_args: ReportArgs) -> Result<()> {
    anyhow::bail!("furrow report is not built yet")
}
