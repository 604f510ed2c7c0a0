//! Plant identification: from one log, the plant config that reproduces it.
//!
//! What a log shows of the robot that drove it, each fitted with its uncertainty
//! ([`Estimate`]):
//!
//! - [`wheels`]: each wheel's ground speed over its encoder speed, and the true track width
//!   (the kinematic calibration, per wheel);
//! - the side-slip gain: the lateral-slip fit of [`crate::fits::lateral_slip`];
//! - [`motor_lag`]: the motors' time constant from the wheel speeds' response to the commands;
//! - [`gnss`]: the receiver's position noise and latency, from the fixes alone.
//!
//! [`Identification::fragment`] writes them as a TOML `[plant]`/`[gps]` fragment, and
//! [`Identification::overrides`] as the `--set` overrides that put them into a config (what
//! `furrow replay` and `furrow tune` run on). The robot's own config (`[robot]`: the geometry
//! the controller and the odometry believe) is the log's: the plant's true geometry differs
//! from it by the identified multipliers. A fit that cannot be made is reported with its
//! reason and leaves the logged value in place.

pub mod estimate;
pub mod gnss;
pub mod motor_lag;
pub mod wheels;

pub use estimate::Estimate;

use crate::error::Error;
use crate::fits::gps_intervals::{self, Interval};
use crate::fits::{lateral_slip, Outcome, MIN_SPEED_MPS};
use crate::frame::{f64s, u64s};
use crate::read::Log;
use crate::run::Run;
use furrow_control::msg::topic;
use serde::Serialize;
use std::fmt::Write;

/// Everything identified from one log (`identification.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identification {
    /// The log it came from.
    pub log: String,
    pub wheels: Outcome<wheels::Wheels>,
    /// Side-slip gain `k` (rad per m/s² of lateral acceleration), `β = −k·|v|·ω`.
    pub side_slip_gain: Outcome<Estimate>,
    pub motor_time_constant_s: Outcome<Estimate>,
    pub gnss: Outcome<gnss::Gnss>,
    /// GPS intervals the wheel and side-slip fits used.
    pub intervals: u64,
}

/// Identifies the plant of `log` (whose run is `run`).
pub fn identify(log: &Log, run: &Run) -> Result<Identification, Error> {
    let name = log.path.display().to_string();
    let cfg = &run.config;
    let dt = cfg.sim.control_period_s;
    let iv: Vec<Interval> = gps_intervals::intervals(log)?;
    let accel = cfg.robot.max_wheel_accel_mps2.unwrap_or(f64::INFINITY);
    let side = lateral_slip::lateral_slip(&iv, MIN_SPEED_MPS).map(|f| {
        Estimate::new(
            f.side_slip_gain_rad_per_mps2,
            f.side_slip_gain_std_error,
            f.fit.n as usize,
        )
    });
    Ok(Identification {
        log: name.clone(),
        wheels: Outcome::from(wheels::wheels(&iv, cfg.robot.track_width_m, MIN_SPEED_MPS)),
        side_slip_gain: Outcome::from(side),
        motor_time_constant_s: Outcome::from(
            wheel_series(log, run)
                .and_then(|s| motor_lag::motor_lag(&s, accel, dt))
                .map_err(|e| e.within(name.clone())),
        ),
        gnss: Outcome::from(fixes(log).and_then(|f| gnss::gnss(&f, dt))),
        intervals: iv.len() as u64,
    })
}

impl Identification {
    /// `(key, value, comment)` of every identified plant value, in fragment order.
    fn values(&self) -> Vec<(&'static str, f64, String)> {
        let pm = |e: &Estimate| format!("± {:.3e} (95 %), {} samples", e.ci95, e.n);
        let mut out = Vec::new();
        if let Some(w) = self.wheels.fitted() {
            let (m, sl, sr) = w.plant_slip();
            let k = |e: &Estimate| format!("ground/encoder speed {:.5} {}", e.value, pm(e));
            out.push(("plant.slip_ratio_left", sl, k(&w.ground_scale_left)));
            out.push(("plant.slip_ratio_right", sr, k(&w.ground_scale_right)));
            out.push((
                "plant.wheel_radius_multiplier",
                m,
                "1 unless a wheel rolls further than its encoder says".into(),
            ));
            out.push((
                "plant.track_width_multiplier",
                w.track_width_multiplier.value,
                pm(&w.track_width_multiplier),
            ));
        }
        if let Some(e) = self.side_slip_gain.fitted() {
            out.push(("plant.side_slip_gain_rad_per_mps2", e.value.max(0.0), pm(e)));
        }
        if let Some(e) = self.motor_time_constant_s.fitted() {
            out.push(("plant.motor_time_constant_s", e.value.max(0.0), pm(e)));
        }
        if let Some(g) = self.gnss.fitted() {
            out.push((
                "gps.noise_sigma_m",
                g.noise_sigma_m.value,
                format!(
                    "{} (quality {}; the receiver reported {:.4})",
                    pm(&g.noise_sigma_m),
                    g.quality,
                    g.reported_sigma_m
                ),
            ));
            out.push((
                "gps.latency_s",
                g.latency_s.value.max(0.0),
                pm(&g.latency_s),
            ));
        }
        out
    }

