//! One log analysed: read, aligned, measured and fitted.

use super::parquet;
use crate::error::Error;
use crate::events::{event_spans, EventSpan};
use crate::fits::{self, gps_intervals, Fits};
use crate::metrics::align::{align_on, Aligned, PoseSource};
use crate::metrics::{self, Tracking};
use crate::read::columns::LOG_TIME;
use crate::read::{read_from, Keep, Log, ReadOptions, RowSink};
use crate::run::Run;
use furrow_control::config::ReferenceKind;
use furrow_control::msg::{topic, ParamMsg};
use furrow_log::summary::{summarize, ParamChanged, RunInfo, Sample, TrackingSummary};
use std::io::Read;
use std::path::Path;

/// Options of an analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisOptions {
    /// Settle time (s); `None`: the log's config `metrics.settle_s`.
    pub settle_s: Option<f64>,
    /// Band of the settling time (m).
    pub band_m: f64,
    /// The pose the errors are of: `None`, the truth where the log has it, else the estimate.
    pub source: Option<PoseSource>,
}

impl Default for AnalysisOptions {
    fn default() -> Self {
        AnalysisOptions {
            settle_s: None,
            band_m: 0.05,
            source: None,
        }
    }
}

/// Everything a report shows about one run.
pub struct RunReport {
    pub log: Log,
    pub run: Run,
    /// `run=<id>` of the Parquet layout: FNV-1a 64 of the file's bytes, 16 hex digits.
    pub run_id: String,
    pub aligned: Aligned,
    pub source: PoseSource,
    /// The summary `furrow sim` writes, recomputed from the log.
    pub summary: TrackingSummary,
    pub tracking: Tracking,
    pub fits: Fits,
    pub intervals: Vec<gps_intervals::Interval>,
    /// The scripted field events (`/events`), shaded in the time plots.
    pub spans: Vec<EventSpan>,
    /// Warnings (truncation, skipped channels).
    pub warnings: Vec<String>,
    /// The channels' Parquet tables written while the log was read (by [`analyze_into`]),
    /// staged until the report is written; `None` when the report writes them from
    /// [`RunReport::log`].
    pub parquet: Option<parquet::StagedTables>,
}

/// A reader that hashes what passes through it (FNV-1a 64), so the run's id costs no second
/// pass over the file.
struct Hashing<R> {
    inner: R,
    hash: u64,
}

impl<R: Read> Read for Hashing<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            self.hash ^= u64::from(b);
            self.hash = self.hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
        Ok(n)
    }
}

impl<R: Read> Hashing<R> {
    fn new(inner: R) -> Self {
        Hashing {
            inner,
            hash: 0xcbf2_9ce4_8422_2325,
        }
    }

    /// The hash of the whole input: what the reader left (after a truncation) is read too.
    fn finish(mut self) -> std::io::Result<String> {
        std::io::copy(&mut self, &mut std::io::sink())?;
        Ok(format!("{:016x}", self.hash))
    }
}

/// FNV-1a 64 of the file at `path`, streamed.
pub fn content_id(path: &Path) -> Result<String, Error> {
    let f = open(path)?;
    Hashing::new(f).finish().map_err(|e| Error::Read {
        path: path.to_path_buf(),
        message: format!("read error: {e}"),
    })
}

fn open(path: &Path) -> Result<std::fs::File, Error> {
    std::fs::File::open(path).map_err(|e| Error::Read {
        path: path.to_path_buf(),
        message: format!("cannot open the log: {e} (check the path)"),
    })
}

/// The fields the analysis reads, by channel (alignment, fits, events, plots): all that a
/// streamed analysis keeps in memory. A field missing here is an error of the streamed report,
/// which `tests/report_stream.rs` compares with the report of the whole log.
const READ_FIELDS: &[(&str, &[&str])] = &[
    (topic::POSE_TRUTH, &["valid_ns", "x", "y", "theta", "v"]),
    (topic::POSE, &["valid_ns", "x", "y", "theta", "v"]),
    (topic::REFERENCE, &["valid_ns", "x", "y", "theta", "s"]),
    (topic::COMMAND, &["valid_ns", "v", "omega", "saturated"]),
    (
        topic::GPS,
        &[
            "valid_ns",
            "speed_mps",
            "course_rad",
            "quality",
            "east",
            "north",
            "sigma_m",
        ],
    ),
    (topic::WHEELS, &["valid_ns", "left_mps", "right_mps"]),
    (topic::EVENTS, &["valid_ns", "active_mask"]),
    (topic::PARAMS, &["valid_ns", "value", "param", "source"]),
];

fn read_field(topic: &str, field: &str) -> bool {
    READ_FIELDS
        .iter()
        .any(|(t, fs)| *t == topic && (field == LOG_TIME || fs.contains(&field)))
}

/// The parameter changes of the log (`/params`), as the run's summary told them.
fn param_changes(log: &Log, run: &Run) -> Result<Vec<ParamChanged>, Error> {
    let Some(df) = log.channel(topic::PARAMS) else {
        return Ok(Vec::new());
    };
    let t = topic::PARAMS;
    let valid = crate::frame::u64s(df, t, "valid_ns")?;
    let value = crate::frame::f64s(df, t, "value")?;
    let param = crate::frame::f64s(df, t, "param")?;
    let source = crate::frame::f64s(df, t, "source")?;
    Ok((0..valid.len())
        .map(|i| {
            let m = ParamMsg {
                valid_ns: valid[i],
                value: value[i],
                param: param[i] as u32,
                source: source[i] as u32,
                ..Default::default()
            };
            ParamChanged::of(&m, run.origin_ns)
        })
        .collect())
}

