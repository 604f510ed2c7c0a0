//! The scenario configuration: one TOML file per scenario, plain data that validates itself,
//! with errors that name the file, the field and the fix.
//!
//! Loading is two steps: [`load`] reads the file, applies `--set key=value` overrides to the
//! TOML tree and deserialises it (unknown fields are errors); [`Config::validate`] then has
//! each section check its own values. Nothing here builds a path or a law: the factories live
//! beside what they build, and [`crate::scenario::Scenario`] builds them once from a validated
//! config. The resolved config ([`Config::to_toml`]) is stored in each log, so a run can be
//! reproduced from its log alone.

mod controller;
mod estimator;
mod events;
mod field;
mod gps;
mod gyro;
mod hw;
mod live;
mod log;
mod plant;
mod reference;
mod robot;
mod ros2;
mod runtime;
mod sim;

#[cfg(test)]
mod fuzz;

use serde::{Deserialize, Serialize};
use std::path::Path;

pub use controller::{ControllerConfig, ControllerKind, SwitchingKind};
pub use estimator::{EstimatorConfig, EstimatorKind, MinFixQuality};
pub use events::{EventConfig, GnssQuality, Trigger, MAX_EVENTS};
pub use field::{
    FieldConfig, FieldDirection, PassOrder, Side, TurnKind, MAX_COORD_M, MAX_LENGTH_M, MAX_PASSES,
};
pub use gps::GpsConfig;
pub use gyro::GyroConfig;
pub use hw::{GpsDeviceConfig, HwConfig, HwKind, MotorDeviceConfig, MotorProtocol, OriginMode};
pub use live::LiveConfig;
pub use log::LogConfig;
pub use plant::{EncoderConfig, Ground, PlantConfig, MULTIPLIER_RANGE};
pub use reference::{Direction, ReferenceConfig, ReferenceKind, TimingKind};
pub use robot::RobotConfig;
pub use ros2::{CommandSource, Ros2Config, MAX_DOMAIN_ID};
pub use runtime::{
    RestartConfig, RestartPolicy, RtProcesses, RtSettings, RuntimeConfig, Transport,
};
pub use sim::{MetricsConfig, SimConfig, StartConfig, MAX_STEPS};

use crate::error::Error;

/// Most GPS fixes in flight (`latency_s × rate_hz`): the simulated receiver's delay line.
pub const MAX_FIXES_IN_FLIGHT: f64 = 1024.0;

/// The serde default of the flags that are on unless turned off.
fn yes() -> bool {
    true
}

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
    /// Scripted field conditions of the simulator (`[[events]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<EventConfig>,
    /// The field job of `reference.kind = "route"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<FieldConfig>,
    /// The simulated gyro; left out of the resolved config while all defaults.
    #[serde(default, skip_serializing_if = "GyroConfig::is_default")]
    pub gyro: GyroConfig,
    /// Parameter changes scripted in time (`[[params]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<crate::params::ParamChange>,
    /// The live view; left out of the resolved config while all defaults.
    #[serde(default, skip_serializing_if = "LiveConfig::is_default")]
    pub live: LiveConfig,
    /// The ROS 2 bridge; left out of the resolved config while all defaults.
    #[serde(default, skip_serializing_if = "Ros2Config::is_default")]
    pub ros2: Ros2Config,
}

/// Reads `path`, applies `overrides` (`key.path=value`, the value parsed as TOML, else taken
/// as a string), deserialises and has every section validate itself. Polyline waypoint files
/// are read relative to the config file and inlined. The path and the law are checked when
/// they are built: use [`crate::Scenario::load`] for a scenario ready to run.
///
/// ```
/// let e = furrow_control::config::from_str("[robot]", "x.toml", std::path::Path::new("."), &[])
///     .unwrap_err();
/// assert!(e.to_string().starts_with("x.toml: TOML parse error at line 1"), "{e}");
/// assert!(e.to_string().contains("missing field `name`"), "{e}");
/// ```
pub fn load(path: &Path, overrides: &[String]) -> Result<Config, Error> {
    let origin = path.display().to_string();
    let text = read_capped(path).map_err(|e| Error::Read(e.to_string()).within(origin.clone()))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    from_str(&text, &origin, &base, overrides)
}

