//! The device emulator behind `furrow emulate`: the simulated robot as an RTK receiver and an
//! ODrive on two pseudo-terminals.
//!
//! - The plant ([`DiffDrivePlant`]) runs in real time at `step_hz` (100 Hz by default),
//!   driven by the wheel speeds the emulated ODrive ([`odrive_device`]) was commanded;
//!   the ODrive port answers `f` with the plant's wheel angles (quantised to the encoder's
//!   counts per motor turn) and speeds.
//! - The GPS port sends, per fix of the [`GpsSensor`] model (rate, noise, latency, outages of
//!   the `[gps]` section), GGA + RMC (+ GST, VTG, HDT) of the measured position, converted to
//!   WGS84 exactly by [`LocalFrame`] at `gps.origin_*`. Time of fix = `sim.epoch_unix_s` + sim
//!   time, so runs are comparable with `furrow sim`.
//! - [`Faults`] inject what real devices do: the GPS stream falls silent, the fix degrades
//!   (RTK fixed → float → none, with the accuracy of each mode), noise bytes between
//!   sentences, the motor port disappears (USB unplugged: the pty is closed and its symlink
//!   removed) and comes back as a new pty behind the same symlink.
//!
//! - Scripted field conditions (`[[events]]`, [`ScriptedField`]) change the receiver and the
//!   plant as in `furrow sim`: the GGA carries the event's quality (quality 0 with empty
//!   position fields for `gnss = "none"`), GST its stated σ (none with `gst_sigma_m = 0`), and
//!   an outage is silence. A [`Faults`] quality other than RTK fixed (`--fix`, `--fix-at`)
//!   takes precedence over the events' quality and σ.
//!
//! Clients open `DIR/gps` and `DIR/motor` (symlinks to `/dev/pts/N`) with the same code that
//! opens a real `/dev/serial/by-id/…` device.

pub mod nmea_out;
pub mod odrive_device;
pub mod options;
pub mod pty;

use crate::error::Error;
use crate::motor::odrive::OdriveConfig;
use crate::nmea::FixQuality;
use crate::plant::{DiffDrivePlant, PlantParams};
use crate::sensors::gps::{GpsParams, GpsSensor};
use crate::serial::LineSplitter;
use furrow_control::field_events::{FieldEvents, PathProgress};
use furrow_control::geodesy::LocalFrame;
use furrow_control::geometry::{Pose2, Twist};
use furrow_control::reference::Path as RefPath;
use furrow_control::rng::Rng;
use furrow_control::Scenario;
use nmea_out::{write_epoch, Epoch, Sentences};
use odrive_device::{DeviceCounters, OdriveDevice};
use pty::PtyDevice;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Stated 1-σ per axis of each fix mode when degraded by a fault (m): RTK float decimetres,
/// DGPS half a metre, autonomous GPS 1.5 m (typical receiver specifications). RTK fixed uses
/// `gps.noise_sigma_m`.
pub fn mode_sigma_m(q: FixQuality, rtk_fixed_sigma_m: f64) -> f64 {
    match q {
        FixQuality::RtkFixed => rtk_fixed_sigma_m,
        FixQuality::RtkFloat => 0.25,
        FixQuality::Dgps => 0.5,
        _ => 1.5,
    }
}

/// Fault injection, in simulated seconds from the start.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    /// `(start, duration)`: the GPS port sends nothing at all.
    pub gps_silent: Vec<(f64, f64)>,
    /// `(from, quality)`: the fix quality from that time on (sorted or not).
    pub quality: Vec<(f64, FixQuality)>,
    /// Bursts of random bytes between sentences, per second on average.
    pub noise_bursts_per_s: f64,
    /// Sentences with one character changed (so the checksum no longer matches), per second
    /// on average.
    pub corrupt_per_s: f64,
    /// Lines over the parser's 128-character limit (a valid `$GNTXT` of 170), per second.
    pub overlong_per_s: f64,
    /// `(start, duration)`: the GPS port is gone (pty closed, symlink removed).
    pub gps_unplug: Vec<(f64, f64)>,
    /// `(start, duration)`: the motor port is gone (pty closed, symlink removed).
    pub motor_unplug: Vec<(f64, f64)>,
}

