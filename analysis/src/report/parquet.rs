//! Parquet export in a hive layout, so the logs of a fleet can be queried together by polars,
//! DuckDB or Spark: `DIR/parquet/robot=<name>/run=<id>/<channel>.parquet`, one file per decoded
//! channel (`/pose/truth` → `pose_truth.parquet`) and `errors.parquet` with the aligned samples
//! and their errors ([`crate::metrics::align`]).
//!
//! [`Staged`] writes the channels' tables while the log is read: each batch of the reader is a
//! row group, compressed on a writing thread, into a staging directory beside the dataset
//! (`out/.furrow-staging-<pid>-<n>`). The tables join the run's directory only once the whole
//! report is written ([`place_run`]); if anything fails before, the staging directory is removed
//! (and one a killed report left is removed by the next report into `out`). A channel's
//! rows are then in the log's order, where a table written from memory is sorted by log time:
//! the same for a log written in time order, as MCAP writers normally write.

use super::analyze::RunReport;
use crate::error::Error;
use crate::read::{RowSink, BATCH_ROWS};
use polars::prelude::{BatchedWriter, Column, DataFrame, ParquetCompression, ParquetWriter};
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, SyncSender};
use std::sync::Mutex;
use std::thread::JoinHandle;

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

/// The aligned errors of samples `rows` as a table.
pub fn errors_frame(r: &RunReport, rows: std::ops::Range<usize>) -> Result<DataFrame, Error> {
    let a = &r.aligned;
    let f = |n: &str, v: &[f64]| Column::new(n.into(), v[rows.clone()].to_vec());
    let cols = vec![
        Column::new("time_ns".into(), a.log_time[rows.clone()].to_vec()),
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
        Column::new("saturated".into(), a.saturated[rows.clone()].to_vec()),
    ];
    DataFrame::new(rows.len(), cols).map_err(|e| Error::Output(format!("errors table: {e}")))
}

/// Writes the aligned errors by row groups of [`BATCH_ROWS`], so only one is copied at a time.
fn write_errors(path: &Path, r: &RunReport) -> Result<(), Error> {
    let cannot = |e: polars::error::PolarsError| {
        Error::Output(format!("cannot write {}: {e}", path.display()))
    };
    let n = r.aligned.len();
    let first = errors_frame(r, 0..n.min(BATCH_ROWS))?;
    let mut w = writer(path)?.batched(first.schema()).map_err(cannot)?;
    w.write_batch(&first).map_err(cannot)?;
    for start in (BATCH_ROWS..n).step_by(BATCH_ROWS) {
        w.write_batch(&errors_frame(r, start..(start + BATCH_ROWS).min(n))?)
            .map_err(cannot)?;
    }
    w.finish().map_err(cannot)?;
    Ok(())
}

fn writer(path: &Path) -> Result<ParquetWriter<File>, Error> {
    let f = File::create(path)
        .map_err(|e| Error::Output(format!("cannot create {}: {e}", path.display())))?;
    Ok(ParquetWriter::new(f).with_compression(ParquetCompression::Zstd(None)))
}

fn write(path: &Path, df: &mut DataFrame) -> Result<(), Error> {
    writer(path)?
        .finish(df)
        .map_err(|e| Error::Output(format!("cannot write {}: {e}", path.display())))?;
    Ok(())
}

/// Batches in flight to the writing thread: the reader runs ahead by at most these.
const IN_FLIGHT: usize = 4;

/// The writing thread: it ends with the files it wrote.
type Writing = JoinHandle<Result<Vec<String>, Error>>;

/// The channels' Parquet tables written while the log is read (see the module's doc).
pub struct Staged {
    dir: PathBuf,
    tx: Mutex<Option<SyncSender<(String, DataFrame)>>>,
    thread: Mutex<Option<Writing>>,
}

