//! What one control period produced, written to the MCAP log and folded into the summary.
//!
//! `furrow sim` and the logger process both go through [`Recorder`], so the two logs and the
//! two summaries are made by the same code from the same messages.
//!
//! With `[[events]]` on the simulator the log also has `/events` ([`FieldEventMsg`]): the
//! recorder evaluates the same [`FieldEvents`] as the simulated hardware, from the true pose
//! of each period (its projection on the path is the summary's), and writes a record at the
//! first period and whenever the conditions change. Real hardware has no truth, and no
//! scripted field: no `/events` there.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::sync::Arc;

use furrow_control::clock::ClockMode;
use furrow_control::config::HwKind;
use furrow_control::field_events::{FieldConditions, FieldEvents};
use furrow_control::geometry::Pose2;
use furrow_control::kinematics::tracking_error;
use furrow_control::msg::{
    topic, CommandMsg, CommandSourceMsg, DeviceStatusMsg, FieldEventMsg, GpsFixMsg, LatencyMsg,
    ParamMsg, PoseMsg, ReferenceMsg, StatusMsg, TrackingErrorMsg, WheelsMsg,
};
use furrow_control::node::seconds;
use furrow_control::reference::{cross_track, Path};
use furrow_control::Scenario;

use crate::error::Error;
use crate::records;
use crate::summary::{summarize, ParamChanged, RunInfo, Sample, TrackingSummary};
use crate::views;
use crate::writer::{Channel, LogWriter};

type Result<T> = std::result::Result<T, Error>;

/// The messages of one control period.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    pub wheels: Option<WheelsMsg>,
    pub gps: Option<GpsFixMsg>,
    /// The simulator's true pose; `None` on real hardware.
    pub truth: Option<PoseMsg>,
    pub pose: PoseMsg,
    pub reference: ReferenceMsg,
    pub error: TrackingErrorMsg,
    pub command: CommandMsg,
}

/// The log's channels, added in a fixed order so every writer produces the same file layout.
struct Channels {
    pose: Channel,
    truth: Option<Channel>,
    reference: Channel,
    command: Channel,
    wheels: Channel,
    gps: Channel,
    error: Channel,
    views: Option<ViewChannels>,
    /// Real-time runs only: hw-io's applied command and latencies, and every process's status.
    latency: Option<Channel>,
    status: Option<Channel>,
    /// Real hardware only: device counters.
    devices: Option<Channel>,
    /// Simulator with `[[events]]` only: the field conditions.
    events: Option<EventChannel>,
    /// Added with the first parameter change, so a run without one keeps its channels.
    params: Option<Channel>,
    /// Teleop's commands and source switches (from the ROS 2 bridge), added with the first.
    teleop: Option<Channel>,
    source: Option<Channel>,
}

/// The `/events` channel and the conditions last written.
struct EventChannel {
    channel: Channel,
    events: FieldEvents,
    last: Option<FieldConditions>,
    seq: u64,
}

struct ViewChannels {
    robot: Channel,
    truth: Option<Channel>,
    reference: Channel,
    gps: Channel,
}

/// Builds the summary from the true pose against the reference, period by period (on real
/// hardware, which has no truth, from the estimated pose: `error_source = "estimate"`).
pub struct SummaryRecorder {
    path: Arc<dyn Path>,
    truth_s: Option<f64>,
    origin_ns: u64,
    samples: Vec<Sample>,
    info: RunInfo,
    dt: f64,
    /// The reference's nominal speed, against which a slowed reference is told.
    nominal_speed: f64,
    /// Periods on a reference slowed for the wheel limits.
    slowed_steps: u64,
    /// Periods whose command kept ω and gave up speed.
    given_up_steps: u64,
    /// The true pose's first projection.
    first_s: Option<f64>,
    param_changes: Vec<ParamChanged>,
}

impl SummaryRecorder {
    pub fn new(scenario: &Scenario, origin_ns: u64) -> Self {
        let cfg = &scenario.config;
        let steps = cfg.steps() as usize;
        SummaryRecorder {
            path: Arc::clone(&scenario.path),
            truth_s: None,
            origin_ns,
            samples: Vec::with_capacity(steps),
            info: RunInfo::of(
                cfg,
                match cfg.hw.kind {
                    HwKind::Sim => "truth",
                    HwKind::Serial => "estimate",
                },
                0.0,
                cfg.metrics.settle_s,
            ),
            dt: cfg.sim.control_period_s,
            nominal_speed: cfg.reference.speed_mps,
            slowed_steps: 0,
            given_up_steps: 0,
            first_s: None,
            param_changes: Vec::new(),
        }
    }