impl Faults {
    fn in_any(iv: &[(f64, f64)], t: f64) -> bool {
        iv.iter().any(|&(a, d)| t >= a && t < a + d)
    }

    /// Quality at `t`: the latest `quality` entry at or before `t`, else `initial`.
    pub fn quality_at(&self, t: f64, initial: FixQuality) -> FixQuality {
        self.quality
            .iter()
            .filter(|(from, _)| *from <= t)
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map_or(initial, |&(_, q)| q)
    }
}

/// The scenario's `[[events]]` and the path their arc-length triggers are measured on.
#[derive(Clone)]
pub struct ScriptedField {
    pub events: FieldEvents,
    pub path: Arc<dyn RefPath>,
    /// Largest receiver latency of base and events (s).
    pub max_latency_s: f64,
}

impl std::fmt::Debug for ScriptedField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScriptedField")
            .field("events", &self.events)
            .field("path_length", &self.path.length())
            .field("max_latency_s", &self.max_latency_s)
            .finish()
    }
}

/// Everything the emulator needs.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    /// The plant.
    pub plant: PlantParams,
    /// Initial pose.
    pub start: Pose2,
    /// The receiver model.
    pub gps: GpsParams,
    /// Send GPS at all (`gps.enabled`).
    pub gps_enabled: bool,
    /// WGS84 origin of the local frame: latitude, longitude (°), height (m).
    pub origin: [f64; 3],
    /// Unix time of t = 0.
    pub epoch_unix_s: f64,
    /// Start at the next whole second of the system clock and send that UTC, as a real
    /// receiver does (epochs on the second's fifths), instead of `epoch_unix_s`.
    pub utc_now: bool,
    /// Seed of the receiver noise.
    pub seed: u64,
    /// Plant steps per second.
    pub step_hz: f64,
    /// Wiring of the emulated ODrive (axes, signs, gear).
    pub wiring: OdriveConfig,
    /// Encoder counts per motor turn (position feedback is quantised to them).
    pub encoder_cpr: u32,
    /// Sentences sent.
    pub sentences: Sentences,
    /// Fix quality before any fault.
    pub quality: FixQuality,
    /// Faults.
    pub faults: Faults,
    /// The scenario's `[[events]]`; `None` when it has none.
    pub field: Option<ScriptedField>,
    /// Stop after this long (s of simulated time); `None`: until stopped.
    pub duration_s: Option<f64>,
}

impl EmulatorConfig {
    /// From a scenario: robot, plant, `[gps]`, `[encoders]`, `sim.seed`, `sim.epoch_unix_s`,
    /// `[start]`, `[[events]]`; ODrive wiring of [`OdriveConfig::new`]; RTK fixed; 100 Hz; no
    /// faults.
    pub fn from_config(scenario: &Scenario) -> Self {
        let cfg = &scenario.config;
        let events = FieldEvents::of(scenario);
        EmulatorConfig {
            field: (!events.is_empty()).then(|| ScriptedField {
                events,
                path: Arc::clone(&scenario.path),
                max_latency_s: crate::field::max_gps_latency_s(cfg),
            }),
            plant: crate::from_config::plant_params(cfg),
            start: cfg.start.pose(),
            gps: crate::from_config::gps_params(cfg),
            gps_enabled: cfg.gps.enabled,
            origin: [
                cfg.gps.origin_lat_deg,
                cfg.gps.origin_lon_deg,
                cfg.gps.origin_alt_m,
            ],
            epoch_unix_s: cfg.sim.epoch_unix_s as f64,
            utc_now: false,
            seed: cfg.sim.seed,
            step_hz: 100.0,
            wiring: OdriveConfig::new(cfg.robot.wheel_radius_m),
            encoder_cpr: cfg.encoders.ticks_per_rev.unwrap_or(4096),
            sentences: Sentences::default(),
            quality: FixQuality::RtkFixed,
            faults: Faults::default(),
            duration_s: None,
        }
    }