/// Largest config or waypoint file read: a million inlined waypoints are about 40 MB; a path
/// naming a device or a huge file must not exhaust memory.
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// `path` as text, refused beyond [`MAX_FILE_BYTES`] before more is read.
fn read_capped(path: &Path) -> std::io::Result<String> {
    read_text_capped(path, MAX_FILE_BYTES, "a config or waypoint file")
}

/// `path` as text, refused beyond `max_bytes` before more is read (a path naming a device or
/// a huge file must not exhaust memory); `what` names the kind of file in the error.
pub fn read_text_capped(path: &Path, max_bytes: u64, what: &str) -> std::io::Result<String> {
    use std::io::Read;
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(max_bytes + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > max_bytes {
        return Err(std::io::Error::other(format!(
            "longer than {max_bytes} bytes, too large for {what}"
        )));
    }
    Ok(text)
}

/// As [`load`], from text; `origin` names it in errors, `base_dir` resolves relative files.
pub fn from_str(
    text: &str,
    origin: &str,
    base_dir: &Path,
    overrides: &[String],
) -> Result<Config, Error> {
    let err = |e: Error| e.within(origin);
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| err(Error::Syntax(e.to_string())))?;
    for o in overrides {
        apply_override(&mut table, o).map_err(|e| e.within(format!("--set {o}")))?;
        // A new boundary file replaces the rings a logged config carries inline.
        if o.split('=').next().map(str::trim) == Some("field.boundary") {
            if let Some(toml::Value::Table(f)) = table.get_mut("field") {
                f.remove("boundary_m");
            }
        }
    }
    let mut cfg: Config = match Config::deserialize(table) {
        Ok(c) => c,
        // The tree has lost the file's line numbers: if the file alone is at fault, report the
        // error from parsing the text, which points at the line; else an override is.
        Err(e) => {
            return Err(match toml::from_str::<Config>(text) {
                Err(file_err) => err(Error::Syntax(file_err.to_string().trim_end().to_string())),
                Ok(_) => Error::Syntax(e.to_string().trim_end().to_string())
                    .within(format!("{origin} with --set {}", overrides.join(" --set "))),
            })
        }
    };
    cfg.reference.resolve_files(base_dir).map_err(err)?;
    if let Some(f) = cfg.field.as_mut() {
        let frame = crate::geodesy::LocalFrame::new(
            cfg.gps.origin_lat_deg,
            cfg.gps.origin_lon_deg,
            cfg.gps.origin_alt_m,
        );
        f.resolve_files(base_dir, &frame).map_err(err)?;
    }
    cfg.validate().map_err(err)?;
    Ok(cfg)
}

/// Sets `a.b.c = value` in the tree; only existing sections can be entered.
fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), Error> {
    let (key, raw) = spec
        .split_once('=')
        .ok_or_else(|| Error::Override("expected key=value, e.g. --set controller.k1=20".into()))?;
    let key = key.trim();
    let raw = raw.trim();
    let value: toml::Value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(Error::Override(format!(
            "'{key}' is not a dotted field name like controller.k1"
        )));
    }
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| {
                Error::Override(format!("'{p}' in '{key}' is a value, not a section"))
            })?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