    /// Folds in one period.
    pub fn record(&mut self, truth: &PoseMsg, r: &ReferenceMsg, cmd: &CommandMsg) {
        let te = tracking_error(
            Pose2 {
                x: truth.x,
                y: truth.y,
                theta: truth.theta,
            },
            Pose2 {
                x: r.x,
                y: r.y,
                theta: r.theta,
            },
        );
        let ts = self.path.project(truth.x, truth.y, self.truth_s);
        self.truth_s = Some(ts);
        self.samples.push(Sample {
            t: seconds(truth.valid_ns, self.origin_ns),
            x_e: te.x_e,
            y_e: te.y_e,
            theta_e: te.theta_e,
            cross_track: cross_track(self.path.as_ref(), truth.x, truth.y, ts),
            v: cmd.v,
            omega: cmd.omega,
            saturated: cmd.saturated,
        });
        self.slowed_steps += u64::from(r.is_slowed(self.nominal_speed));
        self.given_up_steps += u64::from(cmd.speed_given_up());
        self.first_s.get_or_insert(ts);
    }

    /// A parameter change the controller applied.
    pub fn param(&mut self, m: &ParamMsg) {
        self.param_changes.push(ParamChanged::of(m, self.origin_ns));
    }

    /// The summary of the periods recorded.
    pub fn finish(mut self) -> TrackingSummary {
        self.info.duration_s = self.samples.len() as f64 * self.dt;
        let mut s = summarize(&self.info, &self.samples);
        s.command.reference_slowed_s = Some(self.slowed_steps as f64 * self.dt);
        s.command.speed_given_up_s = Some(self.given_up_steps as f64 * self.dt);
        s.path_progress_m = Some(match (self.first_s, self.truth_s) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        });
        s.param_changes = self.param_changes;
        s
    }
}

/// Writes periods to the log (optional) and the summary.
pub struct Recorder<W: Write + Seek> {
    log: Option<(LogWriter<W>, Channels)>,
    view_every: u64,
    summary: SummaryRecorder,
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts recording a run of `cfg`: metadata, channels and the path view first.
    pub fn start(
        scenario: &Scenario,
        log: Option<LogWriter<W>>,
        origin_ns: u64,
        clock: ClockMode,
    ) -> Result<Self> {
        let cfg = &scenario.config;
        let summary = SummaryRecorder::new(scenario, origin_ns);
        let realtime = clock == ClockMode::Realtime;
        let log = match log {
            None => None,
            Some(mut l) => {
                l.metadata(
                    records::CONFIG,
                    BTreeMap::from([(records::CONFIG_KEY.to_string(), cfg.to_toml())]),
                )?;
                l.metadata(
                    records::RUN,
                    BTreeMap::from([
                        (
                            records::run::VERSION.to_string(),
                            env!("CARGO_PKG_VERSION").to_string(),
                        ),
                        (records::run::ROBOT.to_string(), cfg.robot.name.clone()),
                        (
                            records::run::CONTROLLER.to_string(),
                            cfg.controller.kind.name().to_string(),
                        ),
                        (records::run::CLOCK.to_string(), clock.name().to_string()),
                    ]),
                )?;
                let sim = cfg.hw.kind == HwKind::Sim;
                let mut ch = Channels {
                    pose: l.channel::<PoseMsg>(topic::POSE)?,
                    truth: if sim {
                        Some(l.channel::<PoseMsg>(topic::POSE_TRUTH)?)
                    } else {
                        None
                    },
                    reference: l.channel::<ReferenceMsg>(topic::REFERENCE)?,
                    command: l.channel::<CommandMsg>(topic::COMMAND)?,
                    wheels: l.channel::<WheelsMsg>(topic::WHEELS)?,
                    gps: l.channel::<GpsFixMsg>(topic::GPS)?,
                    error: l.channel::<TrackingErrorMsg>(topic::TRACKING_ERROR)?,
                    views: None,
                    latency: if realtime {
                        Some(l.channel::<LatencyMsg>(topic::LATENCY)?)
                    } else {
                        None
                    },
                    status: if realtime {
                        Some(l.channel::<StatusMsg>(topic::STATUS)?)
                    } else {
                        None
                    },
                    devices: if sim {
                        None
                    } else {
                        Some(l.channel::<DeviceStatusMsg>(topic::DEVICES)?)
                    },
                    events: if sim && !cfg.events.is_empty() {
                        Some(EventChannel {
                            channel: l.channel::<FieldEventMsg>(topic::EVENTS)?,
                            events: FieldEvents::of(scenario),
                            last: None,
                            seq: 0,
                        })
                    } else {
                        None
                    },
                    params: None,
                    teleop: None,
                    source: None,
                };
                if cfg.log.views {
                    use foxglove::schemas::{LocationFix, PoseInFrame, SceneUpdate};
                    let mut path_ch = l.channel::<SceneUpdate>(topic::VIEW_PATH)?;
                    ch.views = Some(ViewChannels {
                        robot: l.channel::<PoseInFrame>(topic::VIEW_ROBOT)?,
                        truth: if sim {
                            Some(l.channel::<PoseInFrame>(topic::VIEW_ROBOT_TRUTH)?)
                        } else {
                            None
                        },
                        reference: l.channel::<PoseInFrame>(topic::VIEW_REFERENCE)?,
                        gps: l.channel::<LocationFix>(topic::VIEW_GPS)?,
                    });
                    let path = summary.path.as_ref();
                    let scene = views::path_scene(path, 0.0, path.length(), origin_ns);
                    l.write(&mut path_ch, origin_ns, origin_ns, &scene)?;
                }
                Some((l, ch))
            }
        };
        // Views at 50 Hz at most: enough for the 3D panel, a fraction of the log.
        let view_every = ((0.02 / cfg.sim.control_period_s).round() as u64).max(1);
        Ok(Recorder {
            log,
            view_every,
            summary,
        })
    }

