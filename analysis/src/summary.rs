//! The run summary (`summary.json`), computed from per-step samples.

use crate::stats::{abs_stats, AbsStats};
use serde::Serialize;

/// One control period's true tracking situation and command.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sample {
    /// Time since start (s).
    pub t: f64,
    /// Eq. (5) of the true pose against the reference robot.
    pub x_e: f64,
    pub y_e: f64,
    pub theta_e: f64,
    /// Signed distance of the true pose from the path (m).
    pub cross_track: f64,
    /// Applied command.
    pub v: f64,
    pub omega: f64,
    pub saturated: bool,
}

/// The final tracking error, eq. (5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct FinalError {
    pub x_e: f64,
    pub y_e: f64,
    pub theta_e: f64,
}

/// Command statistics over the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct CommandStats {
    pub max_abs_v: f64,
    pub max_abs_omega: f64,
    pub saturated_fraction: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub robot: String,
    pub controller: String,
    pub reference: String,
    pub timing: String,
    /// Which pose the errors are of: `truth` in simulation.
    pub error_source: String,
    pub duration_s: f64,
    pub steps: u64,
    pub settle_s: f64,
    /// Number of samples after `settle_s`, which the statistics below are over.
    pub samples_after_settle: u64,
    pub position_error_m: AbsStats,
    pub cross_track_error_m: AbsStats,
    pub heading_error_rad: AbsStats,
    #[serde(rename = "final")]
    pub final_error: FinalError,
    /// Over all steps, the transient included.
    pub command: CommandStats,
}

/// Descriptive fields of a run, copied into the summary.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    pub robot: String,
    pub controller: String,
    pub reference: String,
    pub timing: String,
    pub error_source: String,
    pub duration_s: f64,
    pub settle_s: f64,
}

/// Builds the summary from the samples of every control period.
pub fn summarize(info: &RunInfo, samples: &[Sample]) -> Summary {
    let after: Vec<&Sample> = samples.iter().filter(|s| s.t >= info.settle_s).collect();
    let pos: Vec<f64> = after.iter().map(|s| s.x_e.hypot(s.y_e)).collect();
    let ct: Vec<f64> = after.iter().map(|s| s.cross_track).collect();
    let th: Vec<f64> = after.iter().map(|s| s.theta_e).collect();
    let last = samples.last().copied().unwrap_or_default();
    let n = samples.len().max(1) as f64;
    Summary {
        robot: info.robot.clone(),
        controller: info.controller.clone(),
        reference: info.reference.clone(),
        timing: info.timing.clone(),
        error_source: info.error_source.clone(),
        duration_s: info.duration_s,
        steps: samples.len() as u64,
        settle_s: info.settle_s,
        samples_after_settle: after.len() as u64,
        position_error_m: abs_stats(&pos),
        cross_track_error_m: abs_stats(&ct),
        heading_error_rad: abs_stats(&th),
        final_error: FinalError {
            x_e: last.x_e,
            y_e: last.y_e,
            theta_e: last.theta_e,
        },
        command: CommandStats {
            max_abs_v: samples.iter().map(|s| s.v.abs()).fold(0.0, f64::max),
            max_abs_omega: samples.iter().map(|s| s.omega.abs()).fold(0.0, f64::max),
            saturated_fraction: samples.iter().filter(|s| s.saturated).count() as f64 / n,
        },
    }
}
