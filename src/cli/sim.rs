//! `furrow sim CONFIG [--out DIR] [--set K=V]... [--compare LIST] [--quiet]`.

use std::path::PathBuf;

use furrow_runtime::sim::{self, SimOptions};

/// Arguments of `furrow sim`.
#[derive(clap::Args)]
pub struct SimArgs {
    /// The scenario (TOML), e.g. configs/paper-circle.toml.
    config: PathBuf,
    /// Output directory (created if missing).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Override a config field, e.g. --set controller.k1=20 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Run each of these controllers on the scenario, one line each, into `DIR/<controller>/`
    /// (e.g. xue2018,smc,kanayama).
    #[arg(long, value_name = "LIST")]
    compare: Option<String>,
    /// Do not print the human summary.
    #[arg(long)]
    quiet: bool,
}

/// Runs `furrow sim`.
pub fn run(a: SimArgs) -> anyhow::Result<()> {
    let Some(list) = &a.compare else {
        let opts = SimOptions {
            config: a.config,
            out: a.out,
            set: a.set,
        };
        let summary = sim::run(&opts)?;
        if !a.quiet {
            println!("{}", summary.describe(&opts.out));
        }
        return Ok(());
    };
    for kind in super::controllers(list)? {
        let mut set = a.set.clone();
        set.push(format!("controller.kind={}", kind.name()));
        let opts = SimOptions {
            config: a.config.clone(),
            out: a.out.join(kind.name()),
            set,
        };
        let summary = sim::run(&opts)?;
        if !a.quiet {
            println!("{}", summary.line("sim", &opts.out));
        }
    }
    Ok(())
}