impl Staged {
    /// Starts the writing thread, into a staging directory `out/.furrow-staging-<pid>-<n>`
    /// (beside the dataset, not in it); removes those a killed report left.
    pub fn start(out: &Path) -> Result<Staged, Error> {
        static STAGED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = STAGED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        remove_abandoned(out);
        let dir = out.join(format!("{STAGING}{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .map_err(|e| Error::Output(format!("cannot create {}: {e}", dir.display())))?;
        let (tx, rx) = sync_channel::<(String, DataFrame)>(IN_FLIGHT);
        let into = dir.clone();
        let thread = std::thread::Builder::new()
            .name("parquet".into())
            .spawn(move || {
                let mut files: BTreeMap<String, (String, BatchedWriter<File>)> = BTreeMap::new();
                for (topic, rows) in rx {
                    if !files.contains_key(&topic) {
                        let name = channel_file(&topic);
                        let path = into.join(&name);
                        let w = writer(&path)?.batched(rows.schema()).map_err(|e| {
                            Error::Output(format!("cannot write {}: {e}", path.display()))
                        })?;
                        files.insert(topic.clone(), (name, w));
                    }
                    let (name, w) = files.get_mut(&topic).expect("inserted above");
                    w.write_batch(&rows).map_err(|e| {
                        Error::Output(format!("cannot write {}: {e}", into.join(&*name).display()))
                    })?;
                }
                let mut written = Vec::new();
                for (name, w) in files.into_values() {
                    w.finish().map_err(|e| {
                        Error::Output(format!("cannot write {}: {e}", into.join(&name).display()))
                    })?;
                    written.push(name);
                }
                Ok(written)
            })
            .map_err(|e| Error::Output(format!("cannot start the Parquet thread: {e}")))?;
        Ok(Staged {
            dir,
            tx: Mutex::new(Some(tx)),
            thread: Mutex::new(Some(thread)),
        })
    }

    /// Waits for the writing thread: its files, or its error.
    fn join(&self) -> Result<Vec<String>, Error> {
        drop(self.tx.lock().map(|mut t| t.take()));
        let thread = self.thread.lock().ok().and_then(|mut t| t.take());
        match thread.map(JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(Error::Output(format!(
                "the thread writing {} panicked",
                self.dir.display()
            ))),
            None => Err(Error::Output(format!(
                "the Parquet tables of {} were already finished",
                self.dir.display()
            ))),
        }
    }

    /// Finishes the tables; they stay staged until [`place_run`] moves them.
    pub fn finish(mut self) -> Result<StagedTables, Error> {
        let files = self.join()?;
        Ok(StagedTables {
            dir: std::mem::take(&mut self.dir),
            files,
        })
    }
}

/// A run's channel tables, written and staged; removed with it unless placed.
#[derive(Debug)]
pub struct StagedTables {
    dir: PathBuf,
    files: Vec<String>,
}

impl Drop for StagedTables {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Prefix of the staging directories in a report's output directory.
const STAGING: &str = ".furrow-staging-";

/// Removes the staging directories in `out` whose report process is gone (killed mid-way).
fn remove_abandoned(out: &Path) {
    let Ok(rd) = std::fs::read_dir(out) else {
        return;
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name
            .strip_prefix(STAGING)
            .and_then(|r| r.split('-').next())
            .and_then(|p| p.parse::<i32>().ok())
        else {
            continue;
        };
        if pid > 0 && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

impl RowSink for Staged {
    fn rows(&self, topic: &str, rows: DataFrame) -> Result<(), Error> {
        let sent = match self.tx.lock() {
            Ok(tx) => tx.as_ref().map(|tx| tx.send((topic.to_string(), rows))),
            Err(_) => None,
        };
        match sent {
            Some(Ok(())) => Ok(()),
            // The thread stopped: it says why.
            _ => Err(self.join().err().unwrap_or_else(|| {
                Error::Output(format!("the thread writing {} stopped", self.dir.display()))
            })),
        }
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        let _ = self.join();
        // A finished one gave its directory to its tables.
        if !self.dir.as_os_str().is_empty() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// Writes the run's tables (the errors beside its staged channels, or every table into its
/// directory); returns their file names.
pub fn write_run(out: &Path, r: &RunReport) -> Result<Vec<String>, Error> {
    let dir = match &r.parquet {
        Some(st) => st.dir.clone(),
        None => run_dir(out, r),
    };
    std::fs::create_dir_all(&dir)
        .map_err(|e| Error::Output(format!("cannot create {}: {e}", dir.display())))?;
    let mut written = Vec::new();
    match &r.parquet {
        Some(st) => written.extend(st.files.iter().cloned()),
        None => {
            for (topic, c) in &r.log.channels {
                let name = channel_file(topic);
                write(&dir.join(&name), &mut c.frame.clone())?;
                written.push(name);
            }
        }
    }
    write_errors(&dir.join("errors.parquet"), r)?;
    written.push("errors.parquet".into());
    Ok(written)
}

/// Moves a run's staged tables (`files`, with its errors) into its directory under `out`,
/// once the whole report is written.
pub fn place_run(out: &Path, r: &RunReport, files: &[String]) -> Result<(), Error> {
    let Some(st) = &r.parquet else {
        return Ok(());
    };
    let to = run_dir(out, r);
    std::fs::create_dir_all(&to)
        .map_err(|e| Error::Output(format!("cannot create {}: {e}", to.display())))?;
    for f in files {
        let (from, into) = (st.dir.join(f), to.join(f));
        std::fs::rename(&from, &into).map_err(|e| {
            Error::Output(format!(
                "cannot move {} to {}: {e} (the report's output directory must be the one \
                 its logs were analysed into)",
                from.display(),
                into.display()
            ))
        })?;
    }
    Ok(())
}
