//! Logs for other tools: `furrow export --ros2` turns a Furrow log into a rosbag2 bag
//! ([`rosbag2`]) of standard ROS 2 messages, which `ros2 bag play`, rosbags and the MCAP ROS 2
//! readers open without Furrow.
//!
//! | bag topic                  | type                              | from              |
//! |----------------------------|-----------------------------------|-------------------|
//! | `/odom`                    | `nav_msgs/msg/Odometry`           | `/pose`           |
//! | `/ground_truth/odom`       | `nav_msgs/msg/Odometry`           | `/pose/truth`     |
//! | `/cmd_vel`                 | `geometry_msgs/msg/Twist`         | `/command`        |
//! | `/fix`                     | `sensor_msgs/msg/NavSatFix`       | `/gps`            |
//! | `/tf`                      | `tf2_msgs/msg/TFMessage`          | `/pose`           |
//! | `/tf_static`               | `tf2_msgs/msg/TFMessage`          | (map → odom)      |
//! | `/furrow/tracking_error`   | `furrow_msgs/msg/TrackingError`   | `/tracking_error` |
//!
//! Each message keeps its log time; the conversions and frames are `furrow_log::ros2`'s. A
//! channel the log lacks (the truth, on a robot) is left out of the bag; a damaged log is
//! exported up to its damage, as the report reads it.

pub mod rosbag2;

use std::path::{Path, PathBuf};

use furrow_control::msg::{topic, CommandMsg, GpsFixMsg, PoseMsg, TrackingErrorMsg};
use furrow_log::ros2::{self, definitions as defs, msgs::TfMessage};
use polars::prelude::DataFrame;

use crate::error::Error;
use crate::frame::{f64s, u64s};
use crate::read::columns::LOG_TIME;
use crate::read::{read_log, ReadOptions, Truncation};
use rosbag2::{BagWriter, Durability};

/// What [`ros2`] wrote.
#[derive(Debug)]
pub struct Exported {
    /// The bag's directory.
    pub dir: PathBuf,
    /// Per bag topic: its name, its type and its messages.
    pub topics: Vec<(String, &'static str, u64)>,
    /// Where the log ended early, if it did.
    pub truncation: Option<Truncation>,
}

/// The bag directory `furrow export --ros2 LOG` writes when no `--out` is given: `LOG`'s
/// name with `_ros2`, beside it.
pub fn default_bag_dir(log: &Path) -> PathBuf {
    let stem = log.file_stem().map(|s| s.to_string_lossy().into_owned());
    log.with_file_name(format!("{}_ros2", stem.unwrap_or_else(|| "log".into())))
}

/// The columns of one channel, and a message made of row `i`.
struct Rows<'a> {
    df: &'a DataFrame,
    topic: &'a str,
}

impl Rows<'_> {
    fn f(&self, field: &str) -> Result<Vec<f64>, Error> {
        f64s(self.df, self.topic, field)
    }
    fn u(&self, field: &str) -> Result<Vec<u64>, Error> {
        u64s(self.df, self.topic, field)
    }
}

fn poses(r: &Rows) -> Result<Vec<PoseMsg>, Error> {
    let valid = r.u("valid_ns")?;
    let [x, y, theta, v, omega, var_x, var_y, var_theta] = [
        "x",
        "y",
        "theta",
        "v",
        "omega",
        "var_x",
        "var_y",
        "var_theta",
    ]
    .map(|f| r.f(f));
    let (x, y, theta, v, omega) = (x?, y?, theta?, v?, omega?);
    let (var_x, var_y, var_theta) = (var_x?, var_y?, var_theta?);
    Ok((0..valid.len())
        .map(|i| PoseMsg {
            valid_ns: valid[i],
            x: x[i],
            y: y[i],
            theta: theta[i],
            v: v[i],
            omega: omega[i],
            var_x: var_x[i],
            var_y: var_y[i],
            var_theta: var_theta[i],
            ..Default::default()
        })
        .collect())
}

