//! The simulated hardware of the hw-io process: plant and sensors behind the same messages a
//! real robot's drivers produce, on the simulated clock.
//!
//! Each control period `k` at `origin + k·dt`: [`Hardware::sense`] samples the encoders and
//! the GPS and reports the true pose; [`Hardware::actuate`] applies the period's command and
//! advances the plant by `dt`. `furrow sim` and `furrow hw-io` both drive it, so their messages
//! are identical.
//!
//! Scripted field conditions (`[[events]]`, [`FieldEvents`]) are evaluated at each period's
//! start from the time and the true pose's projection on the path, and applied before the
//! sensors are sampled: to the receiver (its epochs measured in this period) and to the plant
//! (the step that follows). A receiver reporting no fix (`gnss = "none"`) yields no
//! `GpsFixMsg`, as the serial driver drops a GGA without position; `outage = true` is a silent
//! receiver. The stated σ (`gst_sigma_m`) is `GpsFixMsg::sigma_m`, 0 when the receiver sends no
//! GST.
//!
//! The gyro (`[gyro]`, [`Gyro`]), when enabled, is read with each encoder sample and fills
//! `WheelsMsg::gyro_radps`; it draws from its own generator, so it changes no other message.

use crate::error::Error;
use crate::from_config::{encoder_params, gps_params, plant_params};
use crate::hardware::{Hardware, Sensed};
use crate::plant::DiffDrivePlant;
use crate::sensors::encoder::Encoders;
use crate::sensors::gps::{GpsSensor, QUALITY_NONE};
use crate::sensors::gyro::Gyro;
use furrow_control::field_events::{FieldConditions, FieldEvents, PathProgress};
use furrow_control::geodesy::enu_to_lat_lon;
use furrow_control::geometry::Twist;
use furrow_control::msg::{pose_source, GpsFixMsg, PoseMsg, WheelsMsg};
use furrow_control::node::seconds;
use furrow_control::reference::Path;
use furrow_control::rng::Rng;
use furrow_control::Scenario;
use std::sync::Arc;

/// Plant, encoders and GPS of one simulated robot.
pub struct SimHardware {
    plant: DiffDrivePlant,
    gps: GpsSensor,
    encoders: Encoders,
    rng: Rng,
    gyro: Option<Gyro>,
    events: FieldEvents,
    path: Arc<dyn Path>,
    progress: PathProgress,
    /// The conditions last applied (the base at the start).
    applied: FieldConditions,
    gps_enabled: bool,
    origin: (f64, f64, f64),
    origin_ns: u64,
    dt: f64,
    dt_ns: u64,
    k: u64,
    seq_wheels: u64,
    seq_gps: u64,
}

impl SimHardware {
    /// The scenario's robot at its start pose, at period 0 = `origin_ns`.
    pub fn new(scenario: &Scenario, origin_ns: u64) -> Result<Self, Error> {
        let cfg = &scenario.config;
        let start = cfg.start.pose();
        let dt = cfg.sim.control_period_s;
        let events = FieldEvents::of(scenario);
        Ok(SimHardware {
            plant: DiffDrivePlant::new(plant_params(cfg), start)?,
            gps: GpsSensor::with_max_latency(
                gps_params(cfg),
                crate::field::max_gps_latency_s(cfg),
            )?,
            encoders: Encoders::new(encoder_params(cfg), cfg.robot.wheel_radius_m)?,
            rng: Rng::new(cfg.sim.seed),
            gyro: if cfg.gyro.enabled {
                Some(Gyro::new(&cfg.gyro, cfg.sim.seed)?)
            } else {
                None
            },
            applied: events.base(),
            events,
            path: Arc::clone(&scenario.path),
            progress: PathProgress::default(),
            gps_enabled: cfg.gps.enabled,
            origin: (
                cfg.gps.origin_lat_deg,
                cfg.gps.origin_lon_deg,
                cfg.gps.origin_alt_m,
            ),
            origin_ns,
            dt,
            dt_ns: cfg.sim.period_ns(),
            k: 0,
            seq_wheels: 0,
            seq_gps: 0,
        })
    }

    /// The current period.
    pub fn period(&self) -> u64 {
        self.k
    }

    /// Start of the current period (ns).
    pub fn now_ns(&self) -> u64 {
        self.origin_ns + self.k * self.dt_ns
    }

    /// The plant (for tests and fault injection).
    pub fn plant(&self) -> &DiffDrivePlant {
        &self.plant
    }

    /// The field conditions applied now.
    pub fn conditions(&self) -> FieldConditions {
        self.applied
    }

