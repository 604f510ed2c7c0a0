//! Pose, reference and command aligned sample by sample, with the errors of the pose against
//! the reference robot and against the path.
//!
//! For each pose sample (the true pose `/pose/truth` when the log has it, else the estimate
//! `/pose`) valid at `t`, the reference and command are the last ones valid at or before `t`
//! (an as-of join on `valid_ns`, the time the content is for: in a real-time log the reference
//! and command of a period are published after its pose; logs without `valid_ns` fields join on
//! the log time). Then:
//!
//! - eq. (5) against the reference robot: `x_e`, `y_e`, `θ_e = wrap(θ_r − θ)`
//!   ([`tracking_error`]), position error `√(x_e² + y_e²)`;
//! - against the path, interpolated exactly by its arc-length parametrisation (not the nearest
//!   logged reference sample): the projection `s_k = path.project(x, y, s_{k−1})` tracked from
//!   `None`, the signed cross-track error `(q − p(s))·n(s)` (positive left, [`cross_track`]),
//!   the along-track error `s − s_r` (positive ahead of the reference robot) and the heading
//!   error `ψ = wrap(θ − θ_path(s))` (positive turned left of the path direction).

use crate::error::Error;
use crate::frame::{bools, f64s, u64s};
use crate::read::columns::LOG_TIME;
use crate::read::Log;
use crate::run::Run;
use furrow_control::angle::wrap;
use furrow_control::geometry::Pose2;
use furrow_control::kinematics::tracking_error;
use furrow_control::msg::topic;
use furrow_control::reference::cross_track;

/// Which pose the errors are of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseSource {
    /// `/pose/truth` (simulation).
    Truth,
    /// `/pose`, the estimate the controller used (a real robot).
    Estimate,
}

impl PoseSource {
    /// `truth` or `estimate`, as in `summary.json`'s `error_source`.
    pub fn name(self) -> &'static str {
        match self {
            PoseSource::Truth => "truth",
            PoseSource::Estimate => "estimate",
        }
    }
}

/// The aligned samples, one vector per quantity (struct of arrays, all the same length).
#[derive(Debug, Clone, Default)]
pub struct Aligned {
    /// The pose sample's join time: `valid_ns` (or the log time without it).
    pub log_time: Vec<u64>,
    /// Time since t = 0 (s), see [`Run::t`].
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub theta: Vec<f64>,
    pub ref_x: Vec<f64>,
    pub ref_y: Vec<f64>,
    pub ref_theta: Vec<f64>,
    pub ref_s: Vec<f64>,
    pub x_e: Vec<f64>,
    pub y_e: Vec<f64>,
    pub theta_e: Vec<f64>,
    pub position_error: Vec<f64>,
    /// Arc length of the pose's projection on the path, tracked sample to sample (counting
    /// laps on closed paths, shifted by whole laps to start within half a lap of the reference
    /// robot's `s`).
    pub path_s: Vec<f64>,
    pub cross_track: Vec<f64>,
    pub along_track: Vec<f64>,
    pub heading_error: Vec<f64>,
    /// Applied command (`v`, `ω`, saturated) of the same control period.
    pub cmd_v: Vec<f64>,
    pub cmd_omega: Vec<f64>,
    pub saturated: Vec<bool>,
}

