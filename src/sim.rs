//! `furrow sim`: controller, reference, estimator and plant in one thread, lockstep, at full
//! speed, writing the MCAP log and the summary.

use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::path::Path;

use furrow_analysis::summary::{summarize, RunInfo, Sample, Summary};
use furrow_hw_io::from_config::{encoder_params, gps_params, plant_params};
use furrow_hw_io::plant::DiffDrivePlant;
use furrow_hw_io::sensors::encoder::Encoders;
use furrow_hw_io::sensors::gps::GpsSensor;
use furrow_runtime::config::{self, Config, EstimatorKind};
use furrow_runtime::controller::{ControlInput, Controller};
use furrow_runtime::estimator::GpsOdometry;
use furrow_runtime::geodesy::enu_to_lat_lon;
use furrow_runtime::geometry::{Pose2, Twist};
use furrow_runtime::kinematics::{tracking_error, wheel_speeds};
use furrow_runtime::msg::{
    pose_source, topic, CommandMsg, GpsFixMsg, PoseMsg, ReferenceMsg, TrackingErrorMsg, WheelsMsg,
};
use furrow_runtime::reference::cross_track;
use furrow_runtime::rng::Rng;

use crate::mcap_log::{Channel, LogWriter};
use crate::views;

/// `furrow sim CONFIG --out DIR [--set k=v]...`.
pub fn run_command(
    config_path: &Path,
    out: &Path,
    overrides: &[String],
    quiet: bool,
) -> Result<()> {
    let cfg = config::load(config_path, overrides)?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    let log_path = out.join("run.mcap");
    let mut log = LogWriter::create(&log_path, cfg.log.compress)?;
    let summary =
        simulate(&cfg, Some(&mut log)).with_context(|| format!("{}", config_path.display()));
    // Finish the log whatever happened, so what was written stays readable.
    let finished = log
        .finish()
        .with_context(|| format!("cannot finish {}", log_path.display()));
    let summary = summary?;
    finished?;
    let json = serde_json::to_string_pretty(&summary)? + "\n";
    let summary_path = out.join("summary.json");
    std::fs::write(&summary_path, json)
        .with_context(|| format!("cannot write {}", summary_path.display()))?;
    if !quiet {
        print_summary(&summary, out);
    }
    Ok(())
}

fn print_summary(s: &Summary, out: &Path) {
    println!(
        "{} on {} ({} timing): {:.1} s, {} steps",
        s.controller, s.reference, s.timing, s.duration_s, s.steps
    );
    println!(
        "  after {:.1} s: cross-track |e| p95 {:.4} m, max {:.4} m; position error max {:.4} m; heading p95 {:.4} rad",
        s.settle_s, s.cross_track_error_m.p95, s.cross_track_error_m.max, s.position_error_m.max, s.heading_error_rad.p95
    );
    println!(
        "  final x_e {:+.4} m, y_e {:+.4} m, theta_e {:+.4} rad; commands saturated {:.1} % of the time",
        s.final_error.x_e,
        s.final_error.y_e,
        s.final_error.theta_e,
        100.0 * s.command.saturated_fraction
    );
    println!(
        "  wrote {}/run.mcap and {}/summary.json",
        out.display(),
        out.display()
    );
}

/// The log's channels.
struct Channels {
    pose: Channel,
    truth: Channel,
    reference: Channel,
    command: Channel,
    wheels: Channel,
    gps: Channel,
    error: Channel,
    views: Option<ViewChannels>,
}

struct ViewChannels {
    robot: Channel,
    truth: Channel,
    reference: Channel,
    gps: Channel,
    path: Channel,
}