    /// Evaluates the field events at `t` and applies what changed to receiver and plant.
    fn apply_events(&mut self, t: f64) -> Result<(), Error> {
        if self.events.is_empty() {
            return Ok(());
        }
        let s = if self.events.needs_path() {
            let p = self.plant.pose();
            self.progress.update(self.path.as_ref(), p.x, p.y)
        } else {
            0.0
        };
        let c = self.events.conditions(t, s);
        if c == self.applied {
            return Ok(());
        }
        crate::field::apply(&c, &mut self.gps, &mut self.plant)?;
        self.applied = c;
        Ok(())
    }

    /// Samples the sensors at the start of the current period: valid on the simulated clock,
    /// published at `publish_ns` (the run's clock: the same instant in lockstep).
    fn sample(&mut self, publish_ns: u64) -> Sensed {
        let ns = self.now_ns();
        let t = seconds(ns, self.origin_ns);
        // A validated config's values are within every setter's range; were one refused,
        // `applied` stays as it was and the change is retried next period.
        let _ = self.apply_events(t);
        let truth_pose = self.plant.pose();
        let tw = self.plant.twist();
        let gyro = &mut self.gyro;
        let stamp = |t: f64| self.origin_ns + (t.max(0.0) * 1e9).round() as u64;
        let wheels = self.encoders.tick(t, self.plant.wheel_angles()).map(|w| {
            let gyro_radps = gyro
                .as_mut()
                .map_or(0.0, |g| g.sample(t, truth_pose.theta, tw.omega));
            let m = WheelsMsg {
                seq: self.seq_wheels,
                valid_ns: stamp(w.t),
                publish_ns,
                left_mps: w.left_speed_mps,
                right_mps: w.right_speed_mps,
                left_ticks: w.left_ticks,
                right_ticks: w.right_ticks,
                gyro_radps,
                has_gyro: gyro.is_some(),
            };
            self.seq_wheels += 1;
            m
        });
        let gps = if self.gps_enabled {
            let fix = self.gps.tick(t, truth_pose, &mut self.rng);
            // No position: the driver publishes nothing for such an epoch.
            fix.filter(|f| f.quality != QUALITY_NONE).map(|f| {
                let (lat, lon) = enu_to_lat_lon(self.origin.0, self.origin.1, f.east, f.north);
                let m = GpsFixMsg {
                    seq: self.seq_gps,
                    valid_ns: stamp(f.valid_t),
                    publish_ns,
                    east: f.east,
                    north: f.north,
                    latitude_deg: lat,
                    longitude_deg: lon,
                    altitude_m: self.origin.2,
                    sigma_m: f.sigma_m,
                    course_rad: if f.course_rad.is_finite() {
                        f.course_rad
                    } else {
                        0.0
                    },
                    speed_mps: if f.speed_mps.is_finite() {
                        f.speed_mps
                    } else {
                        0.0
                    },
                    quality: f.quality as u32,
                    // A single-antenna receiver: no true heading.
                    heading_rad: 0.0,
                    has_heading: false,
                };
                self.seq_gps += 1;
                m
            })
        } else {
            None
        };
        let truth = PoseMsg {
            seq: self.k,
            valid_ns: ns,
            publish_ns,
            x: truth_pose.x,
            y: truth_pose.y,
            theta: truth_pose.theta,
            v: tw.v,
            omega: tw.omega,
            source: pose_source::TRUTH,
            ..Default::default()
        };
        Sensed {
            truth: Some(truth),
            wheels,
            gps,
        }
    }
}

impl Hardware for SimHardware {
    fn simulated(&self) -> bool {
        true
    }

    /// The sensors of the current period, valid on the simulated clock and published at
    /// `now_ns`.
    fn sense(&mut self, now_ns: u64) -> Sensed {
        self.sample(now_ns)
    }