    /// Checks what the constructors below do not.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.step_hz >= 1.0 && self.step_hz <= 10_000.0) {
            return Err(Error::Param(format!(
                "emulate: step rate must be in [1, 10000] Hz, got {}",
                self.step_hz
            )));
        }
        if self.encoder_cpr == 0 {
            return Err(Error::Param(
                "emulate: encoders.ticks_per_rev must be > 0".into(),
            ));
        }
        if let Some(d) = self.duration_s {
            if !(d > 0.0 && d.is_finite()) {
                return Err(Error::Param(format!(
                    "emulate: --duration must be > 0 s, got {d}"
                )));
            }
        }
        for (name, r) in [
            ("noise bursts", self.faults.noise_bursts_per_s),
            ("corrupted sentences", self.faults.corrupt_per_s),
            ("over-long lines", self.faults.overlong_per_s),
        ] {
            if !(r >= 0.0 && r.is_finite()) {
                return Err(Error::Param(format!(
                    "emulate: {name} per second must be >= 0, got {r}"
                )));
            }
        }
        self.wiring.validate()?;
        self.gps.validate()?;
        self.plant.validate()
    }
}

/// The plant's true state at one GPS epoch, and what was sent for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthRow {
    /// Simulated time of the epoch (s).
    pub t_s: f64,
    /// Unix time in the sentences.
    pub unix_s: f64,
    /// True position (m, local frame) and heading (rad).
    pub x: f64,
    /// True north (m).
    pub y: f64,
    /// True heading (rad).
    pub theta: f64,
    /// Quality sent.
    pub quality: FixQuality,
    /// Whether the sentences were sent (false while the stream was silenced).
    pub sent: bool,
}

/// What a run did.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// Plant steps.
    pub steps: u64,
    /// Simulated time at the end (s).
    pub sim_time_s: f64,
    /// Epochs whose sentences were written.
    pub epochs_sent: u64,
    /// Epochs suppressed by a silence fault.
    pub epochs_silenced: u64,
    /// Epochs lost while the GPS port was unplugged.
    pub epochs_unplugged: u64,
    /// Times the GPS port was unplugged.
    pub gps_unplugs: u64,
    /// Sentences sent with a corrupted character.
    pub corrupted: u64,
    /// Over-long lines sent.
    pub overlong: u64,
    /// Noise bursts and bytes injected.
    pub noise_bursts: u64,
    /// Noise bytes injected.
    pub noise_bytes: u64,
    /// GPS bytes the terminal did not take (no client reading).
    pub gps_bytes_dropped: u64,
    /// Lines the ODrive port received.
    pub motor_lines: u64,
    /// Times the motor port was unplugged.
    pub motor_unplugs: u64,
    /// Steps that were more than 0.5 s late (the machine could not keep real time).
    pub overruns: u64,
    /// The emulated ODrive's counters.
    pub device: DeviceCounters,
    /// The plant's truth at every epoch.
    pub truth: Vec<TruthRow>,
    /// Final true pose.
    pub final_pose: Pose2,
}

/// The device paths, given to the `on_ready` callback of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct Paths {
    /// `DIR/gps` (symlink).
    pub gps: PathBuf,
    /// `DIR/motor` (symlink).
    pub motor: PathBuf,
    /// The GPS slave terminal now.
    pub gps_tty: PathBuf,
    /// The motor slave terminal now.
    pub motor_tty: PathBuf,
}

/// State shared by the plant loop and the motor-port thread.
struct Shared {
    t: f64,
    device: OdriveDevice,
    wheel_angle: [f64; 2],
    wheel_speed: [f64; 2],
    motor_lines: u64,
    motor_unplugs: u64,
}

/// Sets the returned flag on SIGINT and SIGTERM.
pub fn stop_on_signals() -> Result<Arc<AtomicBool>, Error> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&flag)).map_err(Error::os(format!(
            "cannot install the handler of signal {sig}"
        )))?;
    }
    Ok(flag)
}

