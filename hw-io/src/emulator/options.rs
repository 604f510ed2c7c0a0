//! `furrow emulate`'s options as the user gives them (fix qualities by name, fault windows as
//! `START:DURATION`), checked and turned into an [`EmulatorConfig`] before anything starts;
//! and the truth file and the closing line it writes.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::{EmulatorConfig, Summary};
use crate::error::Error;
use crate::nmea::FixQuality;

/// What `furrow emulate` was asked for.
#[derive(Debug, Clone, Default)]
pub struct EmulateOptions {
    /// The scenario (TOML): robot, plant, `[gps]`, `[encoders]`, `[start]`, `sim.seed`.
    pub config: PathBuf,
    /// Overrides of config fields (`key=value`).
    pub overrides: Vec<String>,
    /// Stop after this many seconds; `None`: run until SIGINT or SIGTERM.
    pub duration: Option<f64>,
    /// Plant steps per second.
    pub step_hz: f64,
    /// Fix quality at the start: fixed, float, dgps, gps, none.
    pub fix: String,
    /// Changes of the fix quality: `T=QUALITY`.
    pub fix_at: Vec<String>,
    /// GPS silences: `START:DURATION`.
    pub gps_silent: Vec<String>,
    pub noise_bursts_per_s: f64,
    pub corrupt_per_s: f64,
    pub overlong_per_s: f64,
    /// GPS port unplugs: `START:DURATION`.
    pub gps_unplug: Vec<String>,
    /// Motor port unplugs: `START:DURATION`.
    pub motor_unplug: Vec<String>,
    pub hdt: bool,
    pub vtg: bool,
    pub no_gst: bool,
    /// Times from `sim.epoch_unix_s` on instead of the system clock's UTC.
    pub sim_epoch: bool,
}

fn param(message: String) -> Error {
    Error::Param(message)
}

/// A fix quality by name (or NMEA GGA code).
pub fn quality(s: &str) -> Result<FixQuality, Error> {
    Ok(match s {
        "fixed" | "rtk" | "4" => FixQuality::RtkFixed,
        "float" | "5" => FixQuality::RtkFloat,
        "dgps" | "2" => FixQuality::Dgps,
        "gps" | "1" => FixQuality::Gps,
        "none" | "0" => FixQuality::Invalid,
        _ => {
            return Err(param(format!(
                "unknown fix quality {s:?}: use fixed, float, dgps, gps or none"
            )))
        }
    })
}

fn seconds(s: &str, what: &str) -> Result<f64, Error> {
    match s.trim().parse::<f64>() {
        Ok(x) if x >= 0.0 && x.is_finite() => Ok(x),
        _ => Err(param(format!(
            "{what}: {s:?} is not a time in seconds >= 0"
        ))),
    }
}

fn intervals(v: &[String], flag: &str) -> Result<Vec<(f64, f64)>, Error> {
    v.iter()
        .map(|s| {
            let (a, d) = s.split_once(':').ok_or_else(|| {
                param(format!("{flag} {s:?}: expected START:DURATION, e.g. 10:2"))
            })?;
            Ok((seconds(a, flag)?, seconds(d, flag)?))
        })
        .collect()
}

impl EmulateOptions {
    /// The emulator configuration, everything checked before start. `scenario` is the
    /// validated config of `self.config` with `self.overrides`.
    pub fn build(&self, scenario: &furrow_control::Scenario) -> Result<EmulatorConfig, Error> {
        let mut e = EmulatorConfig::from_config(scenario);
        e.step_hz = self.step_hz;
        e.duration_s = self.duration;
        e.quality = quality(&self.fix).map_err(|e| e.within("--fix"))?;
        e.faults.quality = self
            .fix_at
            .iter()
            .map(|s| {
                let (t, q) = s.split_once('=').ok_or_else(|| {
                    param(format!("--fix-at {s:?}: expected T=QUALITY, e.g. 10=float"))
                })?;
                Ok((
                    seconds(t, "--fix-at")?,
                    quality(q.trim()).map_err(|e| e.within("--fix-at"))?,
                ))
            })
            .collect::<Result<_, Error>>()?;
        e.faults.gps_silent = intervals(&self.gps_silent, "--gps-silent")?;
        e.faults.motor_unplug = intervals(&self.motor_unplug, "--motor-unplug")?;
        e.faults.noise_bursts_per_s = self.noise_bursts_per_s;
        e.faults.corrupt_per_s = self.corrupt_per_s;
        e.faults.overlong_per_s = self.overlong_per_s;
        e.faults.gps_unplug = intervals(&self.gps_unplug, "--gps-unplug")?;
        e.sentences.hdt = self.hdt;
        e.sentences.vtg = self.vtg;
        e.sentences.gst = !self.no_gst;
        e.utc_now = !self.sim_epoch;
        e.validate()
            .map_err(|m| m.within(self.config.display().to_string()))?;
        Ok(e)
    }
}

impl Summary {
    /// Writes the plant's truth at every GPS epoch as CSV.
    pub fn write_truth_csv(&self, path: &Path) -> Result<(), Error> {
        let io = |e: std::io::Error| Error::Os {
            what: format!("cannot write the truth file {}", path.display()),
            detail: e.to_string(),
        };
        let f = std::fs::File::create(path).map_err(|e| Error::Os {
            what: format!("cannot create the truth file {}", path.display()),
            detail: e.to_string(),
        })?;
        let mut f = std::io::BufWriter::new(f);
        writeln!(f, "t_s,unix_s,x_m,y_m,theta_rad,quality,sent").map_err(io)?;
        for r in &self.truth {
            writeln!(
                f,
                "{},{:.3},{},{},{},{},{}",
                r.t_s,
                r.unix_s,
                r.x,
                r.y,
                r.theta,
                r.quality.code(),
                r.sent as u8
            )
            .map_err(io)?;
        }
        f.flush().map_err(io)
    }

    /// The closing line: what the emulator did.
    pub fn line(&self) -> String {
        format!(
            "furrow emulate: {:.1} s, {} steps ({} late); GPS {} epochs sent, {} silenced, {} lost \
             unplugged ({} unplugs), {} bytes unread by the client, {} noise bursts, {} corrupted \
             sentences, {} over-long lines; motor {} lines, {} velocity commands, {} unplugs, {} \
             watchdog stops",
            self.sim_time_s,
            self.steps,
            self.overruns,
            self.epochs_sent,
            self.epochs_silenced,
            self.epochs_unplugged,
            self.gps_unplugs,
            self.gps_bytes_dropped,
            self.noise_bursts,
            self.corrupted,
            self.overlong,
            self.motor_lines,
            self.device.velocity_commands,
            self.motor_unplugs,
            self.device.watchdog_expiries
        )
    }
}
