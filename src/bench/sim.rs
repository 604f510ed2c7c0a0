use super::Report;
#[derive(clap::Args, Debug)]
pub struct WorkerArgs {}
pub fn run(_n: Option<u64>, _out: &std::path::Path) -> anyhow::Result<Report> { anyhow::bail!("todo") }
pub fn worker(_a: WorkerArgs) -> anyhow::Result<()> { Ok(()) }