/// Runs the emulator in `dir` (created if needed) until `stop` is set or the duration is
/// over. `on_ready` is called once both terminals exist.
pub fn run(
    cfg: &EmulatorConfig,
    dir: &Path,
    stop: &AtomicBool,
    on_ready: impl FnOnce(&Paths),
) -> Result<Summary, Error> {
    cfg.validate()?;
    std::fs::create_dir_all(dir).map_err(Error::os(format!(
        "cannot create the directory {}",
        dir.display()
    )))?;
    let gps_link = dir.join("gps");
    let motor_link = dir.join("motor");
    let mut gps_port = Some(PtyDevice::create(&gps_link)?);
    let motor_port = PtyDevice::create(&motor_link)?;
    let paths = Paths {
        gps: gps_link,
        motor: motor_link.clone(),
        gps_tty: gps_port
            .as_ref()
            .map(|p| p.tty().to_path_buf())
            .unwrap_or_default(),
        motor_tty: motor_port.tty().to_path_buf(),
    };

    let mut plant = DiffDrivePlant::new(cfg.plant, cfg.start)?;
    let max_latency_s = cfg
        .field
        .as_ref()
        .map_or(cfg.gps.latency_s, |f| f.max_latency_s);
    let mut gps = GpsSensor::with_max_latency(cfg.gps, max_latency_s)?;
    let mut progress = PathProgress::default();
    let mut applied = cfg.field.as_ref().map(|f| f.events.base());
    let frame = LocalFrame::new(cfg.origin[0], cfg.origin[1], cfg.origin[2]);
    let mut rng = Rng::new(cfg.seed);
    // Degraded-mode noise and fault randomness from their own streams, so that faults do not
    // shift the receiver's noise sequence.
    let mut rng_mode = Rng::new(cfg.seed ^ 0x6d6f_6465);
    let mut rng_noise = Rng::new(cfg.seed ^ 0x6e6f_6973);
    let mut rng_corrupt = Rng::new(cfg.seed ^ 0x636f_7272);
    let gps_link = paths.gps.clone();

    let shared = Arc::new(Mutex::new(Shared {
        t: 0.0,
        device: OdriveDevice::new(),
        wheel_angle: [0.0; 2],
        wheel_speed: [0.0; 2],
        motor_lines: 0,
        motor_unplugs: 0,
    }));
    let motor_stop = Arc::new(AtomicBool::new(false));
    let motor_thread = {
        let shared = Arc::clone(&shared);
        let motor_stop = Arc::clone(&motor_stop);
        let wiring = cfg.wiring.clone();
        let cpr = cfg.encoder_cpr as f64;
        let unplug = cfg.faults.motor_unplug.clone();
        std::thread::Builder::new()
            .name("emulate-motor".into())
            .spawn(move || {
                motor_loop(
                    motor_port,
                    motor_link,
                    &shared,
                    &motor_stop,
                    &wiring,
                    cpr,
                    &unplug,
                )
            })
            .map_err(Error::os("cannot start the motor thread"))?
    };
    on_ready(&paths);

    let dt = 1.0 / cfg.step_hz;
    let r = cfg.plant.wheel_radius_m;
    let b = cfg.plant.track_width_m;
    let mut summary = Summary::default();
    // Recent true poses, to interpolate the truth at an epoch delivered with latency.
    let mut history: VecDeque<(f64, Pose2)> = VecDeque::new();
    let keep_s = max_latency_s + 2.0 / cfg.gps.rate_hz + 2.0 * dt;
    history.push_back((0.0, cfg.start));
    let mut text = String::with_capacity(512);
    let epoch_unix_s = if cfg.utc_now {
        // t = 0 on a whole UTC second: a receiver's epochs fall on fractions of the second.
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_err(|e| Error::Os {
                what: "the system clock is before 1970".into(),
                detail: e.to_string(),
            })?;
        let next = now.as_secs() + 1;
        std::thread::sleep(Duration::from_secs(next) - now);
        next as f64
    } else {
        cfg.epoch_unix_s
    };
    let start = Instant::now();
    let mut k: u64 = 0;
    let mut resync = Duration::ZERO;
    let result = loop {
        if stop.load(Ordering::Relaxed) {
            break Ok(());
        }
        let t = (k + 1) as f64 * dt;
        if cfg.duration_s.is_some_and(|d| t > d + 1e-9) {
            break Ok(());
        }
        // Wheel speeds the device drives, then one plant step.
        let (wl, wr) = {
            let Ok(mut s) = shared.lock() else {
                break Err(Error::Thread(
                    "emulator state poisoned (motor thread panicked)".into(),
                ));
            };
            s.device.tick(t - dt);
            let side = |i: usize| {
                let axis = if i == 0 {
                    cfg.wiring.left_axis
                } else {
                    cfg.wiring.right_axis
                };
                cfg.wiring
                    .wheel_rad(i, s.device.drive_turns_per_s(axis as usize))
            };
            (side(0), side(1))
        };
        plant.step(
            Twist {
                v: 0.5 * r * (wl + wr),
                omega: r * (wr - wl) / b,
            },
            dt,
        );
        {
            let Ok(mut s) = shared.lock() else {
                break Err(Error::Thread(
                    "emulator state poisoned (motor thread panicked)".into(),
                ));
            };
            let a = plant.wheel_angles();
            let w = plant.wheel_speeds_radps();
            s.wheel_angle = [a.left, a.right];
            s.wheel_speed = [w.left, w.right];
            s.t = t;
        }
        let pose = plant.pose();
        if let (Some(f), Some(last)) = (cfg.field.as_ref(), applied.as_mut()) {
            let s = if f.events.needs_path() {
                progress.update(f.path.as_ref(), pose.x, pose.y)
            } else {
                0.0
            };
            let c = f.events.conditions(t, s);
            if c != *last {
                if let Err(e) = crate::field::apply(&c, &mut gps, &mut plant) {
                    break Err(e);
                }
                *last = c;
            }
        }
        history.push_back((t, pose));
        while history.len() > 2 && history[1].0 < t - keep_s {
            history.pop_front();
        }
        // GPS unplug: drop the terminal (its link goes with it), recreate it afterwards.
        let unplugged = Faults::in_any(&cfg.faults.gps_unplug, t);
        if unplugged && gps_port.is_some() {
            gps_port = None;
            summary.gps_unplugs += 1;
            report_unplug("GPS");
        } else if !unplugged && gps_port.is_none() {
            match PtyDevice::create(&gps_link) {
                Ok(p) => gps_port = Some(p),
                Err(e) => break Err(e),
            }
        }
        if cfg.gps_enabled {
            if let Some(fix) = gps.tick(t, pose, &mut rng) {
                let e = fix.valid_t;
                let truth = interpolate(&history, e);
                // A fault that degrades the fix adds the noise of its mode to the receiver's;
                // otherwise the receiver's (scripted) quality and stated σ are sent.
                let fault = cfg.faults.quality_at(e, cfg.quality);
                let noise = gps.params().noise_sigma_m;
                let (quality, sigma, gst, extra) = if fault != FixQuality::RtkFixed {
                    let s = mode_sigma_m(fault, noise);
                    (fault, s, true, (s * s - noise * noise).max(0.0).sqrt())
                } else {
                    (
                        FixQuality::from_code(fix.quality).unwrap_or(FixQuality::Invalid),
                        fix.sigma_m,
                        fix.gst,
                        0.0,
                    )
                };
                let (ne, nn) = (rng_mode.normal(), rng_mode.normal());
                let epoch = Epoch {
                    unix_s: epoch_unix_s + e,
                    east_m: fix.east + extra * ne,
                    north_m: fix.north + extra * nn,
                    sigma_m: sigma,
                    gst,
                    quality,
                    course_rad: fix.course_rad,
                    speed_mps: fix.speed_mps,
                    heading_rad: truth.theta,
                };
                let silent = Faults::in_any(&cfg.faults.gps_silent, e);
                summary.truth.push(TruthRow {
                    t_s: e,
                    unix_s: epoch.unix_s,
                    x: truth.x,
                    y: truth.y,
                    theta: truth.theta,
                    quality,
                    sent: !silent && gps_port.is_some(),
                });
                if silent {
                    summary.epochs_silenced += 1;
                } else if let Some(port) = gps_port.as_mut() {
                    text.clear();
                    write_epoch(&epoch, &frame, &cfg.sentences, &mut text);
                    let mut bytes = text.clone().into_bytes();
                    let per_epoch = |r: f64| r / cfg.gps.rate_hz;
                    corrupt(
                        &mut bytes,
                        per_epoch(cfg.faults.corrupt_per_s),
                        &mut rng_corrupt,
                        &mut summary,
                    );
                    add_overlong(
                        &mut bytes,
                        per_epoch(cfg.faults.overlong_per_s),
                        &mut rng_corrupt,
                        &mut summary,
                    );
                    add_noise(
                        &mut bytes,
                        cfg.faults.noise_bursts_per_s / cfg.gps.rate_hz,
                        &mut rng_noise,
                        &mut summary,
                    );
                    let n = port.write_nonblocking(&bytes);
                    summary.gps_bytes_dropped += (bytes.len() - n) as u64;
                    summary.epochs_sent += 1;
                } else {
                    summary.epochs_unplugged += 1;
                }
            }
        }
        k += 1;
        summary.steps = k;
        summary.sim_time_s = t;
        // Real time: sleep to the step's absolute deadline.
        let deadline = Duration::from_secs_f64(t) + resync;
        let now = start.elapsed();
        if deadline > now {
            std::thread::sleep(deadline - now);
        } else if now - deadline > Duration::from_millis(500) {
            summary.overruns += 1;
            resync += now - deadline;
        }
    };
    motor_stop.store(true, Ordering::Relaxed);
    let motor_result = motor_thread.join();
    summary.final_pose = plant.pose();
    if let Ok(s) = shared.lock() {
        summary.device = s.device.counters;
        summary.motor_lines = s.motor_lines;
        summary.motor_unplugs = s.motor_unplugs;
    }
    result?;
    match motor_result {
        Ok(r) => r?,
        Err(_) => return Err(Error::Thread("the motor thread panicked".into())),
    }
    Ok(summary)
}

