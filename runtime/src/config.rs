//! The scenario configuration: one TOML file per scenario, validated with errors that name the
//! file, the field and the fix.
//!
//! Loading is two steps: [`load`] reads the file, applies `--set key=value` overrides to the
//! TOML tree and deserialises it (unknown fields are errors); [`Config::validate`] checks
//! every value. The resolved config ([`Config::to_toml`]) is stored in each log, so a run can be
//! reproduced from its log alone.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

use crate::controller::{AnyController, Kanayama, PurePursuit, Smc, Stanley, Switching, Xue2018};
pub use crate::hw_config::{
    GpsDeviceConfig, HwConfig, HwKind, MotorDeviceConfig, MotorProtocol, OriginMode,
};
use crate::kinematics::Limits;

/// A configuration error: the source (file or `--set`) and what to do about it.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub source: String,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.source, self.message)
    }
}

impl std::error::Error for ConfigError {}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub robot: RobotConfig,
    pub sim: SimConfig,
    pub controller: ControllerConfig,
    pub reference: ReferenceConfig,
    pub start: StartConfig,
    #[serde(default)]
    pub plant: PlantConfig,
    #[serde(default)]
    pub gps: GpsConfig,
    #[serde(default)]
    pub encoders: EncoderConfig,
    #[serde(default)]
    pub estimator: EstimatorConfig,
    #[serde(default)]
    pub metrics: MetricsConfig,
    #[serde(default)]
    pub log: LogConfig,
    #[serde(default)]
    pub runtime: RuntimeConfig,
    #[serde(default)]
    pub hw: HwConfig,
}

/// What the launcher does when a process dies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Stop the whole stack safely.
    #[default]
    Never,
    /// Start the process again (up to 3 times).
    OnFailure,
}

/// `[runtime.restart]`: a policy per process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RestartConfig {
    #[serde(default)]
    pub estimator: RestartPolicy,
    #[serde(default)]
    pub reference: RestartPolicy,
    #[serde(default)]
    pub controller: RestartPolicy,
}

/// `[runtime]`: the multi-process stack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RuntimeConfig {
    /// hw-io stops the wheels when no command arrived for this long (s).
    #[serde(default = "default_command_timeout")]
    pub command_timeout_s: f64,
    /// The controller commands a stop when the pose is older than this (s).
    #[serde(default = "default_pose_timeout")]
    pub pose_timeout_s: f64,
    /// The controller commands a stop when the pose has been dead-reckoned (no GPS fix
    /// accepted) for longer than this (s): odometry alone drifts on a wet field.
    #[serde(default = "default_max_dead_reckoning")]
    pub max_dead_reckoning_s: f64,
    /// Real-time clock: each process polls for its input from this long (µs) before it is
    /// due until this long after, and blocks otherwise (0: block only).
    #[serde(default)]
    pub spin_us: f64,
    /// Real-time clock: SCHED_FIFO priority (1..=99) of the control processes; absent = normal.
    pub sched_fifo_priority: Option<i32>,
    /// Real-time clock: lock the processes' memory (mlockall).
    #[serde(default)]
    pub mlockall: bool,
    #[serde(default)]
    pub restart: RestartConfig,
    /// Real-time clock: per-process overrides (`[runtime.rt.hw_io]`, …).
    #[serde(default)]
    pub rt: RtProcesses,
}

/// Real-time settings of one process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RtSettings {
    /// SCHED_FIFO priority (1..=99); absent = `runtime.sched_fifo_priority`.
    pub sched_fifo_priority: Option<i32>,
    /// mlockall; absent = `runtime.mlockall`.
    pub mlockall: Option<bool>,
    /// Pin the process to this CPU.
    pub cpu: Option<usize>,
}

/// `[runtime.rt.<process>]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RtProcesses {
    #[serde(default)]
    pub hw_io: RtSettings,
    #[serde(default)]
    pub estimator: RtSettings,
    #[serde(default)]
    pub reference: RtSettings,
    #[serde(default)]
    pub controller: RtSettings,
    #[serde(default)]
    pub logger: RtSettings,
}