    /// Records one period; each message is logged at its publish time.
    pub fn step(&mut self, s: &Step) -> Result<()> {
        self.summary.record(
            s.truth.as_ref().unwrap_or(&s.pose),
            &s.reference,
            &s.command,
        );
        let Some((l, ch)) = self.log.as_mut() else {
            return Ok(());
        };
        if let (Some(e), Some(t)) = (ch.events.as_mut(), &s.truth) {
            let path_s = self.summary.truth_s.unwrap_or(0.0);
            let c = e
                .events
                .conditions(seconds(t.valid_ns, self.summary.origin_ns), path_s);
            if e.last != Some(c) {
                let m = FieldEventMsg {
                    seq: e.seq,
                    valid_ns: t.valid_ns,
                    publish_ns: t.publish_ns,
                    active_mask: c.active,
                    quality: c.quality.code(),
                    noise_sigma_m: c.noise_sigma_m,
                    gst_sigma_m: c.gst_sigma_m,
                    outage: c.outage,
                    latency_s: c.latency_s,
                    slip_left: c.slip_left,
                    slip_right: c.slip_right,
                    side_slip_gain_rad_per_mps2: c.side_slip_gain_rad_per_mps2,
                    path_s,
                };
                l.write(&mut e.channel, t.publish_ns, t.publish_ns, &m)?;
                e.seq += 1;
                e.last = Some(c);
            }
        }
        if let Some(w) = &s.wheels {
            l.write(&mut ch.wheels, w.publish_ns, w.publish_ns, w)?;
        }
        if let Some(g) = &s.gps {
            l.write(&mut ch.gps, g.publish_ns, g.publish_ns, g)?;
            if let Some(v) = ch.views.as_mut() {
                l.write(
                    &mut v.gps,
                    g.publish_ns,
                    g.publish_ns,
                    &views::location_fix(g),
                )?;
            }
        }
        if let (Some(c), Some(t)) = (ch.truth.as_mut(), &s.truth) {
            l.write(c, t.publish_ns, t.publish_ns, t)?;
        }
        l.write(&mut ch.pose, s.pose.publish_ns, s.pose.publish_ns, &s.pose)?;
        l.write(
            &mut ch.reference,
            s.reference.publish_ns,
            s.reference.publish_ns,
            &s.reference,
        )?;
        l.write(
            &mut ch.error,
            s.error.publish_ns,
            s.error.publish_ns,
            &s.error,
        )?;
        l.write(
            &mut ch.command,
            s.command.publish_ns,
            s.command.publish_ns,
            &s.command,
        )?;
        if let Some(v) = ch.views.as_mut() {
            if s.pose.seq.is_multiple_of(self.view_every) {
                let ns = s.pose.publish_ns;
                l.write(&mut v.robot, ns, ns, &views::pose_in_frame(&s.pose))?;
                if let (Some(c), Some(t)) = (v.truth.as_mut(), &s.truth) {
                    l.write(c, ns, ns, &views::pose_in_frame(t))?;
                }
                l.write(
                    &mut v.reference,
                    ns,
                    ns,
                    &views::reference_in_frame(&s.reference),
                )?;
            }
        }
        Ok(())
    }