/// True pose at `t`, linearly interpolated between the recorded steps (as the GPS model does).
fn interpolate(h: &VecDeque<(f64, Pose2)>, t: f64) -> Pose2 {
    let mut prev = h.front().map_or((0.0, Pose2::default()), |p| *p);
    for &(ti, p) in h {
        if ti >= t {
            let w = if ti > prev.0 {
                (t - prev.0) / (ti - prev.0)
            } else {
                1.0
            };
            let q = prev.1;
            return Pose2 {
                x: q.x + w * (p.x - q.x),
                y: q.y + w * (p.y - q.y),
                theta: if w < 0.5 { q.theta } else { p.theta },
            };
        }
        prev = (ti, p);
    }
    prev.1
}

/// How many events of mean `p` per epoch happen now: `floor(p)` plus one with probability
/// `fract(p)`, at most 100.
fn events(p: f64, rng: &mut Rng) -> u64 {
    if p.is_nan() || p <= 0.0 {
        return 0;
    }
    let mut n = p.floor().min(100.0) as u64;
    if rng.uniform() < p.fract() {
        n += 1;
    }
    n
}

/// Start offsets of the lines in `bytes`.
fn line_starts(bytes: &[u8]) -> Vec<usize> {
    std::iter::once(0)
        .chain(
            bytes
                .iter()
                .enumerate()
                .filter(|(i, &b)| b == b'\n' && i + 1 < bytes.len())
                .map(|(i, _)| i + 1),
        )
        .collect()
}