impl RuntimeConfig {
    /// The effective real-time settings of `process` (`hw-io`, `estimator`, …): its own, else
    /// the runtime-wide priority and mlockall.
    pub fn rt_for(&self, process: &str) -> RtSettings {
        let own = match process {
            "hw-io" => &self.rt.hw_io,
            "estimator" => &self.rt.estimator,
            "reference" => &self.rt.reference,
            "controller" => &self.rt.controller,
            _ => &self.rt.logger,
        };
        RtSettings {
            sched_fifo_priority: own.sched_fifo_priority.or(self.sched_fifo_priority),
            mlockall: Some(own.mlockall.unwrap_or(self.mlockall)),
            cpu: own.cpu,
        }
    }
}

fn default_command_timeout() -> f64 {
    0.2
}
fn default_pose_timeout() -> f64 {
    0.3
}
fn default_max_dead_reckoning() -> f64 {
    1.0
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        RuntimeConfig {
            command_timeout_s: default_command_timeout(),
            pose_timeout_s: default_pose_timeout(),
            max_dead_reckoning_s: default_max_dead_reckoning(),
            spin_us: 0.0,
            sched_fifo_priority: None,
            mlockall: false,
            restart: RestartConfig::default(),
            rt: RtProcesses::default(),
        }
    }
}

/// `[robot]`: the machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot name; service names and log paths live under it.
    pub name: String,
    /// Track width `b` between the wheel contact points (m).
    pub track_width_m: f64,
    /// Wheel radius (m).
    pub wheel_radius_m: f64,
    /// Per-wheel surface speed limit (m/s); absent = unlimited.
    pub max_wheel_speed_mps: Option<f64>,
    /// Per-wheel acceleration limit (m/s²); absent = unlimited.
    pub max_wheel_accel_mps2: Option<f64>,
}

/// `[sim]`: clock and duration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    pub duration_s: f64,
    pub control_period_s: f64,
    #[serde(default)]
    pub seed: u64,
    /// Unix time (s) of simulated t = 0, so logs show a real date and stay byte-identical.
    #[serde(default = "default_epoch")]
    pub epoch_unix_s: u64,
}

/// Longest run `furrow sim` accepts, in control periods.
pub const MAX_STEPS: f64 = 2e7;

fn default_epoch() -> u64 {
    // 2026-05-01T00:00:00Z.
    1_777_593_600
}

/// Which control law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    Xue2018,
    Smc,
    Kanayama,
    PurePursuit,
    Stanley,
}

impl ControllerKind {
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Xue2018 => "xue2018",
            ControllerKind::Smc => "smc",
            ControllerKind::Kanayama => "kanayama",
            ControllerKind::PurePursuit => "pure_pursuit",
            ControllerKind::Stanley => "stanley",
        }
    }
}

/// `switching` of the sliding-mode laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SwitchingKind {
    /// The literal `sgn(s)`.
    Sign,
    /// Boundary layer `sat(s/φ)`.
    Sat,
}

/// `[controller]`: the law and its gains. Gains of other laws may stay in the table, so that
/// `--set controller.kind=smc` switches law without editing the file; `k1`, `k2`, `k3` mean the
/// same thing (switching, reaching and along-track gain) in `xue2018` and `smc`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    pub kind: ControllerKind,
    pub k1: Option<f64>,
    pub k2: Option<f64>,
    pub k3: Option<f64>,
    pub switching: Option<SwitchingKind>,
    /// Boundary-layer width φ (rad) for `switching = "sat"`.
    pub phi: Option<f64>,
    /// `smc`: lateral weight c of the surface θ_e + arctan(c·y_e) (1/m).
    pub c: Option<f64>,
    /// `kanayama`: Kx (1/s), Ky (1/m²), Kθ (1/m).
    pub kx: Option<f64>,
    pub ky: Option<f64>,
    pub ktheta: Option<f64>,
    /// `pure_pursuit`: minimum look-ahead (m) and look-ahead time (s).
    pub lookahead_min_m: Option<f64>,
    pub lookahead_time_s: Option<f64>,
    /// `stanley`: cross-track gain k, softening speed k_s (m/s), heading-to-yaw-rate gain (1/s).
    pub k: Option<f64>,
    pub k_soft: Option<f64>,
    pub k_yaw: Option<f64>,
}

/// Which path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceKind {
    Circle,
    Sine,
    Line,
    Polyline,
}

