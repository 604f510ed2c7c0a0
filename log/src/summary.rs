//! The run summary (`summary.json`): how well the run tracked its path, computed from
//! per-period samples; in real time also how late the commands were; with the launcher, the
//! CPU each process used. One type, written by [`RunSummary::write`].

use std::collections::BTreeMap;
use std::path::Path;

use furrow_control::config::Config;
use furrow_control::msg::command_source;

use crate::error::Error;
use crate::stats::{abs_stats, nan_if_null, AbsStats, Percentiles};
use serde::{Deserialize, Serialize};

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
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct FinalError {
    #[serde(deserialize_with = "nan_if_null")]
    pub x_e: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub y_e: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub theta_e: f64,
}

/// Command statistics over the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct CommandStats {
    #[serde(deserialize_with = "nan_if_null")]
    pub max_abs_v: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub max_abs_omega: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub saturated_fraction: f64,
    /// Time the reference ran below its nominal speed because the wheel limits bind (s): path
    /// timing, the speed reduced; time timing, the nominal schedule missed. `None` (left out)
    /// where unknown: a summary rebuilt from samples alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_slowed_s: Option<f64>,
    /// Time the limits kept the law's ω and took the reduction from `v` (s): the along-track
    /// command (the schedule) given up to keep the path. `None` where unknown.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_given_up_s: Option<f64>,
}

/// The tracking part of `summary.json`: the true pose (in simulation) against the reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackingSummary {
    pub robot: String,
    pub controller: String,
    pub reference: String,
    pub timing: String,
    /// Which pose the errors are of: `truth` in simulation.
    pub error_source: String,
    #[serde(deserialize_with = "nan_if_null")]
    pub duration_s: f64,
    pub steps: u64,
    #[serde(deserialize_with = "nan_if_null")]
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
    /// How far the robot got along the path: the true pose's projection at the end minus at
    /// the start, counting laps (m). `None` where unknown.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_progress_m: Option<f64>,
    /// Parameter changes the controller applied (`/params`), in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub param_changes: Vec<ParamChanged>,
}

/// A parameter change as the summary tells it: "parameters changed at t = …".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamChanged {
    /// When it took effect: the period's time since the start (s).
    pub t_s: f64,
    pub name: String,
    pub value: f64,
    /// `scripted` (`[[params]]`) or `live` (the live view).
    pub source: String,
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

impl RunInfo {
    /// The descriptive fields of a run of `cfg`, its errors measured on `error_source`
    /// (`truth` or `estimate`).
    pub fn of(cfg: &Config, error_source: &str, duration_s: f64, settle_s: f64) -> Self {
        RunInfo {
            robot: cfg.robot.name.clone(),
            controller: cfg.controller.kind.name().to_string(),
            reference: cfg.reference.kind.name().to_string(),
            timing: cfg.reference.timing.name().to_string(),
            error_source: error_source.to_string(),
            duration_s,
            settle_s,
        }
    }
}

/// Builds the summary from the samples of every control period.
pub fn summarize(info: &RunInfo, samples: &[Sample]) -> TrackingSummary {
    let after: Vec<&Sample> = samples.iter().filter(|s| s.t >= info.settle_s).collect();
    let pos: Vec<f64> = after.iter().map(|s| s.x_e.hypot(s.y_e)).collect();
    let ct: Vec<f64> = after.iter().map(|s| s.cross_track).collect();
    let th: Vec<f64> = after.iter().map(|s| s.theta_e).collect();
    let last = samples.last().copied().unwrap_or_default();
    let n = samples.len().max(1) as f64;
    TrackingSummary {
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
            // Not in the samples: the recorder fills them in (SummaryRecorder::finish).
            reference_slowed_s: None,
            speed_given_up_s: None,
        },
        path_progress_m: None,
        param_changes: Vec::new(),
    }
}

/// How late the commands of a real-time run were, from hw-io's `/latency` records.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Pose valid → command taken by hw-io (µs), periods whose command was in time.
    pub latency_us: Percentiles,
    /// Pose valid → command published (µs).
    pub latency_us_pose_to_command: Percentiles,
    /// Command published → taken by hw-io (µs).
    pub latency_us_command_to_applied: Percentiles,
    /// Sensors read → command taken by hw-io (µs): the pipeline without the tick's lateness.
    /// NaN in summaries written before it was measured.
    #[serde(default = "Percentiles::none")]
    pub latency_us_sensed_to_applied: Percentiles,
    /// Periods whose command came after the next tick.
    pub deadline_misses: u64,
    /// Periods driven by teleop: no command of their own to time, in no percentile.
    #[serde(default)]
    pub teleop_periods: u64,
    /// `/latency` records received.
    pub latency_records: u64,
    /// Messages the logger missed (sequence gaps, or lost in the channels).
    pub messages_lost: u64,
}

/// The latency records of a run, folded as they arrive.
#[derive(Debug, Clone, Default)]
pub struct LatencyRecorder {
    pose_to_command_us: Vec<f64>,
    command_to_applied_us: Vec<f64>,
    pose_to_applied_us: Vec<f64>,
    sensed_to_applied_us: Vec<f64>,
    deadline_misses: u64,
    teleop_periods: u64,
    records: u64,
}