/// Changes one character between `$` and `*` of up to `p` (mean) sentences, each at most
/// once, to another letter or digit: the XOR checksum then cannot match.
fn corrupt(bytes: &mut [u8], p: f64, rng: &mut Rng, s: &mut Summary) {
    const ALPHABET: &[u8] = b"0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ";
    let mut starts = line_starts(bytes);
    for _ in 0..events(p, rng) {
        if starts.is_empty() {
            break;
        }
        let i = (rng.uniform() * starts.len() as f64) as usize % starts.len();
        let a = starts.swap_remove(i);
        let Some(star) = bytes[a..].iter().position(|&b| b == b'*') else {
            continue;
        };
        if star < 2 {
            continue;
        }
        let at = a + 1 + (rng.uniform() * (star - 1) as f64) as usize % (star - 1);
        let old = bytes[at];
        let mut new = ALPHABET[(rng.next_u64() % ALPHABET.len() as u64) as usize];
        if new == old {
            new = if old == b'0' { b'1' } else { b'0' };
        }
        bytes[at] = new;
        s.corrupted += 1;
    }
}

/// Inserts up to `p` (mean) valid but over-long `$GNTXT` lines (170 characters) at line
/// boundaries: a parser must drop them by length.
fn add_overlong(bytes: &mut Vec<u8>, p: f64, rng: &mut Rng, s: &mut Summary) {
    for _ in 0..events(p, rng) {
        let mut line = String::new();
        let body = format!("GNTXT,01,01,02,{}", "X".repeat(150));
        crate::nmea::writer::write_line(&body, &mut line);
        let starts = line_starts(bytes);
        let at = starts[(rng.uniform() * starts.len() as f64) as usize % starts.len()];
        bytes.splice(at..at, line.into_bytes());
        s.overlong += 1;
    }
}