    /// Logs a command that answers no period: the controller's stop while its input is stale.
    /// It is not part of the tracking figures.
    pub fn stop_command(&mut self, c: &CommandMsg) -> Result<()> {
        if let Some((l, ch)) = self.log.as_mut() {
            l.write(&mut ch.command, c.publish_ns, c.publish_ns, c)?;
        }
        Ok(())
    }

    /// Logs one of hw-io's latency records (real-time runs).
    pub fn latency(&mut self, m: &LatencyMsg) -> Result<()> {
        if let Some((l, ch)) = self.log.as_mut() {
            if let Some(c) = ch.latency.as_mut() {
                l.write(c, m.publish_ns, m.publish_ns, m)?;
            }
        }
        Ok(())
    }

    /// Logs a process status (real-time runs).
    pub fn status(&mut self, m: &StatusMsg) -> Result<()> {
        if let Some((l, ch)) = self.log.as_mut() {
            if let Some(c) = ch.status.as_mut() {
                l.write(c, m.publish_ns, m.publish_ns, m)?;
            }
        }
        Ok(())
    }

    /// Logs hw-io's device counters (real hardware).
    pub fn devices(&mut self, m: &DeviceStatusMsg) -> Result<()> {
        if let Some((l, ch)) = self.log.as_mut() {
            if let Some(c) = ch.devices.as_mut() {
                l.write(c, m.publish_ns, m.publish_ns, m)?;
            }
        }
        Ok(())
    }

    /// A teleop command as the bridge forwarded it (`/command/teleop`).
    pub fn teleop(&mut self, m: &CommandMsg) -> Result<()> {
        if let Some((l, ch)) = self.log.as_mut() {
            let c = match &mut ch.teleop {
                Some(c) => c,
                None => ch.teleop.insert(l.channel::<CommandMsg>(topic::TELEOP)?),
            };
            l.write(c, m.publish_ns, m.publish_ns, m)?;
        }
        Ok(())
    }

    /// A switch of hw-io's command source (`/command/source`).
    pub fn command_source(&mut self, m: &CommandSourceMsg) -> Result<()> {
        if let Some((l, ch)) = self.log.as_mut() {
            let c = match &mut ch.source {
                Some(c) => c,
                None => ch
                    .source
                    .insert(l.channel::<CommandSourceMsg>(topic::COMMAND_SOURCE)?),
            };
            l.write(c, m.publish_ns, m.publish_ns, m)?;
        }
        Ok(())
    }

    /// Logs a parameter change the controller applied (`/params`) and tells the summary.
    pub fn params(&mut self, m: &ParamMsg) -> Result<()> {
        self.summary.param(m);
        if let Some((l, ch)) = self.log.as_mut() {
            if ch.params.is_none() {
                ch.params = Some(l.channel::<ParamMsg>(topic::PARAMS)?);
            }
            if let Some(c) = ch.params.as_mut() {
                l.write(c, m.publish_ns, m.publish_ns, m)?;
            }
        }
        Ok(())
    }

    /// Closes the current chunk so it is readable after a crash.
    pub fn flush(&mut self) -> Result<()> {
        if let Some((l, _)) = self.log.as_mut() {
            l.flush()?;
        }
        Ok(())
    }

    /// Finishes the log (summary section, footer) and returns the run summary.
    pub fn finish(self) -> Result<TrackingSummary> {
        if let Some((l, _)) = self.log {
            l.finish()?;
        }
        Ok(self.summary.finish())
    }
}