/// How the reference moves along the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimingKind {
    /// On the clock, as in the paper: s = s0 + v·t.
    Time,
    /// The robot's projection on the path, advanced at the nominal speed.
    Path,
}

/// Turning direction of a circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Ccw,
    Cw,
}

/// `[reference]`: the path and how it is followed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceConfig {
    pub kind: ReferenceKind,
    pub timing: TimingKind,
    /// Nominal speed `v_r` along the path (m/s).
    pub speed_mps: f64,
    /// Arc length where the reference starts (m).
    #[serde(default)]
    pub start_s_m: f64,
    /// circle: centre, radius, angle of the start point, direction.
    pub center_m: Option<[f64; 2]>,
    pub radius_m: Option<f64>,
    pub start_angle_deg: Option<f64>,
    pub direction: Option<Direction>,
    /// sine: y = A·sin(2π·x/λ) for x in [0, length], rotated by heading, moved to origin.
    pub amplitude_m: Option<f64>,
    pub wavelength_m: Option<f64>,
    pub length_m: Option<f64>,
    pub origin_m: Option<[f64; 2]>,
    pub heading_deg: Option<f64>,
    /// line: the A and B points of an A-B line.
    pub a_m: Option<[f64; 2]>,
    pub b_m: Option<[f64; 2]>,
    /// polyline: a CSV file of waypoints (x,y per line, relative to the config file), or the
    /// waypoints inline; the resolved config always holds them inline.
    pub file: Option<String>,
    pub waypoints: Option<Vec<[f64; 2]>>,
    pub closed: Option<bool>,
}

/// `[start]`: the robot's initial pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartConfig {
    pub x_m: f64,
    pub y_m: f64,
    pub theta_deg: f64,
}

impl StartConfig {
    /// The start pose (heading in radians).
    pub fn pose(&self) -> crate::geometry::Pose2 {
        crate::geometry::Pose2 {
            x: self.x_m,
            y: self.y_m,
            theta: self.theta_deg.to_radians(),
        }
    }
}

/// Ground condition preset of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Ground {
    /// No slip: the paper's simulations.
    #[default]
    Ideal,
    Dry,
    Wet,
}

/// `[plant]`: the simulated robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    #[serde(default)]
    pub ground: Ground,
    /// First-order motor time constant (s); 0 = instantaneous.
    #[serde(default)]
    pub motor_time_constant_s: f64,
    /// Integration sub-steps per control period.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Overrides of the ground preset.
    pub slip_ratio_left: Option<f64>,
    pub slip_ratio_right: Option<f64>,
    pub side_slip_gain_rad_per_mps2: Option<f64>,
}

fn default_substeps() -> u32 {
    4
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            ground: Ground::Ideal,
            motor_time_constant_s: 0.0,
            substeps: default_substeps(),
            slip_ratio_left: None,
            slip_ratio_right: None,
            side_slip_gain_rad_per_mps2: None,
        }
    }
}

impl PlantConfig {
    /// `(slip_left, slip_right, side_slip_gain)` after the ground preset and overrides.
    ///
    /// Presets: dry 1 % longitudinal slip and 0.01 rad of side slip per m/s² of lateral
    /// acceleration; wet 5 % and 0.05 rad/(m/s²) — the order of magnitude reported for
    /// agricultural vehicles on moist soil (Fang et al. 2006 cite side-slip angles of a few
    /// degrees in turns).
    pub fn slip(&self) -> (f64, f64, f64) {
        let (s, g) = match self.ground {
            Ground::Ideal => (0.0, 0.0),
            Ground::Dry => (0.01, 0.01),
            Ground::Wet => (0.05, 0.05),
        };
        (
            self.slip_ratio_left.unwrap_or(s),
            self.slip_ratio_right.unwrap_or(s),
            self.side_slip_gain_rad_per_mps2.unwrap_or(g),
        )
    }
}

/// `[gps]`: the RTK receiver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpsConfig {
    #[serde(default = "default_true")]
    pub enabled: bool,
    #[serde(default = "default_gps_rate")]
    pub rate_hz: f64,
    /// 1-σ noise per horizontal axis (m).
    #[serde(default = "default_gps_sigma")]
    pub noise_sigma_m: f64,
    #[serde(default)]
    pub latency_s: f64,
    #[serde(default)]
    pub dropout_rate_per_min: f64,
    #[serde(default)]
    pub dropout_duration_s: f64,
    /// WGS84 origin of the local east/north frame.
    #[serde(default = "default_lat")]
    pub origin_lat_deg: f64,
    #[serde(default = "default_lon")]
    pub origin_lon_deg: f64,
    #[serde(default)]
    pub origin_alt_m: f64,
}