fn commands(r: &Rows) -> Result<Vec<CommandMsg>, Error> {
    let (valid, v, omega) = (r.u("valid_ns")?, r.f("v")?, r.f("omega")?);
    Ok((0..valid.len())
        .map(|i| CommandMsg {
            valid_ns: valid[i],
            v: v[i],
            omega: omega[i],
            ..Default::default()
        })
        .collect())
}

fn fixes(r: &Rows) -> Result<Vec<GpsFixMsg>, Error> {
    let valid = r.u("valid_ns")?;
    let [lat, lon, alt, sigma, quality] = [
        "latitude_deg",
        "longitude_deg",
        "altitude_m",
        "sigma_m",
        "quality",
    ]
    .map(|f| r.f(f));
    let (lat, lon, alt, sigma, quality) = (lat?, lon?, alt?, sigma?, quality?);
    Ok((0..valid.len())
        .map(|i| GpsFixMsg {
            valid_ns: valid[i],
            latitude_deg: lat[i],
            longitude_deg: lon[i],
            altitude_m: alt[i],
            sigma_m: sigma[i],
            // A quality that is not a small whole number is no code of ours: "no fix".
            quality: if (0.0..=9.0).contains(&quality[i]) {
                quality[i] as u32
            } else {
                0
            },
            ..Default::default()
        })
        .collect())
}

fn errors(r: &Rows) -> Result<Vec<TrackingErrorMsg>, Error> {
    let valid = r.u("valid_ns")?;
    let [x_e, y_e, theta_e, pe, ct, s] = [
        "x_e",
        "y_e",
        "theta_e",
        "position_error",
        "cross_track",
        "path_s",
    ]
    .map(|f| r.f(f));
    let (x_e, y_e, theta_e, pe, ct, s) = (x_e?, y_e?, theta_e?, pe?, ct?, s?);
    Ok((0..valid.len())
        .map(|i| TrackingErrorMsg {
            valid_ns: valid[i],
            x_e: x_e[i],
            y_e: y_e[i],
            theta_e: theta_e[i],
            position_error: pe[i],
            cross_track: ct[i],
            path_s: s[i],
            ..Default::default()
        })
        .collect())
}

/// Encodes row `i` of a bag topic's source into a payload.
type Encode<'a> = Box<dyn Fn(usize, &mut Vec<u8>) -> Result<(), furrow_log::Error> + 'a>;

/// One bag topic while it is written: its log times and how to encode its row `i`.
struct Source<'a> {
    topic: usize,
    times: Vec<u64>,
    next: usize,
    encode: Encode<'a>,
}

impl<'a> Source<'a> {
    fn new(topic: usize, times: Vec<u64>, encode: Encode<'a>) -> Self {
        Source {
            topic,
            times,
            next: 0,
            encode,
        }
    }
}