    /// Applies the period's command and advances the plant to the next period; the command
    /// watchdog's ramp is the stop.
    fn actuate(&mut self, cmd: Twist, _stopped: bool) {
        self.plant.step(cmd, self.dt);
        self.k += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use furrow_control::angle::wrap;

    /// A 100 m row at 1 m/s, wet ground, 5 Hz RTK with 0.05 s latency, 100 Hz control, and
    /// the extra TOML.
    fn hw(extra: &str) -> SimHardware {
        let text = format!(
            r#"
[robot]
name = "r"
track_width_m = 0.6
wheel_radius_m = 0.2
[sim]
duration_s = 20
control_period_s = 0.01
seed = 5
[controller]
kind = "smc"
[reference]
kind = "line"
timing = "path"
speed_mps = 1.0
a_m = [0.0, 0.0]
b_m = [100.0, 0.0]
[start]
x_m = 0.0
y_m = 0.0
theta_deg = 0
[plant]
ground = "wet"
[gps]
noise_sigma_m = 0.01
latency_s = 0.05
{extra}
"#
        );
        let s = Scenario::from_str(&text, "t.toml", std::path::Path::new("."), &[]).unwrap();
        SimHardware::new(&s, 0).unwrap()
    }

    /// Drives `n` periods with a gentle left turn, returning what was sensed.
    fn drive(h: &mut SimHardware, n: usize) -> Vec<Sensed> {
        (0..n)
            .map(|_| {
                let s = h.sense(h.now_ns());
                h.actuate(Twist { v: 1.0, omega: 0.2 }, false);
                s
            })
            .collect()
    }

    #[test]
    fn the_gyro_reads_the_mean_yaw_rate_plus_bias_and_changes_no_other_message() {
        let (sigma, bias, n) = (0.01, 0.003, 2000);
        let plain = drive(&mut hw(""), n);
        let gyro = drive(
            &mut hw(&format!(
                "[gyro]\nenabled = true\nnoise_sigma_radps = {sigma}\nbias_radps = {bias}\n"
            )),
            n,
        );
        let mut err = Vec::new();
        for k in 0..n {
            let (a, b) = (&plain[k], &gyro[k]);
            assert_eq!(a.gps, b.gps, "period {k}");
            assert_eq!(a.truth, b.truth, "period {k}");
            let (wa, wb) = (a.wheels.unwrap(), b.wheels.unwrap());
            assert!(!wa.has_gyro && wb.has_gyro);
            assert_eq!(
                WheelsMsg {
                    gyro_radps: 0.0,
                    has_gyro: false,
                    ..wb
                },
                wa
            );
            if k > 0 {
                // The true mean rate over the period, from consecutive true headings.
                let (t0, t1) = (plain[k - 1].truth.unwrap(), a.truth.unwrap());
                err.push(wb.gyro_radps - wrap(t1.theta - t0.theta) / 0.01);
            }
        }
        // n − 1 draws of N(bias, σ²): mean within 4σ/√n, std within 4σ/√(2n) of σ.
        let m = err.len() as f64;
        let mean = err.iter().sum::<f64>() / m;
        let std = (err.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
        assert!((mean - bias).abs() < 4.0 * sigma / m.sqrt(), "mean {mean}");
        assert!(
            (std - sigma).abs() < 4.0 * sigma / (2.0 * m).sqrt(),
            "std {std}"
        );
    }

    #[test]
    fn events_set_the_fix_quality_the_stated_sigma_silence_and_the_slip() {
        let mut h = hw(r#"
[[events]]
at_s = 4
duration_s = 4
gnss = "rtk_float"
gst_sigma_m = 0.2
[[events]]
at_s = 10
duration_s = 2
gnss = "none"
[[events]]
at_s = 14
duration_s = 2
outage = true
[[events]]
from_m = 3
to_m = 5
slip_scale = 3.0
"#);
        let mut slips = Vec::new();
        let sensed: Vec<Sensed> = (0..2000)
            .map(|_| {
                let s = h.sense(h.now_ns());
                slips.push((s.truth.unwrap(), h.plant().params().slip_ratio_left));
                h.actuate(Twist { v: 1.0, omega: 0.0 }, false);
                s
            })
            .collect();
        let fixes: Vec<GpsFixMsg> = sensed.iter().filter_map(|s| s.gps).collect();
        let epoch = |f: &GpsFixMsg| f.valid_ns as f64 * 1e-9;
        for f in &fixes {
            let e = epoch(f);
            // An epoch's conditions are those of the period that measured it (its own, at 5 Hz
            // on a 100 Hz clock).
            let (q, s) = if (4.0..8.0).contains(&(e + 1e-9)) {
                (5, 0.2)
            } else {
                (4, 0.01)
            };
            assert_eq!((f.quality, f.sigma_m), (q, s), "epoch {e}");
            // No position (10–12 s) and silence (14–16 s): nothing published.
            assert!(
                !(10.0..12.0).contains(&(e + 1e-9)) && !(14.0..16.0).contains(&(e + 1e-9)),
                "epoch {e}"
            );
        }
        // Epochs 0, 0.2, …, 19.8 s, the last delivered at 19.85 s: 100, less 10 + 10 withheld.
        assert_eq!(fixes.len(), 100 - 20);
        // The slip in effect while the true pose's projection (x on this row) is in [3, 5).
        for (p, s) in slips {
            let want = if (3.0..5.0).contains(&p.x) {
                0.15
            } else {
                0.05
            };
            assert!((s - want).abs() < 1e-15, "x {} slip {s}", p.x);
        }
    }
}
