//! `furrow identify LOG [--out DIR] [--quiet]`.

use std::path::PathBuf;

use furrow_analysis::identify::identify;
use furrow_analysis::read::{read_log, ReadOptions};
use furrow_analysis::run::Run;

/// Arguments of `furrow identify`.
#[derive(clap::Args)]
pub struct IdentifyArgs {
    /// An MCAP log of `furrow sim`, `furrow run` or a robot.
    log: PathBuf,
    /// Output directory: identification.json and plant.toml.
    #[arg(long, default_value = "identify")]
    out: PathBuf,
    /// Do not print the fragment.
    #[arg(long)]
    quiet: bool,
}

/// Runs `furrow identify`.
pub fn run(a: IdentifyArgs) -> anyhow::Result<()> {
    let log = read_log(&a.log, &ReadOptions::default())?;
    if let Some(t) = &log.truncation {
        eprintln!("warning: {}", t.warning(&a.log));
    }
    let id = identify(&log, &Run::from_log(&log)?)?;
    std::fs::create_dir_all(&a.out)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", a.out.display()))?;
    id.write(&a.out)?;
    if !a.quiet {
        print!("{}", id.fragment());
    }
    Ok(())
}
