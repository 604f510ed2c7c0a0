//! Parquet export in a hive layout, so the logs of a fleet can be queried together by polars,
//! DuckDB or Spark: `DIR/parquet/robot=<name>/run=<id>/<channel>.parquet`, one file per decoded
//! channel (`/pose/truth` → `pose_truth.parquet`) and `errors.parquet` with the aligned samples
//! and their errors ([`crate::metrics::align`]).

use super::analyze::RunReport;
use crate::error::Error;
use polars::prelude::{Column, DataFrame, ParquetCompression, ParquetWriter};
use std::path::{Path, PathBuf};

/// File name of a channel's table.
pub fn channel_file(topic: &str) -> String {
    let s: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{}.parquet", if s.is_empty() { "root".into() } else { s })
}

/// The directory of a run.
pub fn run_dir(out: &Path, r: &RunReport) -> PathBuf {
    out.join("parquet")
        .join(format!("robot={}", r.run.config.robot.name))
        .join(format!("run={}", r.run_id))
}

/// The aligned errors as a table.
pub fn errors_frame(r: &RunReport) -> Result<DataFrame, Error> {
    let a = &r.aligned;
    let f = |n: &str, v: &Vec<f64>| Column::new(n.into(), v.clone());
    let cols = vec![
        Column::new("time_ns".into(), a.log_time.clone()),
        f("t", &a.t),
        f("x", &a.x),
        f("y", &a.y),
        f("theta", &a.theta),
        f("ref_x", &a.ref_x),
        f("ref_y", &a.ref_y),
        f("ref_theta", &a.ref_theta),
        f("ref_s", &a.ref_s),
        f("x_e", &a.x_e),
        f("y_e", &a.y_e),
        f("theta_e", &a.theta_e),
        f("position_error", &a.position_error),
        f("path_s", &a.path_s),
        f("cross_track", &a.cross_track),
        f("along_track", &a.along_track),
        f("heading_error", &a.heading_error),
        f("cmd_v", &a.cmd_v),
        f("cmd_omega", &a.cmd_omega),
        Column::new("saturated".into(), a.saturated.clone()),
    ];
    DataFrame::new(a.len(), cols).map_err(|e| Error::Output(format!("errors table: {e}")))
}

fn write(path: &Path, df: &mut DataFrame) -> Result<(), Error> {
    let f = std::fs::File::create(path)
        .map_err(|e| Error::Output(format!("cannot create {}: {e}", path.display())))?;
    ParquetWriter::new(f)
        .with_compression(ParquetCompression::Zstd(None))
        .finish(df)
        .map_err(|e| Error::Output(format!("cannot write {}: {e}", path.display())))?;
    Ok(())
}

/// Writes the run's tables; returns the files written (relative to `out`).
pub fn write_run(out: &Path, r: &RunReport) -> Result<Vec<String>, Error> {
    let dir = run_dir(out, r);
    std::fs::create_dir_all(&dir)
        .map_err(|e| Error::Output(format!("cannot create {}: {e}", dir.display())))?;
    let mut written = Vec::new();
    for (topic, c) in &r.log.channels {
        let name = channel_file(topic);
        write(&dir.join(&name), &mut c.frame.clone())?;
        written.push(name);
    }
    write(&dir.join("errors.parquet"), &mut errors_frame(r)?)?;
    written.push("errors.parquet".into());
    Ok(written)
}