/// Inserts bursts of 1–64 random bytes at sentence boundaries: `p` bursts per epoch on average.
fn add_noise(bytes: &mut Vec<u8>, p: f64, rng: &mut Rng, s: &mut Summary) {
    for _ in 0..events(p, rng) {
        let boundaries: Vec<usize> = std::iter::once(0)
            .chain(
                bytes
                    .iter()
                    .enumerate()
                    .filter(|(_, &b)| b == b'\n')
                    .map(|(i, _)| i + 1),
            )
            .collect();
        let at = boundaries[(rng.uniform() * boundaries.len() as f64) as usize % boundaries.len()];
        let len = 1 + (rng.uniform() * 64.0) as usize;
        let junk: Vec<u8> = (0..len).map(|_| (rng.next_u64() & 0xff) as u8).collect();
        bytes.splice(at..at, junk);
        s.noise_bursts += 1;
        s.noise_bytes += len as u64;
    }
}

/// One line on stderr per unplug, with the wall time it happened (what a test measures a
/// stop from).
fn report_unplug(port: &str) {
    let unix_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64());
    eprintln!("emulate: {port} port unplugged at unix {unix_s:.6}");
}

/// The motor port: answers the ODrive protocol, unplugs and replugs on schedule.
fn motor_loop(
    port: PtyDevice,
    link: PathBuf,
    shared: &Mutex<Shared>,
    stop: &AtomicBool,
    wiring: &OdriveConfig,
    cpr: f64,
    unplug: &[(f64, f64)],
) -> Result<(), Error> {
    let mut port = Some(port);
    let mut splitter = LineSplitter::new();
    let mut buf = [0u8; 512];
    let mut out = String::new();
    let mut lines: Vec<String> = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        let t = shared
            .lock()
            .map_err(|_| Error::Thread("emulator state poisoned".into()))?
            .t;
        let gone = Faults::in_any(unplug, t);
        if gone && port.is_some() {
            port = None; // closes master and slave: the client sees a hang-up
            let _ = std::fs::remove_file(&link);
            report_unplug("motor");
            splitter.reset_line();
            shared
                .lock()
                .map_err(|_| Error::Thread("emulator state poisoned".into()))?
                .motor_unplugs += 1;
        } else if !gone && port.is_none() {
            port = Some(PtyDevice::create(&link)?);
        }
        let Some(p) = port.as_mut() else {
            std::thread::sleep(Duration::from_millis(5));
            continue;
        };
        let n = p.read(&mut buf, Duration::from_millis(5));
        if n == 0 {
            continue;
        }
        lines.clear();
        splitter.push(&buf[..n], |l| lines.push(l.as_str().to_string()));
        out.clear();
        {
            let mut s = shared
                .lock()
                .map_err(|_| Error::Thread("emulator state poisoned".into()))?;
            let (angle, speed, now) = (s.wheel_angle, s.wheel_speed, s.t);
            let feedback = |axis: usize| {
                let side = if axis == wiring.left_axis as usize {
                    0
                } else {
                    1
                };
                let pos = wiring.motor_turns_per_s(side, angle[side]);
                let pos = (pos * cpr).round() / cpr;
                (pos, wiring.motor_turns_per_s(side, speed[side]))
            };
            for l in &lines {
                s.device.handle(l, now, feedback, &mut out);
            }
            s.motor_lines += lines.len() as u64;
        }
        if !out.is_empty() {
            p.write_nonblocking(out.as_bytes());
        }
    }
    Ok(())
}
