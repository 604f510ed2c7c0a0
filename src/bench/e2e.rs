use super::Report;
pub fn run(_n: Option<u64>, _out: &std::path::Path) -> anyhow::Result<Report> { anyhow::bail!("todo") }