    /// The `--set` overrides that give a config this plant: the ground preset off (`ideal`)
    /// and every identified value set.
    pub fn overrides(&self) -> Vec<String> {
        let mut out = vec!["plant.ground=\"ideal\"".to_string()];
        out.extend(
            self.values()
                .into_iter()
                .map(|(k, v, _)| format!("{k}={}", toml_float(v))),
        );
        out
    }

    /// The identified plant as a TOML fragment, each value with its uncertainty, and why a
    /// value is missing.
    pub fn fragment(&self) -> String {
        let mut s = format!(
            "# The plant identified from {} by `furrow identify`.\n\
             # Values are ± their 95 % interval; a value left out keeps the logged config's.\n",
            self.log
        );
        for (why, e) in [
            ("wheel slip and track width", self.wheels.error()),
            ("side-slip gain", self.side_slip_gain.error()),
            ("motor time constant", self.motor_time_constant_s.error()),
            ("GNSS noise and latency", self.gnss.error()),
        ] {
            if let Some(e) = e {
                let _ = writeln!(s, "# not identified, {why}: {e}");
            }
        }
        let values = self.values();
        for section in ["plant", "gps"] {
            let _ = writeln!(s, "\n[{section}]");
            if section == "plant" {
                let _ = writeln!(s, "ground = \"ideal\"  # the values below are the ground");
            }
            for (k, v, c) in values.iter().filter(|(k, ..)| k.starts_with(section)) {
                let key = &k[section.len() + 1..];
                let _ = writeln!(s, "{key} = {}  # {c}", toml_float(*v));
            }
        }
        s
    }
}

impl Identification {
    /// Writes `identification.json` and `plant.toml` into `out` (which exists).
    pub fn write(&self, out: &std::path::Path) -> Result<(), Error> {
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Output(format!("cannot encode JSON: {e}")))?;
        for (name, text) in [
            ("identification.json", json + "\n"),
            ("plant.toml", self.fragment()),
        ] {
            let p = out.join(name);
            std::fs::write(&p, text)
                .map_err(|e| Error::Output(format!("cannot write {}: {e}", p.display())))?;
        }
        Ok(())
    }
}

impl<T> Outcome<T> {
    /// Why the fit was not made, if it was not.
    pub fn error(&self) -> Option<&str> {
        match self {
            Outcome::Fitted(_) => None,
            Outcome::Failed { error } => Some(error),
        }
    }
}

/// A float as TOML reads it back exactly (Rust's shortest round-trip form, with a `.0` where
/// it would read as an integer).
pub(crate) fn toml_float(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'n', 'i']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// The fixes of `/gps`.
fn fixes(log: &Log) -> Result<gnss::Fixes, Error> {
    let g = topic::GPS;
    let df = log
        .channel(g)
        .ok_or_else(|| Error::Log(format!("{}: no {g} channel", log.path.display())))?;
    let valid = u64s(df, g, "valid_ns")?;
    let publish = u64s(df, g, "publish_ns")?;
    let t0 = valid.first().copied().unwrap_or(0);
    Ok(gnss::Fixes {
        t: valid
            .iter()
            .map(|&v| (v as i128 - t0 as i128) as f64 * 1e-9)
            .collect(),
        east: f64s(df, g, "east")?,
        north: f64s(df, g, "north")?,
        quality: f64s(df, g, "quality")?.iter().map(|&q| q as u32).collect(),
        reported_sigma: f64s(df, g, "sigma_m")?,
        delay: valid
            .iter()
            .zip(&publish)
            .map(|(&v, &p)| (p as i128 - v as i128) as f64 * 1e-9)
            .collect(),
    })
}

/// Per wheel, each control period's command and the encoder reading at its end: the reading
/// stamped one period after the command. A run of periods restarts wherever a reading or a
/// command is missing.
fn wheel_series(log: &Log, run: &Run) -> Result<Vec<motor_lag::WheelSeries>, Error> {
    let name = log.path.display();
    let (c, w) = (topic::COMMAND, topic::WHEELS);
    let (Some(cmd), Some(wh)) = (log.channel(c), log.channel(w)) else {
        return Err(Error::Log(format!(
            "{name}: the motor lag needs {c} and {w}"
        )));
    };
    let ct = u64s(cmd, c, "valid_ns")?;
    let cl = f64s(cmd, c, "v_left")?;
    let cr = f64s(cmd, c, "v_right")?;
    let wt = u64s(wh, w, "valid_ns")?;
    let wl = f64s(wh, w, "left_mps")?;
    let wr = f64s(wh, w, "right_mps")?;
    let dt = run.dt_ns;
    let mut out = [
        motor_lag::WheelSeries::default(),
        motor_lag::WheelSeries::default(),
    ];
    let mut ci = 0usize;
    let mut running = false;
    for j in 1..wt.len() {
        let (ta, tb) = (wt[j - 1], wt[j]);
        while ci < ct.len() && ct[ci] < ta {
            ci += 1;
        }
        let paired = tb.saturating_sub(ta) == dt && ci < ct.len() && ct[ci] == ta;
        if !paired {
            running = false;
            continue;
        }
        for (series, (u, m)) in out
            .iter_mut()
            .zip([(cl[ci], (wl[j - 1], wl[j])), (cr[ci], (wr[j - 1], wr[j]))])
        {
            if !running {
                series.starts.push(series.u.len());
            }
            series.start_speed.push(m.0);
            series.u.push(u);
            series.measured.push(m.1);
        }
        running = true;
    }
    Ok(out.to_vec())
}