fn default_true() -> bool {
    true
}
fn default_gps_rate() -> f64 {
    5.0
}
fn default_gps_sigma() -> f64 {
    0.02
}
fn default_lat() -> f64 {
    // Nanjing Agricultural University, where the paper's field test ran.
    32.0201
}
fn default_lon() -> f64 {
    118.8503
}

impl Default for GpsConfig {
    fn default() -> Self {
        GpsConfig {
            enabled: true,
            rate_hz: default_gps_rate(),
            noise_sigma_m: default_gps_sigma(),
            latency_s: 0.0,
            dropout_rate_per_min: 0.0,
            dropout_duration_s: 0.0,
            origin_lat_deg: default_lat(),
            origin_lon_deg: default_lon(),
            origin_alt_m: 0.0,
        }
    }
}

/// `[encoders]`: wheel encoders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct EncoderConfig {
    /// Sample rate (Hz); absent = the control rate.
    pub rate_hz: Option<f64>,
    /// Ticks per wheel revolution; absent = 4096.
    pub ticks_per_rev: Option<u32>,
}

/// Which pose the controller gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// The simulator's ground truth (the paper's simulations).
    #[default]
    Truth,
    /// Wheel odometry at the control rate, corrected by each GPS fix (`"gps"` is accepted too).
    #[serde(alias = "gps")]
    GpsOdometry,
    /// Extended Kalman filter: odometry prediction, gated GPS updates at the fix's epoch.
    Ekf,
}

/// `[estimator]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    #[serde(default)]
    pub kind: EstimatorKind,
    /// Fraction of the GPS position innovation applied per fix, in (0, 1].
    #[serde(default = "default_pos_gain")]
    pub position_gain: f64,
    /// Fraction of the GPS course innovation applied per fix when moving, in [0, 1].
    #[serde(default = "default_heading_gain")]
    pub heading_gain: f64,
    /// Fixes of lower quality are ignored: `"gps"` (any fix), `"dgps"`, `"rtk_float"`, or
    /// `"rtk_fixed"` (centimetre fixes only).
    #[serde(default)]
    pub min_fix_quality: MinFixQuality,
    /// 1-σ of a dual-antenna receiver's true heading (rad) for the EKF: 0.01 rad ≈ 0.6°, a
    /// 1 m baseline in RTK.
    #[serde(default = "default_heading_sigma")]
    pub heading_sigma_rad: f64,
}

fn default_heading_sigma() -> f64 {
    0.01
}

/// The lowest GPS fix quality the estimator uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MinFixQuality {
    #[default]
    Gps,
    Dgps,
    RtkFloat,
    RtkFixed,
}

impl MinFixQuality {
    /// Whether a fix of NMEA GGA quality `q` ([`crate::msg::fix_quality`]) is good enough.
    /// Ranks: none < GPS < DGPS < RTK float < RTK fixed; other codes (PPS, dead reckoning,
    /// manual, simulation) are never used.
    pub fn accepts(self, q: u32) -> bool {
        use crate::msg::fix_quality as f;
        let rank = |q: u32| match q {
            f::GPS => 1,
            f::DGPS => 2,
            f::RTK_FLOAT => 3,
            f::RTK_FIXED => 4,
            _ => 0,
        };
        let min = match self {
            MinFixQuality::Gps => 1,
            MinFixQuality::Dgps => 2,
            MinFixQuality::RtkFloat => 3,
            MinFixQuality::RtkFixed => 4,
        };
        rank(q) >= min
    }
}

fn default_pos_gain() -> f64 {
    0.5
}
fn default_heading_gain() -> f64 {
    0.2
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            kind: EstimatorKind::Truth,
            position_gain: default_pos_gain(),
            heading_gain: default_heading_gain(),
            min_fix_quality: MinFixQuality::Gps,
            heading_sigma_rad: default_heading_sigma(),
        }
    }
}

/// `[metrics]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MetricsConfig {
    /// Samples before this time (s) are the transient and left out of the statistics.
    #[serde(default)]
    pub settle_s: f64,
}

