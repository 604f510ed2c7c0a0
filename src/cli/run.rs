//! `furrow run CONFIG [--out DIR] [--clock C] [--set K=V]... [--compare LIST] [--live [ADDR]] [--ros2]`:
//! the launcher.

use std::path::PathBuf;

use furrow_runtime::launcher::{self, RunOptions};

/// Arguments of `furrow run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// The scenario (TOML).
    config: PathBuf,
    /// Output directory for run.mcap and summary.json.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Clock mode (default: lockstep on the simulated hardware, realtime with
    /// `hw.kind = "serial"`, which only runs in real time).
    #[arg(long, value_parser = super::clock_arg())]
    clock: Option<furrow_runtime::clock::ClockMode>,
    /// Override a config field (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Run the stack once for each of these controllers, one line each, into
    /// `DIR/<controller>/` (e.g. xue2018,smc,kanayama).
    #[arg(long, value_name = "LIST")]
    compare: Option<String>,
    /// iceoryx2 prefix of this run (default: one per robot and launcher process).
    #[arg(long)]
    prefix: Option<String>,
    /// Do not print the human summary.
    #[arg(long)]
    quiet: bool,
    /// Serve a live view (Foxglove WebSocket) of the run at ADDR:PORT, from a process of its
    /// own; `[live]` in the config decimates channels.
    #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1,
          default_missing_value = furrow_runtime::launcher::LIVE_ADDR)]
    live: Option<std::net::SocketAddr>,
    /// Run the ROS 2 bridge beside the stack (`furrow ros2-bridge`: `/odom`, `/fix`, `/tf`,
    /// `/furrow/tracking_error`, and `/cmd_vel` with `[ros2] teleop = true`).
    #[arg(long)]
    ros2: bool,
}

/// Runs `furrow run`.
pub fn run(a: RunArgs) -> anyhow::Result<()> {
    let mut runs = Vec::new();
    match &a.compare {
        None => runs.push((a.out.clone(), a.set.clone())),
        Some(list) => {
            for kind in super::controllers(list)? {
                let mut set = a.set.clone();
                set.push(format!("controller.kind={}", kind.name()));
                runs.push((a.out.join(kind.name()), set));
            }
        }
    }
    for (out, set) in runs {
        let opts = RunOptions {
            config: a.config.clone(),
            out,
            clock: a.clock,
            set,
            prefix: a.prefix.clone(),
            live: a.live,
            ros2: a.ros2,
        };
        let done = launcher::run(&opts)?;
        if !a.quiet {
            println!("{}", done.summary.line(done.clock.name(), &opts.out));
        }
    }
    Ok(())
}