impl LatencyRecorder {
    /// Folds in one `/latency` record.
    pub fn record(&mut self, m: &furrow_control::msg::LatencyMsg) {
        self.records += 1;
        if m.source == command_source::TELEOP {
            // No command of its own to time.
            self.teleop_periods += 1;
        } else if m.deadline_miss {
            self.deadline_misses += 1;
        } else {
            self.pose_to_command_us
                .push(m.pose_to_command_ns as f64 * 1e-3);
            self.command_to_applied_us
                .push(m.command_to_applied_ns as f64 * 1e-3);
            self.pose_to_applied_us
                .push((m.pose_to_command_ns + m.command_to_applied_ns) as f64 * 1e-3);
            self.sensed_to_applied_us
                .push(m.sensed_to_applied_ns as f64 * 1e-3);
        }
    }

    /// Counts a record that arrived after the last period (not in the percentiles).
    pub fn record_late(&mut self) {
        self.records += 1;
    }

    /// The summary, with `messages_lost` as counted by the logger.
    pub fn finish(mut self, messages_lost: u64) -> LatencySummary {
        LatencySummary {
            latency_us: Percentiles::of(&mut self.pose_to_applied_us),
            latency_us_pose_to_command: Percentiles::of(&mut self.pose_to_command_us),
            latency_us_command_to_applied: Percentiles::of(&mut self.command_to_applied_us),
            latency_us_sensed_to_applied: Percentiles::of(&mut self.sensed_to_applied_us),
            deadline_misses: self.deadline_misses,
            teleop_periods: self.teleop_periods,
            latency_records: self.records,
            messages_lost,
        }
    }
}

/// CPU time of a real-time run, per process, measured by the launcher.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CpuSummary {
    /// User + system CPU seconds per process (all its instances), and the launcher's.
    pub cpu_s: BTreeMap<String, f64>,
    /// The launcher's run time (s).
    pub cpu_wall_s: f64,
}

/// `summary.json`.
///
/// ```
/// # use furrow_log::summary::*;
/// let info = RunInfo { robot: "r".into(), controller: "smc".into(), settle_s: 1.0, ..Default::default() };
/// let s = RunSummary::new(summarize(&info, &[]));
/// let text = s.to_json().unwrap();
/// assert!(text.starts_with("{\n  \"robot\": \"r\""));
/// assert!(!text.contains("latency_us"), "lockstep runs have no latency part");
/// assert_eq!(serde_json::from_str::<RunSummary>(&text).unwrap(), s);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    #[serde(flatten)]
    pub tracking: TrackingSummary,
    /// Real-time runs only.
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub latency: Option<LatencySummary>,
    /// Real-time runs of the launcher only.
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub cpu: Option<CpuSummary>,
    /// Runs of the launcher only: what the logger missed, by channel (sequence gaps, including
    /// what a full channel overwrote, and periods whose messages never came).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub messages_lost_by_channel: Option<BTreeMap<String, u64>>,
    /// Why the log ended before the last period (a stop request, hw-io gone); absent when the
    /// run was recorded to its end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ended_early: Option<String>,
}

impl CpuSummary {
    /// The key of the launcher's own CPU time in `cpu_s`, beside the processes' names.
    pub const LAUNCHER: &'static str = "launcher";
}

impl RunSummary {
    /// A summary of tracking alone (lockstep and `furrow sim`).
    pub fn new(tracking: TrackingSummary) -> Self {
        RunSummary {
            tracking,
            latency: None,
            cpu: None,
            messages_lost_by_channel: None,
            ended_early: None,
        }
    }