/// `[log]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogConfig {
    /// Also write the Foxglove views (`/foxglove/...`).
    #[serde(default = "default_true")]
    pub views: bool,
    /// zstd-compress MCAP chunks.
    #[serde(default = "default_true")]
    pub compress: bool,
}

impl Default for LogConfig {
    fn default() -> Self {
        LogConfig {
            views: true,
            compress: true,
        }
    }
}

/// Reads `path`, applies `overrides` (`key.path=value`, the value parsed as TOML, else taken
/// as a string), deserialises and validates. Polyline waypoint files are read relative to the
/// config file and inlined.
pub fn load(path: &Path, overrides: &[String]) -> Result<Config, ConfigError> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
        source: source.clone(),
        message: format!("cannot read the config file: {e} (check the path)"),
    })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    from_str(&text, &source, &base, overrides)
}

/// As [`load`], from text; `source` names it in errors, `base_dir` resolves relative files.
pub fn from_str(
    text: &str,
    source: &str,
    base_dir: &Path,
    overrides: &[String],
) -> Result<Config, ConfigError> {
    let err = |message: String| ConfigError {
        source: source.to_string(),
        message,
    };
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| err(e.to_string()))?;
    for o in overrides {
        apply_override(&mut table, o).map_err(|message| ConfigError {
            source: format!("--set {o}"),
            message,
        })?;
    }
    let mut cfg: Config = match Config::deserialize(table) {
        Ok(c) => c,
        // The tree has lost the file's line numbers: if the file alone is at fault, report the
        // error from parsing the text, which points at the line; else an override is.
        Err(e) => {
            return Err(match toml::from_str::<Config>(text) {
                Err(file_err) => err(file_err.to_string().trim_end().to_string()),
                Ok(_) => ConfigError {
                    source: format!("{source} with --set {}", overrides.join(" --set ")),
                    message: e.to_string().trim_end().to_string(),
                },
            })
        }
    };
    cfg.resolve_files(base_dir).map_err(err)?;
    cfg.validate().map_err(err)?;
    Ok(cfg)
}

/// Sets `a.b.c = value` in the tree; only existing sections can be entered.
fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), String> {
    let (key, raw) = spec
        .split_once('=')
        .ok_or_else(|| "expected key=value, e.g. --set controller.k1=20".to_string())?;
    let key = key.trim();
    let raw = raw.trim();
    let value: toml::Value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!(
            "'{key}' is not a dotted field name like controller.k1"
        ));
    }
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("'{p}' in '{key}' is a value, not a section"))?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

fn check(ok: bool, field: &str, rule: &str, got: f64) -> Result<(), String> {
    if ok {
        Ok(())
    } else {
        Err(format!("{field} must be {rule}, got {got}"))
    }
}

fn positive(field: &str, v: f64) -> Result<f64, String> {
    check(v.is_finite() && v > 0.0, field, "> 0", v).map(|_| v)
}

fn non_negative(field: &str, v: f64) -> Result<f64, String> {
    check(v.is_finite() && v >= 0.0, field, ">= 0", v).map(|_| v)
}

fn finite(field: &str, v: f64) -> Result<f64, String> {
    check(v.is_finite(), field, "a finite number", v).map(|_| v)
}

impl Config {
    /// Reads a polyline's waypoint file (relative to `base_dir`) into `waypoints`.
    fn resolve_files(&mut self, base_dir: &Path) -> Result<(), String> {
        let r = &mut self.reference;
        if r.kind != ReferenceKind::Polyline {
            return Ok(());
        }
        match (&r.file, &r.waypoints) {
            (Some(_), Some(_)) => Err(
                "reference.file and reference.waypoints are both given; keep one".to_string(),
            ),
            (None, None) => Err(
                "reference.kind = \"polyline\" needs reference.file (a CSV of x,y) or reference.waypoints"
                    .to_string(),
            ),
            (None, Some(_)) => Ok(()),
            (Some(f), None) => {
                let p: PathBuf = base_dir.join(f);
                let text = std::fs::read_to_string(&p).map_err(|e| {
                    format!("reference.file: cannot read {}: {e} (paths are relative to the config file)", p.display())
                })?;
                let pts = crate::reference::parse_waypoints_csv(&text, &p.display().to_string())?;
                r.waypoints = Some(pts.into_iter().map(|(x, y)| [x, y]).collect());
                r.file = None;
                Ok(())
            }
        }
    }

