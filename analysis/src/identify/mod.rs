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
use furrow_control::config::{MAX_FIXES_IN_FLIGHT, MULTIPLIER_RANGE};
use furrow_control::msg::topic;
use serde::Serialize;
use std::fmt::Write;

/// Everything identified from one log (`identification.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identification {
    /// The log it came from.
    pub log: String,
    pub wheels: Outcome<wheels::Wheels>,
    /// True track over `robot.track_width_m`.
    pub track_width_multiplier: Outcome<Estimate>,
    /// Side-slip gain `k` (rad per m/s² of lateral acceleration), `β = −k·|v|·ω`.
    pub side_slip_gain: Outcome<Estimate>,
    pub motor_time_constant_s: Outcome<Estimate>,
    pub gnss: Outcome<gnss::Gnss>,
    /// GPS intervals the wheel and side-slip fits used.
    pub intervals: u64,
    /// Values identified but not admitted into the plant (`key: why`): outside what the
    /// config accepts, or without a finite uncertainty.
    pub rejected: Vec<String>,
    /// The logged config's slip ratios and side-slip gain after its ground preset: what the
    /// fragment, which turns the preset off, keeps where they are not identified.
    #[serde(skip)]
    logged_slip: (f64, f64, f64),
    /// The logged `gps.rate_hz`, which bounds the latency the simulator can delay fixes by.
    #[serde(skip)]
    logged_gps_rate_hz: f64,
}

/// Why the heading-based fits need the true pose: the estimate's yaw integrates the same
/// encoders with the configured track, so a fit against it returns the configured track.
const NEEDS_TRUTH: &str = "needs a heading independent of the wheel odometry (the log's \
    /pose/truth); the estimate's yaw integrates the encoders with the configured track, so \
    a fit against it would return the config";

/// Identifies the plant of `log` (whose run is `run`).
pub fn identify(log: &Log, run: &Run) -> Result<Identification, Error> {
    let name = log.path.display().to_string();
    let within = |e: Error| e.within(name.clone());
    let cfg = &run.config;
    let dt = cfg.sim.control_period_s;
    let iv: Vec<Interval> = gps_intervals::intervals(log)?;
    let accel = cfg.robot.max_wheel_accel_mps2.unwrap_or(f64::INFINITY);
    let truth = log.channel(topic::POSE_TRUTH).is_some();
    let needs_truth = || Error::Fit(NEEDS_TRUTH.into());
    let side = if truth {
        lateral_slip::lateral_slip(&iv, MIN_SPEED_MPS).map(|f| {
            Estimate::new(
                f.side_slip_gain_rad_per_mps2,
                f.side_slip_gain_std_error,
                f.fit.n as usize,
            )
        })
    } else {
        Err(needs_truth())
    };
    let track = if truth {
        wheels::track(&iv, cfg.robot.track_width_m, MIN_SPEED_MPS)
    } else {
        Err(needs_truth())
    };
    let mut id = Identification {
        log: name.clone(),
        wheels: Outcome::from(wheels::wheels(&iv, MIN_SPEED_MPS).map_err(within)),
        track_width_multiplier: Outcome::from(track.map_err(within)),
        side_slip_gain: Outcome::from(side.map_err(within)),
        motor_time_constant_s: Outcome::from(
            wheel_series(log, run)
                .and_then(|s| motor_lag::motor_lag(&s, accel))
                .map_err(within),
        ),
        gnss: Outcome::from(fixes(log).and_then(|f| gnss::gnss(&f, dt)).map_err(within)),
        intervals: iv.len() as u64,
        rejected: Vec::new(),
        logged_slip: cfg.plant.slip(),
        logged_gps_rate_hz: cfg.gps.rate_hz,
    };
    id.rejected = id.checked().1;
    Ok(id)
}