    /// The JSON text of `summary.json` (pretty, with a final newline).
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        Ok(serde_json::to_string_pretty(self)? + "\n")
    }

    /// The five lines `furrow sim` prints about a run written to `out`.
    pub fn describe(&self, out: &Path) -> String {
        let s = &self.tracking;
        format!(
            "{} on {} ({} timing): {:.1} s, {} steps\n  after {:.1} s: cross-track |e| p95 {:.4} m, max {:.4} m; position error max {:.4} m; heading p95 {:.4} rad\n  final x_e {:+.4} m, y_e {:+.4} m, theta_e {:+.4} rad; commands saturated {:.1} % of the time\n  at the wheel limits: reference slowed {:.1} s, speed given up for the path {:.1} s; {:.1} m along the path\n  wrote {}/run.mcap and {}/summary.json",
            s.controller,
            s.reference,
            s.timing,
            s.duration_s,
            s.steps,
            s.settle_s,
            s.cross_track_error_m.p95,
            s.cross_track_error_m.max,
            s.position_error_m.max,
            s.heading_error_rad.p95,
            s.final_error.x_e,
            s.final_error.y_e,
            s.final_error.theta_e,
            100.0 * s.command.saturated_fraction,
            s.command.reference_slowed_s.unwrap_or(f64::NAN),
            s.command.speed_given_up_s.unwrap_or(f64::NAN),
            s.path_progress_m.unwrap_or(f64::NAN),
            out.display(),
            out.display()
        )
    }

    /// One line about a run on `clock` written to `out` (`furrow run`, and each controller
    /// of a `--compare`).
    pub fn line(&self, clock: &str, out: &Path) -> String {
        let s = &self.tracking;
        format!(
            "{} on {} ({clock} clock): {} periods; cross-track p95 {:.4} m, max {:.4} m; slowed {:.1} s, speed given up {:.1} s; wrote {}/run.mcap and summary.json",
            s.controller,
            s.reference,
            s.steps,
            s.cross_track_error_m.p95,
            s.cross_track_error_m.max,
            s.command.reference_slowed_s.unwrap_or(f64::NAN),
            s.command.speed_given_up_s.unwrap_or(f64::NAN),
            out.display()
        ) + &changes(&s.param_changes)
    }

    /// Writes `summary.json` at `path`: the one place the file is written.
    pub fn write(&self, path: &Path) -> Result<(), Error> {
        let text = self.to_json().map_err(|source| Error::Json {
            path: path.to_path_buf(),
            source,
        })?;
        std::fs::write(path, text).map_err(Error::io("write", path))
    }

    /// Reads a `summary.json`.
    pub fn read(path: &Path) -> Result<Self, Error> {
        // A summary is a few kilobytes; a megabyte is no summary.
        let text = furrow_control::config::read_text_capped(path, 1 << 20, "a summary.json")
            .map_err(Error::io("read", path))?;
        serde_json::from_str(&text).map_err(|source| Error::Json {
            path: path.to_path_buf(),
            source,
        })
    }
}

impl ParamChanged {
    /// A change as the controller logged it (`/params`), its time from the run's origin.
    pub fn of(m: &furrow_control::msg::ParamMsg, origin_ns: u64) -> Self {
        use furrow_control::msg::param_source;
        ParamChanged {
            t_s: furrow_control::node::seconds(m.valid_ns, origin_ns),
            name: furrow_control::params::name(m.param)
                .unwrap_or("unknown")
                .to_string(),
            value: m.value,
            source: match m.source {
                param_source::LIVE => "live",
                _ => "scripted",
            }
            .to_string(),
        }
    }
}

/// `; parameters changed at t = 5.00 s (controller.k1 = 2, live), …` for the summary line;
/// empty when
/// nothing changed.
fn changes(c: &[ParamChanged]) -> String {
    let told: Vec<String> = c
        .iter()
        .map(|p| {
            format!(
                "t = {:.2} s ({} = {}, {})",
                p.t_s, p.name, p.value, p.source
            )
        })
        .collect();
    if told.is_empty() {
        String::new()
    } else {
        format!("; parameters changed at {}", told.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use furrow_control::msg::LatencyMsg;

    /// A real-time summary: the latency part from records whose figures are known, the CPU
    /// part; written and read back whole. A run without one record in time has NaN
    /// percentiles, which JSON writes as null and the reader takes back as NaN.
    #[test]
    fn realtime_parts_round_trip() {
        let mut l = LatencyRecorder::default();
        for (p2c, c2a, s2a) in [(100_000, 20_000, 70_000), (300_000, 40_000, 90_000)] {
            l.record(&LatencyMsg {
                pose_to_command_ns: p2c,
                command_to_applied_ns: c2a,
                sensed_to_applied_ns: s2a,
                ..Default::default()
            });
        }
        l.record(&LatencyMsg {
            deadline_miss: true,
            ..Default::default()
        });
        l.record_late();
        let lat = l.finish(7);
        // numpy.percentile([120, 340], 50) = 230 µs; max 340 µs.
        assert_eq!(lat.latency_us.p50, 230.0);
        assert_eq!(lat.latency_us.max, 340.0);
        assert_eq!(lat.latency_us_command_to_applied.p50, 30.0);
        assert_eq!(lat.latency_us_sensed_to_applied.p50, 80.0);
        assert_eq!(
            (lat.deadline_misses, lat.latency_records, lat.messages_lost),
            (1, 4, 7)
        );
        let info = RunInfo {
            robot: "r".into(),
            ..Default::default()
        };
        let mut s = RunSummary::new(summarize(&info, &[]));
        s.latency = Some(lat);
        s.cpu = Some(CpuSummary {
            cpu_s: BTreeMap::from([("hw-io".to_string(), 0.5)]),
            cpu_wall_s: 2.0,
        });
        let dir = std::env::temp_dir().join(format!("furrow-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("summary.json");
        s.write(&p).unwrap();
        let back = RunSummary::read(&p).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(back, s);

        let empty = LatencyRecorder::default().finish(0);
        let mut s = RunSummary::new(summarize(&info, &[]));
        s.latency = Some(empty);
        let text = s.to_json().unwrap();
        assert!(text.contains("\"p50\": null"), "{text}");
        let back: RunSummary = serde_json::from_str(&text).unwrap();
        assert!(back.latency.unwrap().latency_us.p50.is_nan());
    }
}