    /// Checks every value; the message names the field, the rule and the value.
    pub fn validate(&self) -> Result<(), String> {
        let r = &self.robot;
        if r.name.is_empty()
            || !r
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(format!(
                "robot.name must be non-empty letters, digits, '_' or '-' (it names services), got '{}'",
                r.name
            ));
        }
        check(
            r.track_width_m.is_finite() && r.track_width_m >= 0.001,
            "robot.track_width_m",
            ">= 0.001",
            r.track_width_m,
        )?;
        check(
            r.wheel_radius_m.is_finite() && r.wheel_radius_m >= 0.001,
            "robot.wheel_radius_m",
            ">= 0.001",
            r.wheel_radius_m,
        )?;
        if let Some(v) = r.max_wheel_speed_mps {
            check(
                v > 0.0 && v <= 1000.0,
                "robot.max_wheel_speed_mps",
                "in (0, 1000] (leave it out for no limit)",
                v,
            )?;
        }
        if let Some(v) = r.max_wheel_accel_mps2 {
            positive("robot.max_wheel_accel_mps2", v)?;
        }
        let s = &self.sim;
        positive("sim.duration_s", s.duration_s)?;
        positive("sim.control_period_s", s.control_period_s)?;
        // Every step keeps a 64-byte sample for the summary's percentiles: 2e7 steps is 1.3 GB
        // (5.5 h at 1 kHz, 55 h at 100 Hz).
        check(
            s.duration_s / s.control_period_s <= MAX_STEPS,
            "sim.duration_s / sim.control_period_s",
            "at most 2e7 steps (split the run or lengthen the period)",
            s.duration_s / s.control_period_s,
        )?;
        check(
            (s.epoch_unix_s as f64 + s.duration_s) < u32::MAX as f64,
            "sim.epoch_unix_s + sim.duration_s",
            "before 2106 (log times are 32-bit seconds in Foxglove's schemas)",
            s.epoch_unix_s as f64 + s.duration_s,
        )?;
        self.build_controller()?;
        self.validate_reference()?;
        finite("start.x_m", self.start.x_m)?;
        finite("start.y_m", self.start.y_m)?;
        finite("start.theta_deg", self.start.theta_deg)?;
        let p = &self.plant;
        non_negative("plant.motor_time_constant_s", p.motor_time_constant_s)?;
        check(
            p.substeps >= 1 && p.substeps <= 1000,
            "plant.substeps",
            "in 1..=1000",
            p.substeps as f64,
        )?;
        let (sl, sr, g) = p.slip();
        check(
            (0.0..1.0).contains(&sl),
            "plant.slip_ratio_left",
            "in [0, 1)",
            sl,
        )?;
        check(
            (0.0..1.0).contains(&sr),
            "plant.slip_ratio_right",
            "in [0, 1)",
            sr,
        )?;
        non_negative("plant.side_slip_gain_rad_per_mps2", g)?;
        let gp = &self.gps;
        positive("gps.rate_hz", gp.rate_hz)?;
        non_negative("gps.noise_sigma_m", gp.noise_sigma_m)?;
        non_negative("gps.latency_s", gp.latency_s)?;
        non_negative("gps.dropout_rate_per_min", gp.dropout_rate_per_min)?;
        non_negative("gps.dropout_duration_s", gp.dropout_duration_s)?;
        check(
            gp.origin_lat_deg.abs() <= 89.0,
            "gps.origin_lat_deg",
            "within ±89°",
            gp.origin_lat_deg,
        )?;
        check(
            gp.origin_lon_deg.abs() <= 180.0,
            "gps.origin_lon_deg",
            "within ±180°",
            gp.origin_lon_deg,
        )?;
        finite("gps.origin_alt_m", gp.origin_alt_m)?;
        if let Some(v) = self.encoders.rate_hz {
            positive("encoders.rate_hz", v)?;
        }
        if let Some(t) = self.encoders.ticks_per_rev {
            check(t > 0, "encoders.ticks_per_rev", "> 0", t as f64)?;
        }
        let e = &self.estimator;
        check(
            e.position_gain > 0.0 && e.position_gain <= 1.0,
            "estimator.position_gain",
            "in (0, 1]",
            e.position_gain,
        )?;
        check(
            (0.0..=1.0).contains(&e.heading_gain),
            "estimator.heading_gain",
            "in [0, 1]",
            e.heading_gain,
        )?;
        check(
            e.heading_sigma_rad > 0.0 && e.heading_sigma_rad < 1.0,
            "estimator.heading_sigma_rad",
            "in (0, 1) rad",
            e.heading_sigma_rad,
        )?;
        if e.kind != EstimatorKind::Truth && !gp.enabled {
            return Err(
                "estimator.kind = \"gps_odometry\" or \"ekf\" needs gps.enabled = true".into(),
            );
        }
        non_negative("metrics.settle_s", self.metrics.settle_s)?;
        let rt = &self.runtime;
        positive("runtime.command_timeout_s", rt.command_timeout_s)?;
        positive("runtime.pose_timeout_s", rt.pose_timeout_s)?;
        check(
            rt.max_dead_reckoning_s > 0.0,
            "runtime.max_dead_reckoning_s",
            "> 0 (inf: never stop for lack of GPS)",
            rt.max_dead_reckoning_s,
        )?;
        check(
            rt.spin_us >= 0.0 && rt.spin_us * 4e-6 <= self.sim.control_period_s,
            "runtime.spin_us",
            "in [0, control period / 4] (0: block only)",
            rt.spin_us,
        )?;
        self.hw.validate(self.sim.control_period_s)?;
        if self.hw.kind == HwKind::Serial && e.kind == EstimatorKind::Truth {
            return Err(
                "estimator.kind = \"truth\" needs the simulated hardware: with hw.kind = \"serial\" \
                 there is no ground truth; use \"gps_odometry\" or \"ekf\""
                    .into(),
            );
        }
        for (name, r) in [
            ("hw_io", &rt.rt.hw_io),
            ("estimator", &rt.rt.estimator),
            ("reference", &rt.rt.reference),
            ("controller", &rt.rt.controller),
            ("logger", &rt.rt.logger),
        ] {
            if let Some(p) = r.sched_fifo_priority {
                check(
                    (1..=99).contains(&p),
                    &format!("runtime.rt.{name}.sched_fifo_priority"),
                    "in 1..=99",
                    p as f64,
                )?;
            }
            if let Some(c) = r.cpu {
                check(
                    c < 1024,
                    &format!("runtime.rt.{name}.cpu"),
                    "a CPU index below 1024",
                    c as f64,
                )?;
            }
        }
        if let Some(p) = rt.sched_fifo_priority {
            check(
                (1..=99).contains(&p),
                "runtime.sched_fifo_priority",
                "in 1..=99",
                p as f64,
            )?;
        }
        Ok(())
    }

    fn validate_reference(&self) -> Result<(), String> {
        let r = &self.reference;
        positive("reference.speed_mps", r.speed_mps)?;
        finite("reference.start_s_m", r.start_s_m)?;
        crate::reference::build_path(r).map(|_| ())
    }

    /// The configured control law.
    pub fn build_controller(&self) -> Result<AnyController, String> {
        let c = &self.controller;
        let gain = |v: Option<f64>, field: &str, default: f64| {
            positive(&format!("controller.{field}"), v.unwrap_or(default))
        };
        let switching = |default: SwitchingKind, phi_default: f64| -> Result<Switching, String> {
            Ok(match c.switching.unwrap_or(default) {
                SwitchingKind::Sign => Switching::Sign,
                SwitchingKind::Sat => Switching::Saturation {
                    phi: gain(c.phi, "phi", phi_default)?,
                },
            })
        };
        Ok(match c.kind {
            ControllerKind::Xue2018 => AnyController::Xue2018(Xue2018 {
                k1: gain(c.k1, "k1", 50.0)?,
                k2: gain(c.k2, "k2", 1.0)?,
                k3: gain(c.k3, "k3", 50.0)?,
                switching: switching(SwitchingKind::Sign, 0.05)?,
            }),
            ControllerKind::Smc => AnyController::Smc(Smc {
                k1: gain(c.k1, "k1", 0.5)?,
                k2: gain(c.k2, "k2", 2.0)?,
                k3: gain(c.k3, "k3", 2.0)?,
                c: gain(c.c, "c", 2.0)?,
                switching: switching(SwitchingKind::Sat, 0.1)?,
            }),
            ControllerKind::Kanayama => AnyController::Kanayama(Kanayama {
                kx: gain(c.kx, "kx", 1.0)?,
                ky: gain(c.ky, "ky", 4.0)?,
                ktheta: gain(c.ktheta, "ktheta", 4.0)?,
            }),
            ControllerKind::PurePursuit => AnyController::PurePursuit(PurePursuit {
                lookahead_min_m: gain(c.lookahead_min_m, "lookahead_min_m", 0.5)?,
                lookahead_time_s: gain(c.lookahead_time_s, "lookahead_time_s", 1.0)?,
            }),
            ControllerKind::Stanley => AnyController::Stanley(Stanley {
                k: gain(c.k, "k", 1.0)?,
                k_soft: gain(c.k_soft, "k_soft", 0.5)?,
                k_yaw: gain(c.k_yaw, "k_yaw", 2.0)?,
            }),
        })
    }

    /// Actuator limits of the robot.
    pub fn limits(&self) -> Limits {
        Limits {
            track_width: self.robot.track_width_m,
            max_wheel_speed: self.robot.max_wheel_speed_mps,
            max_wheel_accel: self.robot.max_wheel_accel_mps2,
        }
    }

    /// Number of control periods in the run.
    pub fn steps(&self) -> u64 {
        (self.sim.duration_s / self.sim.control_period_s).round() as u64
    }

    /// The resolved config as TOML (waypoints inline), for the log's metadata.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# config could not be serialised: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
