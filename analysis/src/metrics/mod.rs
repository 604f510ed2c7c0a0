//! Tracking metrics of a run: the pose against the reference path.
//!
//! - [`align`]: pose, reference and command sample by sample, and the errors of each sample;
//! - [`error_stats`]: bias, std, RMS, |e| p50/p95/max of one error;
//! - [`groups`]: the same per lap (closed paths) and per segment (polylines);
//! - [`settling`]: the settling time of the cross-track error;
//! - [`field_job`]: per pass and per turn, pass-to-pass error and coverage of a field job.

pub mod align;
pub mod error_stats;
pub mod field_job;
pub mod groups;
pub mod settling;

use align::Aligned;
use error_stats::ErrorStats;
use groups::Group;
use serde::Serialize;

/// The four errors' statistics over one set of samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct ErrorSet {
    /// Signed cross-track error (m), positive left of the path.
    pub cross_track_m: ErrorStats,
    /// Along-track error `s − s_r` (m), positive ahead of the reference robot.
    pub along_track_m: ErrorStats,
    /// Heading error `wrap(θ − θ_path)` (rad), positive turned left of the path.
    pub heading_rad: ErrorStats,
    /// Distance to the reference robot (m).
    pub position_m: ErrorStats,
}

impl ErrorSet {
    /// Statistics of the samples `idx` of `a`.
    pub fn of(a: &Aligned, idx: &[usize]) -> ErrorSet {
        let pick = |v: &[f64]| -> Vec<f64> { idx.iter().map(|&i| v[i]).collect() };
        ErrorSet {
            cross_track_m: ErrorStats::of(&pick(&a.cross_track)),
            along_track_m: ErrorStats::of(&pick(&a.along_track)),
            heading_rad: ErrorStats::of(&pick(&a.heading_error)),
            position_m: ErrorStats::of(&pick(&a.position_error)),
        }
    }
}

/// `tracking` in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tracking {
    /// Statistics leave out samples with `t < settle_s`.
    pub settle_s: f64,
    /// Over every sample after `settle_s`.
    pub all: ErrorSet,
    /// Per lap of a closed path (`lap = ⌊s/L⌋`), else empty.
    pub laps: Vec<Group>,
    /// Per waypoint segment of a polyline, else empty.
    pub segments: Vec<Group>,
    /// A field job's passes, turns, pass-to-pass error and coverage (routes only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field_job: Option<field_job::FieldJob>,
    /// Band of the settling time (m).
    pub settle_band_m: f64,
    /// First time after which |cross-track| stays under the band; `null` if it never does.
    pub settling_time_s: Option<f64>,
}

/// Computes the tracking metrics of `a`. `lap_length` is the period of a closed path;
/// `segment_starts` the arc lengths of a polyline's waypoints.
pub fn tracking(
    a: &Aligned,
    settle_s: f64,
    band: f64,
    lap_length: Option<f64>,
    segment_starts: &[f64],
) -> Tracking {
    let after: Vec<usize> = (0..a.len()).filter(|&i| a.t[i] >= settle_s).collect();
    Tracking {
        settle_s,
        all: ErrorSet::of(a, &after),
        laps: lap_length
            .map(|l| groups::by_lap(a, &after, l))
            .unwrap_or_default(),
        segments: groups::by_segment(a, &after, segment_starts, lap_length),
        field_job: None,
        settle_band_m: band,
        settling_time_s: settling::settling_time(&a.t, &a.cross_track, band),
    }
}
