//! One log analysed: read, aligned, measured and fitted.

use crate::error::Error;
use crate::events::{event_spans, EventSpan};
use crate::fits::{self, gps_intervals, Fits};
use crate::metrics::align::{align_on, Aligned, PoseSource};
use crate::metrics::{self, Tracking};
use crate::read::{read_log, Log, ReadOptions};
use crate::run::Run;
use furrow_control::config::ReferenceKind;
use furrow_log::summary::{summarize, RunInfo, Sample, TrackingSummary};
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
}

/// FNV-1a 64 of the file at `path`, streamed.
pub fn content_id(path: &Path) -> Result<String, Error> {
    let mut f = std::fs::File::open(path).map_err(|e| Error::Read {
        path: path.to_path_buf(),
        message: format!("cannot open: {e}"),
    })?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(|e| Error::Read {
            path: path.to_path_buf(),
            message: format!("read error: {e}"),
        })?;
        if n == 0 {
            break;
        }
        for &b in &buf[..n] {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    Ok(format!("{h:016x}"))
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

/// Reads and analyses the log at `path`. `progress` gets the bytes read.
pub fn analyze(
    path: &Path,
    opts: &AnalysisOptions,
    progress: Option<&dyn Fn(u64)>,
) -> Result<RunReport, Error> {
    let log = read_log(
        path,
        &ReadOptions {
            topics: None,
            progress,
        },
    )?;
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
    let summary = summarize(&info, &samples);
    let lap = run.path.is_closed().then(|| run.path.length());
    let mut tracking =
        metrics::tracking(&aligned, settle_s, opts.band_m, lap, &segment_starts(&run));
    tracking.field_job = metrics::field_job::of(&aligned, cfg, settle_s);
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
    let fits = fits::fit_all(&intervals, cfg.robot.track_width_m, &settled, dt);
    let spans = event_spans(&log, &run).unwrap_or_else(|e| {
        warnings.push(format!("field events not shown: {e}"));
        Vec::new()
    });
    Ok(RunReport {
        run_id: content_id(path)?,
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
