//! The simulated hardware of the hw-io process: plant and sensors behind the same messages a
//! real robot's drivers produce, on the simulated clock.
//!
//! Each control period `k` at `origin + k·dt`: [`Hardware::sense`] samples the encoders and
//! the GPS and reports the true pose; [`Hardware::actuate`] applies the period's command and
//! advances the plant by `dt`. `furrow sim` and `furrow hw-io` both drive it, so their messages
//! are identical.

use crate::error::Error;
use crate::from_config::{encoder_params, gps_params, plant_params};
use crate::hardware::{Hardware, Sensed};
use crate::plant::DiffDrivePlant;
use crate::sensors::encoder::Encoders;
use crate::sensors::gps::GpsSensor;
use furrow_control::config::Config;
use furrow_control::geodesy::enu_to_lat_lon;
use furrow_control::geometry::Twist;
use furrow_control::msg::{pose_source, GpsFixMsg, PoseMsg, WheelsMsg};
use furrow_control::node::seconds;
use furrow_control::rng::Rng;

/// Plant, encoders and GPS of one simulated robot.
pub struct SimHardware {
    plant: DiffDrivePlant,
    gps: GpsSensor,
    encoders: Encoders,
    rng: Rng,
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
    /// The configured robot at its start pose, at period 0 = `origin_ns`.
    pub fn new(cfg: &Config, origin_ns: u64) -> Result<Self, Error> {
        let start = cfg.start.pose();
        let dt = cfg.sim.control_period_s;
        Ok(SimHardware {
            plant: DiffDrivePlant::new(plant_params(cfg), start)?,
            gps: GpsSensor::new(gps_params(cfg))?,
            encoders: Encoders::new(encoder_params(cfg), cfg.robot.wheel_radius_m)?,
            rng: Rng::new(cfg.sim.seed),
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

    /// Samples the sensors at the start of the current period: valid on the simulated clock,
    /// published at `publish_ns` (the run's clock: the same instant in lockstep).
    fn sample(&mut self, publish_ns: u64) -> Sensed {
        let ns = self.now_ns();
        let t = seconds(ns, self.origin_ns);
        let truth_pose = self.plant.pose();
        let tw = self.plant.twist();
        let stamp = |t: f64| self.origin_ns + (t.max(0.0) * 1e9).round() as u64;
        let wheels = self.encoders.tick(t, self.plant.wheel_angles()).map(|w| {
            let m = WheelsMsg {
                seq: self.seq_wheels,
                valid_ns: stamp(w.t),
                publish_ns,
                left_mps: w.left_speed_mps,
                right_mps: w.right_speed_mps,
                left_ticks: w.left_ticks,
                right_ticks: w.right_ticks,
                ..Default::default()
            };
            self.seq_wheels += 1;
            m
        });
        let gps = if self.gps_enabled {
            self.gps.tick(t, truth_pose, &mut self.rng).map(|f| {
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