impl Config {
    /// Has every section check its values, then the rules that join sections; the message
    /// names the field, the rule and the value.
    pub fn validate(&self) -> Result<(), Error> {
        self.robot.validate()?;
        self.sim.validate()?;
        self.controller.validate()?;
        self.reference.validate()?;
        self.start.validate()?;
        self.plant.validate()?;
        self.gps.validate()?;
        self.encoders.validate()?;
        self.estimator.validate()?;
        if self.estimator.kind != EstimatorKind::Truth && !self.gps.enabled {
            return Err(Error::invalid(
                "estimator.kind = \"gps_odometry\" or \"ekf\" needs gps.enabled = true",
            ));
        }
        self.metrics.validate()?;
        if self.metrics.settle_s >= self.sim.duration_s {
            return Err(Error::invalid(format!(
                "metrics.settle_s must be below sim.duration_s ({} s), got {}: nothing after the \
                 settle time would be measured and the summary would read as a perfect run \
                 (a shorter run needs --set metrics.settle_s=…)",
                self.sim.duration_s, self.metrics.settle_s
            )));
        }
        self.runtime.validate(self.sim.control_period_s)?;
        if self.gps.enabled && self.runtime.max_dead_reckoning_s <= 1.0 / self.gps.rate_hz {
            return Err(Error::invalid(format!(
                "runtime.max_dead_reckoning_s must exceed the GPS period 1/gps.rate_hz ({} s), \
                 got {}: the robot would stop between every two fixes",
                1.0 / self.gps.rate_hz,
                self.runtime.max_dead_reckoning_s
            )));
        }
        self.hw.validate(self.sim.control_period_s)?;
        if self.hw.kind == HwKind::Serial && self.estimator.kind == EstimatorKind::Truth {
            return Err(Error::invalid(
                "estimator.kind = \"truth\" needs the simulated hardware: with hw.kind = \"serial\" \
                 there is no ground truth; use \"gps_odometry\" or \"ekf\"",
            ));
        }
        self.gyro.validate()?;
        self.live.validate()?;
        self.ros2.validate()?;
        match (&self.field, self.reference.kind) {
            (Some(f), ReferenceKind::Route)
                if f.pivots() && self.reference.timing == TimingKind::Time =>
            {
                return Err(Error::invalid(
                    "field.turn = \"pivot\" and field.headland_passes (whose corners are \
                     pivots) need reference.timing = \"path\": a pivot waits for the robot to \
                     arrive and to turn, which a reference on the clock does not",
                ))
            }
            (Some(f), _) => f.validate()?,
            (None, ReferenceKind::Route) => {
                return Err(Error::invalid(
                    "reference.kind = \"route\" needs a [field] section (field.a_m, field.b_m and \
                     field.passes, or field.boundary; field.implement_width_m, field.headland_m)",
                ))
            }
            (None, _) => {}
        }
        let (sl, sr, _) = self.plant.slip();
        events::validate(
            &self.events,
            (sl, sr),
            crate::config::MAX_FIXES_IN_FLIGHT / self.gps.rate_hz,
        )?;
        crate::params::validate(self)?;
        self.runtime.validate_rt()
    }

    /// Number of control periods in the run.
    pub fn steps(&self) -> u64 {
        self.sim.steps()
    }

    /// The resolved config as TOML (waypoints inline), for the log's metadata.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# config could not be serialised: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Process;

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

    fn parse(overrides: &[&str]) -> Result<Config, Error> {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        from_str(MINIMAL, "test.toml", Path::new("."), &o)
    }

