//! The on-robot process commands (`furrow hw-io|estimator|reference|controller|composed|logger`)
//! the live view's (`furrow viz`) and the ROS 2 bridge's (`furrow ros2-bridge`), as the
//! launcher starts them.

use std::path::PathBuf;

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
    #[arg(long, value_parser = super::clock_arg(), default_value = "lockstep")]
    clock: furrow_runtime::clock::ClockMode,
    /// iceoryx2 `global.prefix` (the launcher gives each run its own).
    #[arg(long)]
    prefix: Option<String>,
    /// Origin of the run clock (ns since the Unix epoch); default: the config's epoch in
    /// lockstep, the launcher's start time in realtime.
    #[arg(long)]
    origin_ns: Option<u64>,
    /// Estimator: resume from this pose (the launcher's, on a restart).
    #[arg(long, hide = true)]
    resume_pose: Option<String>,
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

/// Arguments of `furrow viz`.
#[derive(clap::Args, Clone, Debug)]
pub struct VizArgs {
    #[command(flatten)]
    node: NodeArgs,
    /// Where the live view's WebSocket server listens.
    #[arg(long, value_name = "ADDR:PORT", default_value = furrow_runtime::launcher::LIVE_ADDR)]
    live: std::net::SocketAddr,
    /// Directory for `live.json` (what was forwarded and lost) at the end.
    #[arg(long)]
    out: Option<PathBuf>,
}

impl TryFrom<NodeArgs> for NodeOptions {
    type Error = furrow_runtime::Error;
    fn try_from(a: NodeArgs) -> furrow_runtime::Result<Self> {
        Ok(NodeOptions {
            config: a.config,
            set: a.set,
            clock: a.clock,
            prefix: a.prefix,
            origin_ns: a.origin_ns,
            resume_pose: a
                .resume_pose
                .as_deref()
                .map(furrow_runtime::resume::decode)
                .transpose()?,
        })
    }
}

/// Runs hw-io.
pub fn hw_io(a: NodeArgs) -> anyhow::Result<()> {
    Ok(process::hw_io::run(&NodeOptions::try_from(a)?)?)
}

/// Runs one control node in its own process.
pub fn alone(node: furrow_control::msg::Process, a: NodeArgs) -> anyhow::Result<()> {
    Ok(process::chain::alone(&NodeOptions::try_from(a)?, node)?)
}

/// Runs the nodes of `runtime.compose` in one process.
pub fn composed(a: NodeArgs) -> anyhow::Result<()> {
    Ok(process::chain::composed(&NodeOptions::try_from(a)?)?)
}

/// Runs the logger.
pub fn logger(a: LoggerArgs) -> anyhow::Result<()> {
    Ok(process::logger::run(
        &NodeOptions::try_from(a.node)?,
        &a.out,
    )?)
}

/// Runs the live view.
pub fn viz(a: VizArgs) -> anyhow::Result<()> {
    Ok(process::viz::run(&process::viz::VizOptions {
        node: NodeOptions::try_from(a.node)?,
        addr: a.live,
        out: a.out,
    })?)
}

/// Runs the ROS 2 bridge.
pub fn ros2_bridge(a: NodeArgs) -> anyhow::Result<()> {
    Ok(process::ros2_bridge::run(&NodeOptions::try_from(a)?)?)
}