impl Channels {
    fn open<W: Write + Seek>(log: &mut LogWriter<W>, views: bool) -> Result<Self> {
        Ok(Channels {
            pose: log.channel::<PoseMsg>(topic::POSE)?,
            truth: log.channel::<PoseMsg>(topic::POSE_TRUTH)?,
            reference: log.channel::<ReferenceMsg>(topic::REFERENCE)?,
            command: log.channel::<CommandMsg>(topic::COMMAND)?,
            wheels: log.channel::<WheelsMsg>(topic::WHEELS)?,
            gps: log.channel::<GpsFixMsg>(topic::GPS)?,
            error: log.channel::<TrackingErrorMsg>(topic::TRACKING_ERROR)?,
            views: if views {
                Some(ViewChannels {
                    robot: log.channel::<foxglove::schemas::PoseInFrame>(topic::VIEW_ROBOT)?,
                    truth: log
                        .channel::<foxglove::schemas::PoseInFrame>(topic::VIEW_ROBOT_TRUTH)?,
                    reference: log
                        .channel::<foxglove::schemas::PoseInFrame>(topic::VIEW_REFERENCE)?,
                    gps: log.channel::<foxglove::schemas::LocationFix>(topic::VIEW_GPS)?,
                    path: log.channel::<foxglove::schemas::SceneUpdate>(topic::VIEW_PATH)?,
                })
            } else {
                None
            },
        })
    }
}

/// The start pose of a config.
pub fn start_pose(cfg: &Config) -> Pose2 {
    Pose2 {
        x: cfg.start.x_m,
        y: cfg.start.y_m,
        theta: cfg.start.theta_deg.to_radians(),
    }
}

enum Estimator {
    Truth,
    GpsOdometry(GpsOdometry),
}