    /// A logged config carries its boundary inline (`boundary_m`) beside the file's name: it
    /// loads without the file, and `--set field.boundary=…` reads the new file instead of
    /// keeping the old rings (here one that does not exist, so the error names it).
    #[test]
    fn a_new_boundary_file_replaces_a_logged_configs_rings() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs"));
        let text = std::fs::read_to_string(dir.join("field-polygon.toml")).unwrap();
        let logged = from_str(&text, "field-polygon.toml", dir, &[])
            .unwrap()
            .to_toml();
        let nowhere = Path::new("/nonexistent");
        let again = from_str(&logged, "run.mcap", nowhere, &[]).unwrap();
        assert!(again.field.as_ref().unwrap().boundary_m.is_some());
        let set = ["field.boundary=\"other.geojson\"".to_string()];
        let e = from_str(&logged, "run.mcap", nowhere, &set)
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot read /nonexistent/other.geojson"), "{e}");
    }

    /// A boundary field without `headland_m` but with headland passes loads with the passes'
    /// width as its headland (3 × 1.5 m in field-polygon.toml); without either it is refused.
    #[test]
    fn a_headland_of_passes_needs_no_width_in_the_file() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs"));
        let text = std::fs::read_to_string(dir.join("field-polygon.toml"))
            .unwrap()
            .replace("headland_m = 4.0\n", "");
        let set = ["field.headland_passes=3".to_string()];
        let c = from_str(&text, "f.toml", dir, &set).unwrap();
        assert_eq!(c.field.unwrap().headland_m, 4.5);
        let e = from_str(&text, "f.toml", dir, &[]).unwrap_err().to_string();
        assert!(e.contains("field.headland_m is missing"), "{e}");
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
        assert!(matches!(
            crate::controller::AnyController::from_config(&c.controller).unwrap(),
            crate::controller::AnyController::Smc(crate::controller::Smc { k1, .. }) if k1 == 20.0
        ));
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
        // A file without end (a device) is refused at the cap, not read until memory runs out.
        #[cfg(unix)]
        {
            let e = load(Path::new("/dev/zero"), &[]).unwrap_err().to_string();
            assert!(
                e.starts_with("/dev/zero: cannot read") && e.contains("too large"),
                "{e}"
            );
        }
        let e = load(Path::new("/nonexistent/x.toml"), &[]).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/x.toml: cannot read"),
            "{e}"
        );
    }

    /// The gaps a config could slip through, each refused with the field, the rule and why.
    #[test]
    fn joined_rules_are_checked() {
        // MINIMAL runs 10 s.
        let e = parse(&["metrics.settle_s=10"]).unwrap_err().to_string();
        assert!(
            e.contains("metrics.settle_s must be below sim.duration_s (10 s), got 10")
                && e.contains("perfect run"),
            "{e}"
        );
        assert!(parse(&["metrics.settle_s=9.99"]).is_ok());
        // A gain of a law not selected (MINIMAL selects xue2018).
        let e = parse(&["controller.kx=-1"]).unwrap_err().to_string();
        assert_eq!(e, "test.toml: controller.kx must be > 0, got -1");
        let e = parse(&["controller.phi=0"]).unwrap_err().to_string();
        assert_eq!(e, "test.toml: controller.phi must be > 0, got 0");
        // Timeouts against the control period (0.01 s in MINIMAL).
        let e = parse(&["runtime.pose_timeout_s=0.02"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("runtime.pose_timeout_s must be > 2 control periods (0.02 s; sim.control_period_s = 0.01), got 0.02"),
            "{e}"
        );
        let e = parse(&["runtime.command_timeout_s=0.015"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("runtime.command_timeout_s must be > 2 control periods"),
            "{e}"
        );
        assert!(parse(&["runtime.command_timeout_s=0.021"]).is_ok());
        // Dead reckoning against the GPS period (5 Hz by default).
        let e = parse(&["runtime.max_dead_reckoning_s=0.2"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("runtime.max_dead_reckoning_s must exceed the GPS period 1/gps.rate_hz (0.2 s), got 0.2"),
            "{e}"
        );
        // The stall timeout against the processes' 0.1 s reporting granularity.
        let e = parse(&["runtime.stall_timeout_s=0.4"])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "test.toml: runtime.stall_timeout_s must be a finite number of seconds >= 0.5 \
             (processes report every 0.1 s at best), got 0.4"
        );
        assert!(parse(&["runtime.stall_timeout_s=0.5"]).is_ok());
        // Composition: control nodes only, each once; the spin CPU is the path start's.
        let e = parse(&[r#"runtime.compose=["estimator","hw_io"]"#])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "test.toml: runtime.compose[1] = \"hw_io\" is not a control node: use any of \
             \"estimator\", \"reference\", \"controller\""
        );
        let e = parse(&[r#"runtime.compose=["reference","reference"]"#])
            .unwrap_err()
            .to_string();
        assert!(e.contains("names \"reference\" twice"), "{e}");
        let c = parse(&[
            r#"runtime.compose=["controller","estimator"]"#,
            "runtime.spin_cpu=1",
        ])
        .unwrap();
        assert_eq!(
            c.runtime.composed(),
            [Process::Estimator, Process::Controller]
        );
        assert_eq!(c.runtime.host_of(Process::Controller), Process::Estimator);
        assert_eq!(c.runtime.host_of(Process::Reference), Process::Reference);
        assert_eq!(c.runtime.rt_for(Process::Estimator).cpu, Some(1));
        assert_eq!(c.runtime.rt_for(Process::Reference).cpu, None);
        let e = parse(&["runtime.spin_cpu=1", "runtime.rt.estimator.cpu=0"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(
                "runtime.spin_cpu = 1 pins estimator there, but runtime.rt.estimator.cpu = 0"
            ),
            "{e}"
        );
        let e = parse(&["runtime.spin_cpu=1", "runtime.rt.hw_io.cpu=1"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("runtime.rt.hw_io.cpu = 1 is runtime.spin_cpu"),
            "{e}"
        );
        let e = parse(&["runtime.spin_cpu=1", "runtime.sched_fifo_priority=10"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("runtime.spin_cpu with SCHED_FIFO for estimator"),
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
