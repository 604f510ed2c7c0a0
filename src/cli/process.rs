//! The on-robot process commands (`furrow hw-io|estimator|reference|controller|logger`), as
//! the launcher starts them.

use std::path::PathBuf;

use furrow_control::msg::Process;
use furrow_runtime::process::{self, NodeOptions};

/// Arguments of every process command.
#[derive(clap::Args, Clone, Debug)]
pub struct NodeArgs {
    /// The scenario (TOML).
    config: PathBuf,
    /// Override a config field (repeatable), as for `furrow sim`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Clock mode.
    #[arg(long, value_enum, default_value = "lockstep")]
    clock: super::Clock,
    /// iceoryx2 `global.prefix` (the launcher gives each run its own).
    #[arg(long)]
    prefix: Option<String>,
    /// Origin of the run clock (ns since the Unix epoch); default: the config's epoch in
    /// lockstep, the launcher's start time in realtime.
    #[arg(long)]
    origin_ns: Option<u64>,
}

/// Arguments of `furrow logger`.
#[derive(clap::Args, Clone, Debug)]
pub struct LoggerArgs {
    #[command(flatten)]
    node: NodeArgs,
    /// Output directory for run.mcap and summary.json.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

impl From<NodeArgs> for NodeOptions {
    fn from(a: NodeArgs) -> Self {
        NodeOptions {
            config: a.config,
            set: a.set,
            clock: a.clock.into(),
            prefix: a.prefix,
            origin_ns: a.origin_ns,
        }
    }
}

/// Runs one of the control processes (not the logger, which has an output directory).
pub fn run(p: Process, a: NodeArgs) -> anyhow::Result<()> {
    let opts = NodeOptions::from(a);
    match p {
        Process::HwIo => process::hw_io::run(&opts)?,
        Process::Estimator => process::estimator::run(&opts)?,
        Process::Reference => process::reference::run(&opts)?,
        Process::Controller => process::controller::run(&opts)?,
        Process::Logger => anyhow::bail!("the logger is started with `furrow logger`"),
    }
    Ok(())
}

/// Runs the logger.
pub fn logger(a: LoggerArgs) -> anyhow::Result<()> {
    Ok(process::logger::run(&a.node.into(), &a.out)?)
}