[robot]
name = "r1"
track_width_m = 0.6
wheel_radius_m = 0.15
[sim]
duration_s = 10
control_period_s = 0.01
[controller]
kind = "xue2018"
k1 = 50
[reference]
kind = "circle"
timing = "time"
speed_mps = 1.0
radius_m = 7
[start]
x_m = 7.0
y_m = 0
theta_deg = 90
"#;

    fn parse(overrides: &[&str]) -> Result<Config, ConfigError> {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        from_str(MINIMAL, "test.toml", Path::new("."), &o)
    }

    #[test]
    fn integers_are_accepted_for_reals_and_defaults_fill_in() {
        let c = parse(&[]).unwrap();
        assert_eq!(c.controller.k1, Some(50.0));
        assert_eq!(c.sim.duration_s, 10.0);
        assert_eq!(c.steps(), 1000);
        assert_eq!(c.gps.rate_hz, 5.0);
    }

    #[test]
    fn overrides_change_fields_and_switch_controller() {
        let c = parse(&["controller.k1=20", "controller.kind=smc"]).unwrap();
        assert_eq!(c.controller.k1, Some(20.0));
        assert!(
            matches!(c.build_controller().unwrap(), AnyController::Smc(Smc { k1, .. }) if k1 == 20.0)
        );
    }

    #[test]
    fn errors_name_source_field_and_value() {
        let e = parse(&["controller.k1=-3"]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "test.toml: controller.k1 must be > 0, got -3"
        );
        let e = parse(&["controller.kind=lqr"]).unwrap_err();
        assert!(e.to_string().contains("unknown variant `lqr`"), "{e}");
        assert!(e.to_string().contains("xue2018"), "lists the choices: {e}");
        let e = parse(&["controller.gain=1"]).unwrap_err();
        assert!(e.to_string().contains("unknown field `gain`"), "{e}");
        let e = parse(&["robot.track_width_m=0"]).unwrap_err();
        assert!(
            e.to_string()
                .contains("robot.track_width_m must be >= 0.001, got 0"),
            "{e}"
        );
        let e = parse(&["sim.control_period_s=1e-9"]).unwrap_err();
        assert!(e.to_string().contains("at most 2e7 steps"), "{e}");
        let e = parse(&["nonsense"]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--set nonsense: expected key=value"),
            "{e}"
        );
        let e = load(Path::new("/nonexistent/x.toml"), &[]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/x.toml: cannot read"),
            "{e}"
        );
    }

    #[test]
    fn resolved_config_round_trips() {
        let c = parse(&[]).unwrap();
        let again = from_str(&c.to_toml(), "resolved", Path::new("."), &[]).unwrap();
        assert_eq!(c, again);
    }
}