/// Runs the scenario; logs every message when `log` is given. Returns the summary, computed
/// from the true pose against the reference.
pub fn simulate<W: Write + Seek>(
    cfg: &Config,
    mut log: Option<&mut LogWriter<W>>,
) -> Result<Summary> {
    let dt = cfg.sim.control_period_s;
    let dt_ns = (dt * 1e9).round() as u64;
    let epoch_ns = cfg.sim.epoch_unix_s.saturating_mul(1_000_000_000);
    let steps = cfg.steps();
    let start = start_pose(cfg);
    let b = cfg.robot.track_width_m;

    let mut plant = DiffDrivePlant::new(plant_params(cfg), start).map_err(anyhow::Error::msg)?;
    let gp = &cfg.gps;
    let mut gps = GpsSensor::new(gps_params(cfg)).map_err(anyhow::Error::msg)?;
    let enc = encoder_params(cfg);
    let enc_rate = enc.rate_hz;
    let mut encoders = Encoders::new(enc, cfg.robot.wheel_radius_m).map_err(anyhow::Error::msg)?;
    let mut rng = Rng::new(cfg.sim.seed);
    let mut reference =
        furrow_runtime::reference::build_generator(&cfg.reference).map_err(anyhow::Error::msg)?;
    let mut controller = cfg.build_controller().map_err(anyhow::Error::msg)?;
    let limits = cfg.limits();
    let mut estimator = match cfg.estimator.kind {
        EstimatorKind::Truth => Estimator::Truth,
        EstimatorKind::GpsOdometry => Estimator::GpsOdometry(GpsOdometry::new(
            start,
            b,
            cfg.estimator.position_gain,
            cfg.estimator.heading_gain,
        )),
    };

    let mut ch = match log.as_deref_mut() {
        Some(l) => {
            l.metadata(
                "furrow.config",
                BTreeMap::from([("config.toml".to_string(), cfg.to_toml())]),
            )?;
            l.metadata(
                "furrow.run",
                BTreeMap::from([
                    (
                        "furrow_version".to_string(),
                        env!("CARGO_PKG_VERSION").to_string(),
                    ),
                    ("robot".to_string(), cfg.robot.name.clone()),
                    (
                        "controller".to_string(),
                        cfg.controller.kind.name().to_string(),
                    ),
                    ("clock".to_string(), "lockstep".to_string()),
                ]),
            )?;
            let ch = Channels::open(l, cfg.log.views)?;
            Some(ch)
        }
        None => None,
    };
    if let (Some(l), Some(ch)) = (log.as_deref_mut(), ch.as_mut()) {
        if let Some(v) = ch.views.as_mut() {
            let path = reference.path();
            let scene = views::path_scene(path, 0.0, path.length(), epoch_ns);
            l.write(&mut v.path, epoch_ns, epoch_ns, &scene)?;
        }
    }
    // Views at 50 Hz at most: enough for the 3D panel, a fraction of the log.
    let view_every = ((0.02 / dt).round() as u64).max(1);

    let mut samples = Vec::with_capacity(steps as usize);
    let mut prev_cmd = Twist::default();
    let mut truth_s: Option<f64> = None;
    let mut last_wheel_t: Option<f64> = None;
    let (mut seq_pose, mut seq_wheels, mut seq_gps) = (0u64, 0u64, 0u64);

    for k in 0..steps {
        let t = k as f64 * dt;
        let ns = epoch_ns + k * dt_ns;
        let truth = plant.pose();
        let truth_twist = plant.twist();

        // Sensors, then the estimate they give.
        if let Some(w) = encoders.tick(t, plant.wheel_angles()) {
            let period = last_wheel_t.map_or(1.0 / enc_rate, |t0| w.t - t0);
            last_wheel_t = Some(w.t);
            if let Estimator::GpsOdometry(e) = &mut estimator {
                e.predict(t, w.left_speed_mps, w.right_speed_mps, period);
            }
            let wns = epoch_ns + (w.t * 1e9).round() as u64;
            let mut m = WheelsMsg {
                left_mps: w.left_speed_mps,
                right_mps: w.right_speed_mps,
                left_ticks: w.left_ticks,
                right_ticks: w.right_ticks,
                ..Default::default()
            };
            use furrow_runtime::msg::Stamped;
            m.stamp(seq_wheels, wns, ns);
            seq_wheels += 1;
            if let (Some(l), Some(ch)) = (log.as_deref_mut(), ch.as_mut()) {
                l.write(&mut ch.wheels, ns, ns, &m)?;
            }
        }
        if gp.enabled {
            if let Some(fix) = gps.tick(t, truth, &mut rng) {
                if let Estimator::GpsOdometry(e) = &mut estimator {
                    e.correct(fix.valid_t, fix.east, fix.north);
                }
                let (lat, lon) =
                    enu_to_lat_lon(gp.origin_lat_deg, gp.origin_lon_deg, fix.east, fix.north);
                let fns = epoch_ns + (fix.valid_t.max(0.0) * 1e9).round() as u64;
                let m = GpsFixMsg {
                    seq: seq_gps,
                    valid_ns: fns,
                    publish_ns: ns,
                    east: fix.east,
                    north: fix.north,
                    latitude_deg: lat,
                    longitude_deg: lon,
                    altitude_m: gp.origin_alt_m,
                    sigma_m: fix.sigma_m,
                    course_rad: if fix.course_rad.is_finite() {
                        fix.course_rad
                    } else {
                        0.0
                    },
                    speed_mps: fix.speed_mps,
                    quality: fix.quality as u32,
                };
                seq_gps += 1;
                if let (Some(l), Some(ch)) = (log.as_deref_mut(), ch.as_mut()) {
                    l.write(&mut ch.gps, ns, ns, &m)?;
                    if let Some(v) = ch.views.as_mut() {
                        l.write(&mut v.gps, ns, ns, &views::location_fix(&m))?;
                    }
                }
            }
        }
        let (pose, v_est, w_est, source) = match &estimator {
            Estimator::Truth => (truth, truth_twist.v, truth_twist.omega, pose_source::TRUTH),
            Estimator::GpsOdometry(e) => {
                let (v, w) = e.twist();
                (e.pose(), v, w, pose_source::GPS_ODOMETRY)
            }
        };

        // Reference, error, law, limits.
        let r = reference.sample(t, pose);
        let e = tracking_error(pose, r.pose);
        let path_s = reference.robot_s();
        let path = reference.path();
        let ct = cross_track(path, pose.x, pose.y, path_s);
        let input = ControlInput {
            pose,
            reference: r,
            error: e,
            path,
            path_s,
            cross_track: ct,
            dt,
        };
        let requested = controller.step(&input);
        // A law that returns NaN (it should not) commands a stop, never NaN wheels.
        let requested = if requested.v.is_finite() && requested.omega.is_finite() {
            requested
        } else {
            Twist::default()
        };
        let (cmd, saturated) = limits.apply(requested, prev_cmd, dt);
        prev_cmd = cmd;

        // The truth the summary is about: the true pose against the same reference.
        let te = tracking_error(truth, r.pose);
        let ts = path.project(truth.x, truth.y, truth_s);
        truth_s = Some(ts);
        let tct = cross_track(path, truth.x, truth.y, ts);
        samples.push(Sample {
            t,
            x_e: te.x_e,
            y_e: te.y_e,
            theta_e: te.theta_e,
            cross_track: tct,
            v: cmd.v,
            omega: cmd.omega,
            saturated,
        });

        if let (Some(l), Some(ch)) = (log.as_deref_mut(), ch.as_mut()) {
            let pose_msg = PoseMsg {
                seq: seq_pose,
                valid_ns: ns,
                publish_ns: ns,
                x: pose.x,
                y: pose.y,
                theta: pose.theta,
                v: v_est,
                omega: w_est,
                source,
                ..Default::default()
            };
            let truth_msg = PoseMsg {
                x: truth.x,
                y: truth.y,
                theta: truth.theta,
                v: truth_twist.v,
                omega: truth_twist.omega,
                source: pose_source::TRUTH,
                ..pose_msg
            };
            let ref_msg = ReferenceMsg {
                seq: k,
                valid_ns: ns,
                publish_ns: ns,
                x: r.pose.x,
                y: r.pose.y,
                theta: r.pose.theta,
                v: r.v,
                omega: r.omega,
                s: r.s,
                curvature: r.curvature,
            };
            let (vl, vr) = wheel_speeds(cmd, b);
            let cmd_msg = CommandMsg {
                seq: k,
                valid_ns: ns,
                publish_ns: ns,
                v: cmd.v,
                omega: cmd.omega,
                v_left: vl,
                v_right: vr,
                v_requested: requested.v,
                omega_requested: requested.omega,
                saturated,
            };
            let err_msg = TrackingErrorMsg {
                seq: k,
                valid_ns: ns,
                publish_ns: ns,
                x_e: e.x_e,
                y_e: e.y_e,
                theta_e: e.theta_e,
                position_error: e.x_e.hypot(e.y_e),
                cross_track: ct,
                path_s,
            };
            l.write(&mut ch.truth, ns, ns, &truth_msg)?;
            l.write(&mut ch.pose, ns, ns, &pose_msg)?;
            l.write(&mut ch.reference, ns, ns, &ref_msg)?;
            l.write(&mut ch.error, ns, ns, &err_msg)?;
            l.write(&mut ch.command, ns, ns, &cmd_msg)?;
            if let Some(v) = ch.views.as_mut() {
                if k % view_every == 0 {
                    l.write(&mut v.robot, ns, ns, &views::pose_in_frame(&pose_msg))?;
                    l.write(&mut v.truth, ns, ns, &views::pose_in_frame(&truth_msg))?;
                    l.write(
                        &mut v.reference,
                        ns,
                        ns,
                        &views::reference_in_frame(&ref_msg),
                    )?;
                }
            }
        }
        seq_pose += 1;
        plant.step(cmd, dt);
    }

    let info = RunInfo {
        robot: cfg.robot.name.clone(),
        controller: cfg.controller.kind.name().to_string(),
        reference: format!("{:?}", cfg.reference.kind).to_lowercase(),
        timing: format!("{:?}", cfg.reference.timing).to_lowercase(),
        error_source: "truth".to_string(),
        duration_s: steps as f64 * dt,
        settle_s: cfg.metrics.settle_s,
    };
    Ok(summarize(&info, &samples))
}