/// Arc lengths of a polyline's waypoints on its path (projected in order), for per-segment
/// statistics; the path length is appended for a closed polyline.
fn segment_starts(run: &Run) -> Vec<f64> {
    let r = &run.config.reference;
    if r.kind != ReferenceKind::Polyline {
        return Vec::new();
    }
    let Some(w) = &r.waypoints else {
        return Vec::new();
    };
    let path = run.path.as_ref();
    let mut out: Vec<f64> = Vec::with_capacity(w.len() + 1);
    let mut hint = None;
    for &[x, y] in w {
        let s = path.project(x, y, hint);
        hint = Some(s);
        out.push(s);
    }
    out[0] = out[0].min(0.0);
    if path.is_closed() {
        out.push(path.length());
    }
    out
}

/// Reads and analyses the log at `path`, keeping every channel whole in [`RunReport::log`].
/// `progress` gets the bytes read.
pub fn analyze(
    path: &Path,
    opts: &AnalysisOptions,
    progress: Option<&dyn Fn(u64)>,
) -> Result<RunReport, Error> {
    analyze_with(path, opts, progress, None)
}

/// As [`analyze`], writing each channel's Parquet table by row groups while the log is read, on
/// a second thread, staged under `out` until [`super::write_report`] into `out` places them in
/// the run's directory ([`parquet::run_dir`]), and keeping in
/// [`RunReport::log`] only the fields the analysis reads: memory is then a chunk, a batch per
/// channel and those columns, not the whole log.
pub fn analyze_into(
    path: &Path,
    opts: &AnalysisOptions,
    progress: Option<&dyn Fn(u64)>,
    out: &Path,
) -> Result<RunReport, Error> {
    analyze_with(path, opts, progress, Some(out))
}

fn analyze_with(
    path: &Path,
    opts: &AnalysisOptions,
    progress: Option<&dyn Fn(u64)>,
    out: Option<&Path>,
) -> Result<RunReport, Error> {
    let staged = out.map(parquet::Staged::start).transpose()?;
    let file = open(path)?;
    let file_bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
    let mut file = Hashing::new(file);
    let log = read_from(
        &mut file,
        file_bytes,
        path,
        &ReadOptions {
            topics: None,
            progress,
            keep: staged.as_ref().map(|_| &read_field as &Keep),
            sink: staged.as_ref().map(|s| s as &dyn RowSink),
        },
    )?;
    let run_id = file.finish().map_err(|e| Error::Read {
        path: path.to_path_buf(),
        message: format!("read error: {e}"),
    })?;
    let mut warnings = Vec::new();
    if let Some(t) = &log.truncation {
        warnings.push(t.warning(path));
    }
    for s in &log.skipped {
        warnings.push(format!("{}: channel {s}", path.display()));
    }
    let run = Run::from_log(&log)?;
    let (aligned, source) = align_on(&log, &run, opts.source)?;
    let cfg = &run.config;
    let settle_s = opts.settle_s.unwrap_or(cfg.metrics.settle_s);
    let dt = cfg.sim.control_period_s;
    let info = RunInfo::of(cfg, source.name(), aligned.len() as f64 * dt, settle_s);
    // The fits use the GPS intervals after the settle time, like the statistics.
    // A log without usable GPS or wheel channels still gets its tracking metrics.
    let mut intervals = gps_intervals::intervals(&log).unwrap_or_else(|e| {
        warnings.push(format!("slip and calibration fits skipped: {e}"));
        Vec::new()
    });
    intervals.retain(|i| run.t(i.mid_ns) >= settle_s);
    let settled: Vec<f64> = (0..aligned.len())
        .filter(|&i| aligned.t[i] >= settle_s)
        .map(|i| aligned.cross_track[i])
        .collect();
    let lap = run.path.is_closed().then(|| run.path.length());
    // The fits (the distribution's search, the autocorrelation) on the other core.
    let (fits, (summary, tracking)) = rayon::join(
        || fits::fit_all(&intervals, cfg.robot.track_width_m, &settled, dt),
        || {
            let mut tracking =
                metrics::tracking(&aligned, settle_s, opts.band_m, lap, &segment_starts(&run));
            tracking.field_job = metrics::field_job::of(&aligned, cfg, settle_s);
            // The samples of the summary only while it is computed.
            let samples: Vec<Sample> = (0..aligned.len())
                .map(|i| Sample {
                    t: aligned.t[i],
                    x_e: aligned.x_e[i],
                    y_e: aligned.y_e[i],
                    theta_e: aligned.theta_e[i],
                    cross_track: aligned.cross_track[i],
                    v: aligned.cmd_v[i],
                    omega: aligned.cmd_omega[i],
                    saturated: aligned.saturated[i],
                })
                .collect();
            (summarize(&info, &samples), tracking)
        },
    );
    let mut summary = summary;
    summary.param_changes = param_changes(&log, &run)?;
    let spans = event_spans(&log, &run).unwrap_or_else(|e| {
        warnings.push(format!("field events not shown: {e}"));
        Vec::new()
    });
    let parquet = staged.map(parquet::Staged::finish).transpose()?;
    Ok(RunReport {
        run_id,
        parquet,
        log,
        run,
        aligned,
        source,
        summary,
        tracking,
        fits,
        intervals,
        spans,
        warnings,
    })
}
