//! `furrow replay LOG [--set K=V]... [--plant logged|identified] [--seeds N] [--out DIR]
//! [--quiet]`.

use std::path::PathBuf;

use furrow_analysis::replay::{replay, PlantSource, ReplayOptions};

/// Arguments of `furrow replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// An MCAP log of `furrow sim`, `furrow run` or a robot.
    log: PathBuf,
    /// Override a field of the logged config, e.g. --set controller.kind=kanayama (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// The plant to replay on [default: the logged one for a simulator's log, the identified
    /// one for a robot's].
    #[arg(long, value_parser = ["logged", "identified"])]
    plant: Option<String>,
    /// Replays on this many seeds from the logged one; the fidelity bound is then judged on
    /// their mean p95 (a robot's noise is not the simulator's).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// Output directory.
    #[arg(long, default_value = "replay")]
    out: PathBuf,
    /// Do not print the comparison.
    #[arg(long)]
    quiet: bool,
}

/// Runs `furrow replay`.
pub fn run(a: ReplayArgs) -> anyhow::Result<()> {
    let r = replay(
        &ReplayOptions {
            log: a.log,
            set: a.set,
            out: a.out,
            plant: a.plant.as_deref().and_then(PlantSource::from_name),
            seeds: a.seeds,
        },
        &furrow_runtime::sim::InProcess,
    )?;
    if !a.quiet {
        print!("{}", r.markdown());
    }
    Ok(())
}
