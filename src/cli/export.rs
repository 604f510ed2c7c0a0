//! `furrow export --ros2 LOG [--out DIR]`.

use std::path::PathBuf;

use furrow_analysis::export;

/// Arguments of `furrow export`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("format").required(true).args(["ros2"])))]
pub struct ExportArgs {
    /// A rosbag2 bag (MCAP storage, CDR messages) of standard ROS 2 types.
    #[arg(long)]
    ros2: bool,
    /// An MCAP log written by `furrow sim`, `furrow run` or a robot.
    log: PathBuf,
    /// The bag's directory, which must not exist [default: LOG's name with `_ros2`, beside it].
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Runs `furrow export`.
pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    let out = a.out.unwrap_or_else(|| export::default_bag_dir(&a.log));
    let done = export::ros2(&a.log, &out)?;
    if let Some(t) = &done.truncation {
        eprintln!("warning: {}", t.warning(&a.log));
    }
    println!("{}", done.dir.display());
    for (name, ty, n) in &done.topics {
        println!("  {name:<24} {ty:<32} {n}");
    }
    Ok(())
}