/// Exports `log` as a rosbag2 bag at `dir` (which must not exist).
pub fn ros2(log: &Path, dir: &Path) -> Result<Exported, Error> {
    let read = [
        topic::POSE,
        topic::POSE_TRUTH,
        topic::COMMAND,
        topic::GPS,
        topic::TRACKING_ERROR,
    ];
    let opts = ReadOptions {
        topics: Some(read.iter().map(|t| t.to_string()).collect()),
        ..Default::default()
    };
    // The destination is checked before the log is read: a refusal costs nothing.
    let mut bag = BagWriter::create(dir)?;
    let data = read_log(log, &opts)?;
    let within = |e: Error| e.within(log.display().to_string());
    let rows = |t: &'static str| data.channel(t).map(|df| Rows { df, topic: t });
    let times = |r: &Rows| r.u(LOG_TIME);

    let est = rows(topic::POSE).map(|r| Ok::<_, Error>((poses(&r)?, times(&r)?)));
    let est = est.transpose().map_err(within)?;
    let truth = rows(topic::POSE_TRUTH).map(|r| Ok::<_, Error>((poses(&r)?, times(&r)?)));
    let truth = truth.transpose().map_err(within)?;
    let cmd = rows(topic::COMMAND).map(|r| Ok::<_, Error>((commands(&r)?, times(&r)?)));
    let cmd = cmd.transpose().map_err(within)?;
    let gps = rows(topic::GPS).map(|r| Ok::<_, Error>((fixes(&r)?, times(&r)?)));
    let gps = gps.transpose().map_err(within)?;
    let err = rows(topic::TRACKING_ERROR).map(|r| Ok::<_, Error>((errors(&r)?, times(&r)?)));
    let err = err.transpose().map_err(within)?;
    if est.is_none() && truth.is_none() && cmd.is_none() && gps.is_none() && err.is_none() {
        return Err(Error::Log(format!(
            "{}: none of {} is in the log: nothing to export",
            log.display(),
            read.join(", ")
        )));
    }

    let mut sources: Vec<Source> = Vec::new();
    if let Some((p, t)) = &est {
        let odom = bag.topic("/odom", &defs::ODOMETRY, Durability::Volatile)?;
        sources.push(Source::new(
            odom,
            t.clone(),
            Box::new(move |i, out| ros2::encode(&ros2::odometry(&p[i], ros2::ODOM), out)),
        ));
        let tf = bag.topic("/tf", &defs::TF_MESSAGE, Durability::Volatile)?;
        sources.push(Source::new(
            tf,
            t.clone(),
            Box::new(move |i, out| {
                let m = TfMessage {
                    transforms: vec![ros2::pose_transform(&p[i], ros2::ODOM)],
                };
                ros2::encode(&m, out)
            }),
        ));
        let first = t.first().copied().unwrap_or(0);
        let tf_static = bag.topic("/tf_static", &defs::TF_MESSAGE, Durability::TransientLocal)?;
        sources.push(Source::new(
            tf_static,
            vec![first],
            Box::new(move |_, out| {
                let m = TfMessage {
                    transforms: vec![ros2::map_to_odom(first)],
                };
                ros2::encode(&m, out)
            }),
        ));
    }
    if let Some((p, t)) = &truth {
        let id = bag.topic("/ground_truth/odom", &defs::ODOMETRY, Durability::Volatile)?;
        sources.push(Source::new(
            id,
            t.clone(),
            Box::new(move |i, out| {
                ros2::encode(&ros2::odometry(&p[i], furrow_log::views::FRAME), out)
            }),
        ));
    }
    if let Some((c, t)) = &cmd {
        let id = bag.topic("/cmd_vel", &defs::TWIST, Durability::Volatile)?;
        sources.push(Source::new(
            id,
            t.clone(),
            Box::new(move |i, out| ros2::encode(&ros2::command_twist(&c[i]), out)),
        ));
    }
    if let Some((g, t)) = &gps {
        let id = bag.topic("/fix", &defs::NAV_SAT_FIX, Durability::Volatile)?;
        sources.push(Source::new(
            id,
            t.clone(),
            Box::new(move |i, out| ros2::encode(&ros2::nav_sat_fix(&g[i]), out)),
        ));
    }
    if let Some((e, t)) = &err {
        let id = bag.topic(
            "/furrow/tracking_error",
            &defs::TRACKING_ERROR,
            Durability::Volatile,
        )?;
        sources.push(Source::new(
            id,
            t.clone(),
            Box::new(move |i, out| ros2::encode(&ros2::tracking_error(&e[i]), out)),
        ));
    }

    // Merged in log-time order (ties in topic order), as a recorder would have written them.
    let mut payload = Vec::with_capacity(1024);
    loop {
        let next = sources
            .iter()
            .enumerate()
            .filter(|(_, s)| s.next < s.times.len())
            .min_by_key(|(_, s)| s.times[s.next])
            .map(|(k, _)| k);
        let Some(k) = next else { break };
        let s = &mut sources[k];
        let i = s.next;
        s.next += 1;
        (s.encode)(i, &mut payload)
            .map_err(|e| Error::Output(format!("{}: {e}", dir.display())))?;
        bag.write(s.topic, s.times[i], &payload)?;
    }
    let topics = bag.counts();
    let dir = bag.finish()?;
    Ok(Exported {
        dir,
        topics,
        truncation: data.truncation,
    })
}