impl Aligned {
    /// Empty columns with room for `n` samples each (so a long log's are not grown twice their
    /// size).
    fn with_capacity(n: usize) -> Aligned {
        let f = || Vec::with_capacity(n);
        Aligned {
            log_time: Vec::with_capacity(n),
            t: f(),
            x: f(),
            y: f(),
            theta: f(),
            ref_x: f(),
            ref_y: f(),
            ref_theta: f(),
            ref_s: f(),
            x_e: f(),
            y_e: f(),
            theta_e: f(),
            position_error: f(),
            path_s: f(),
            cross_track: f(),
            along_track: f(),
            heading_error: f(),
            cmd_v: f(),
            cmd_omega: f(),
            saturated: Vec::with_capacity(n),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// Index of the last `times[i] ≤ t`, advancing `i` monotonically (both sorted).
fn as_of(times: &[u64], t: u64, i: &mut usize) -> Option<usize> {
    while *i + 1 < times.len() && times[*i + 1] <= t {
        *i += 1;
    }
    (times.first().is_some_and(|&f| f <= t)).then_some(*i)
}

/// Aligns pose, reference and command of `log`. Pose samples before the first reference are
/// left out; a missing `/command` gives zero commands.
pub fn align(log: &Log, run: &Run) -> Result<(Aligned, PoseSource), Error> {
    align_on(log, run, None)
}

/// As [`align`], on the estimate when `source` says so even where the log has the truth (a
/// replay compared with a robot's log, which has only its estimate).
pub fn align_on(
    log: &Log,
    run: &Run,
    source: Option<PoseSource>,
) -> Result<(Aligned, PoseSource), Error> {
    let name = log.path.display();
    let estimate_asked = source == Some(PoseSource::Estimate) && log.channel(topic::POSE).is_some();
    let (pose_topic, source) = if log.channel(topic::POSE_TRUTH).is_some() && !estimate_asked {
        (topic::POSE_TRUTH, PoseSource::Truth)
    } else if log.channel(topic::POSE).is_some() {
        (topic::POSE, PoseSource::Estimate)
    } else {
        return Err(Error::Log(format!(
            "{name}: no {} or {} channel: nothing to measure",
            topic::POSE_TRUTH,
            topic::POSE
        )));
    };
    let pose = log.channel(pose_topic).expect("checked above");
    let reference = log.channel(topic::REFERENCE).ok_or_else(|| {
        Error::Log(format!(
            "{name}: no {} channel: the reference robot was not logged",
            topic::REFERENCE
        ))
    })?;
    let ctx = |e: Error| e.within(name.to_string());
    // Join on `valid_ns` when every channel has it in order, else on the log time.
    let sorted = |v: &Vec<u64>| v.windows(2).all(|w| w[0] <= w[1]);
    let key = |df: &polars::prelude::DataFrame, t: &str| -> Option<Vec<u64>> {
        u64s(df, t, "valid_ns").ok().filter(sorted)
    };
    let command = log.channel(topic::COMMAND);
    let valid = (
        key(pose, pose_topic),
        key(reference, topic::REFERENCE),
        command.map(|c| key(c, topic::COMMAND)),
    );
    let (pt, rt, ct_valid) = match valid {
        (Some(p), Some(r), Some(Some(c))) => (p, r, Some(c)),
        (Some(p), Some(r), None) => (p, r, None),
        _ => (
            u64s(pose, pose_topic, LOG_TIME).map_err(ctx)?,
            u64s(reference, topic::REFERENCE, LOG_TIME).map_err(ctx)?,
            None,
        ),
    };
    let px = f64s(pose, pose_topic, "x").map_err(ctx)?;
    let py = f64s(pose, pose_topic, "y").map_err(ctx)?;
    let pth = f64s(pose, pose_topic, "theta").map_err(ctx)?;
    let r = topic::REFERENCE;
    let rx = f64s(reference, r, "x").map_err(ctx)?;
    let ry = f64s(reference, r, "y").map_err(ctx)?;
    let rth = f64s(reference, r, "theta").map_err(ctx)?;
    let rs = f64s(reference, r, "s").map_err(ctx)?;
    let (ct, cv, cw, csat) = match command {
        Some(c) => {
            let t = topic::COMMAND;
            (
                match ct_valid {
                    Some(v) => v,
                    None => u64s(c, t, LOG_TIME).map_err(ctx)?,
                },
                f64s(c, t, "v").map_err(ctx)?,
                f64s(c, t, "omega").map_err(ctx)?,
                bools(c, t, "saturated").map_err(ctx)?,
            )
        }
        None => Default::default(),
    };

    let path = run.path.as_ref();
    let mut a = Aligned::with_capacity(pt.len());
    let (mut ri, mut ci) = (0usize, 0usize);
    let mut s_prev: Option<f64> = None;
    // On a closed path the first projection is in [0, L): shift the tracked arc length by
    // whole laps so that it starts within half a lap of the reference robot's, so that the
    // along-track error and lap count are not off by a lap.
    let mut lap_offset: Option<f64> = None;
    let len = path.length();
    for k in 0..pt.len() {
        let Some(j) = as_of(&rt, pt[k], &mut ri) else {
            continue;
        };
        let robot = Pose2 {
            x: px[k],
            y: py[k],
            theta: pth[k],
        };
        let refp = Pose2 {
            x: rx[j],
            y: ry[j],
            theta: rth[j],
        };
        let e = tracking_error(robot, refp);
        let s = path.project(robot.x, robot.y, s_prev);
        s_prev = Some(s);
        let p = path.at(s);
        a.log_time.push(pt[k]);
        a.t.push(run.t(pt[k]));
        a.x.push(robot.x);
        a.y.push(robot.y);
        a.theta.push(robot.theta);
        a.ref_x.push(refp.x);
        a.ref_y.push(refp.y);
        a.ref_theta.push(refp.theta);
        a.ref_s.push(rs[j]);
        a.x_e.push(e.x_e);
        a.y_e.push(e.y_e);
        a.theta_e.push(e.theta_e);
        a.position_error.push(e.x_e.hypot(e.y_e));
        let off = *lap_offset.get_or_insert_with(|| {
            if path.is_closed() && len > 0.0 {
                len * ((rs[j] - s) / len).round()
            } else {
                0.0
            }
        });
        a.path_s.push(s + off);
        a.cross_track.push(cross_track(path, robot.x, robot.y, s));
        a.along_track.push(s + off - rs[j]);
        a.heading_error.push(wrap(robot.theta - p.heading));
        match as_of(&ct, pt[k], &mut ci) {
            Some(c) => {
                a.cmd_v.push(cv[c]);
                a.cmd_omega.push(cw[c]);
                a.saturated.push(csat[c]);
            }
            None => {
                a.cmd_v.push(0.0);
                a.cmd_omega.push(0.0);
                a.saturated.push(false);
            }
        }
    }
    if a.is_empty() {
        return Err(Error::Log(format!(
            "{name}: no pose sample at or after the first reference sample: nothing to measure"
        )));
    }
    Ok((a, source))
}