/// `(key, value, comment)` of one plant value.
type Value = (&'static str, f64, String);

/// The values admitted into the fragment and the reasons for those refused.
#[derive(Default)]
struct Admitted {
    out: Vec<Value>,
    rejected: Vec<String>,
}

impl Admitted {
    /// Admits `key = v` when it and its interval `ci` are finite and `ok`; else records why
    /// not (`rule`).
    fn admit(
        &mut self,
        key: &'static str,
        v: f64,
        ci: f64,
        ok: bool,
        rule: &str,
        c: String,
    ) -> bool {
        if v.is_finite() && ci.is_finite() && ok {
            self.out.push((key, v, c));
            true
        } else {
            self.rejected
                .push(format!("{key}: identified {v} ± {ci}, {rule}"));
            false
        }
    }
}

impl Identification {
    /// Every plant value of the fragment, in order, and the identified values not admitted.
    fn checked(&self) -> (Vec<Value>, Vec<String>) {
        let pm = |e: &Estimate| format!("± {:.3e} (95 %), {} samples", e.ci95, e.n);
        let mut acc = Admitted::default();
        let (ll, lr, lg) = self.logged_slip;
        let logged = |fitted: bool| {
            if fitted {
                "the logged config's (the identified value was not admitted)".to_string()
            } else {
                "the logged config's (not identified)".to_string()
            }
        };
        let multiplier = |m: f64| MULTIPLIER_RANGE.contains(&m);
        let mut slips = false;
        if let Some(w) = self.wheels.fitted() {
            let (m, sl, sr) = w.plant_slip();
            // Not `f64::max`, which would let one NaN through.
            let (a, b) = (w.ground_scale_left.ci95, w.ground_scale_right.ci95);
            let ci = if a.is_nan() || b.is_nan() {
                f64::NAN
            } else {
                a.max(b)
            };
            let k = |e: &Estimate| format!("ground/encoder speed {:.5} {}", e.value, pm(e));
            let ok = multiplier(m) && (0.0..0.95).contains(&sl) && (0.0..0.95).contains(&sr);
            let rule = &format!(
                "the slips ({sl}, {sr}) must be in [0, 0.95) and the radius multiplier ({m}) in \
                 [0.5, 2]"
            );
            slips = acc.admit(
                "plant.slip_ratio_left",
                sl,
                ci,
                ok,
                rule,
                k(&w.ground_scale_left),
            );
            if slips {
                acc.admit(
                    "plant.slip_ratio_right",
                    sr,
                    ci,
                    ok,
                    rule,
                    k(&w.ground_scale_right),
                );
                acc.admit(
                    "plant.wheel_radius_multiplier",
                    m,
                    ci,
                    ok,
                    rule,
                    "1 unless a wheel rolls further than its encoder says".into(),
                );
            }
        }
        if !slips {
            let why = logged(self.wheels.fitted().is_some());
            acc.out.push(("plant.slip_ratio_left", ll, why.clone()));
            acc.out.push(("plant.slip_ratio_right", lr, why));
        }
        if let Some(e) = self.track_width_multiplier.fitted() {
            let rule = "the multiplier must be in [0.5, 2]";
            acc.admit(
                "plant.track_width_multiplier",
                e.value,
                e.ci95,
                multiplier(e.value),
                rule,
                pm(e),
            );
        }
        // A gain of a few standard errors below 0 (the robot skidding into its turns) is not
        // the plant's model: refused, not clamped.
        let side = self.side_slip_gain.fitted().is_some_and(|e| {
            acc.admit(
                "plant.side_slip_gain_rad_per_mps2",
                e.value.max(0.0),
                e.ci95,
                e.value >= -e.ci95 && e.value < 1.0,
                "the gain must be in [0, 1) rad per m/s² within its interval",
                pm(e),
            )
        });
        if !side {
            let why = logged(self.side_slip_gain.fitted().is_some());
            acc.out.push(("plant.side_slip_gain_rad_per_mps2", lg, why));
        }
        if let Some(e) = self.motor_time_constant_s.fitted() {
            let rule = "the search's range";
            acc.admit(
                "plant.motor_time_constant_s",
                e.value.max(0.0),
                e.ci95,
                e.value.is_finite(),
                rule,
                pm(e),
            );
        }
        if let Some(g) = self.gnss.fitted() {
            let e = &g.noise_sigma_m;
            let c = format!(
                "{} (quality {}; the receiver reported {:.4})",
                pm(e),
                g.quality,
                g.reported_sigma_m
            );
            acc.admit("gps.noise_sigma_m", e.value, e.ci95, true, "", c);
            let l = &g.latency_s;
            // The simulated receiver holds at most MAX_FIXES_IN_FLIGHT fixes in flight.
            let ok =
                l.value.is_finite() && l.value * self.logged_gps_rate_hz <= MAX_FIXES_IN_FLIGHT;
            acc.admit(
                "gps.latency_s",
                l.value.max(0.0),
                l.ci95,
                ok,
                "latency × gps.rate_hz must be within the simulated receiver's fixes in flight",
                pm(l),
            );
        }
        (acc.out, acc.rejected)
    }

    /// The `--set` overrides that give a config this plant: the ground preset off (`ideal`)
    /// and every identified value set.
    pub fn overrides(&self) -> Vec<String> {
        let mut out = vec!["plant.ground=\"ideal\"".to_string()];
        out.extend(
            self.checked()
                .0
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
            ("wheel slip", self.wheels.error()),
            ("track width", self.track_width_multiplier.error()),
            ("side-slip gain", self.side_slip_gain.error()),
            ("motor time constant", self.motor_time_constant_s.error()),
            ("GNSS noise and latency", self.gnss.error()),
        ] {
            if let Some(e) = e {
                let _ = writeln!(s, "# not identified, {why}: {e}");
            }
        }
        for r in &self.rejected {
            let _ = writeln!(s, "# not admitted, {r}");
        }
        let values = self.checked().0;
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
        crate::files::write_json(out, "identification.json", self)?;
        crate::files::write_text(out, "plant.toml", &self.fragment())
    }
}

/// A float as TOML reads it back exactly (Rust's shortest round-trip form, with a `.0` where
/// it would read as an integer).
pub(crate) fn toml_float(v: f64) -> String {
    let s = format!("{v:?}");
    if !v.is_finite() {
        // Never admitted into a fragment (see `checked`); TOML's own spelling regardless.
        return if v.is_nan() {
            "nan".into()
        } else if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if s.contains(['.', 'e']) {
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

/// Per wheel, each control period's command and the encoder reading at its end (see
/// [`motor_lag`] for the pairing).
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
    let half = dt / 2;
    let mut out = [
        motor_lag::WheelSeries::default(),
        motor_lag::WheelSeries::default(),
    ];
    let mut ci = 0usize;
    let mut running = false;
    for j in 1..wt.len() {
        let (ta, tb) = (wt[j - 1], wt[j]);
        // The command stamped in [ta − dt/2, ta + dt/2): the period's, not the next one's.
        while ci + 1 < ct.len() && ct[ci + 1] < ta.saturating_add(half) {
            ci += 1;
        }
        let h = tb.saturating_sub(ta);
        // A reading a quarter period early or late is jitter; more is another encoder rate.
        let paired = ci < ct.len()
            && ct[ci] < ta.saturating_add(half)
            && ct[ci].saturating_add(half) >= ta
            && h.abs_diff(dt) <= dt / 4;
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
            series.h.push(h as f64 * 1e-9);
        }
        running = true;
    }
    Ok(out.to_vec())
}
