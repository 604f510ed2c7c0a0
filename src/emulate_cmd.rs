//! `furrow emulate`: the simulated robot behind pseudo-terminals (issue 4). Placeholder.

use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `furrow emulate`.
#[derive(clap::Args)]
pub struct EmulateArgs {
    /// The scenario (TOML).
    pub config: PathBuf,
}

/// Runs `furrow emulate`.
pub fn run(_args: EmulateArgs) -> Result<()> {
    anyhow::bail!("furrow emulate is not built yet")
}
