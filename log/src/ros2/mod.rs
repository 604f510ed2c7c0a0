//! Furrow's messages as ROS 2 messages: the types ([`msgs`]), their `ros2msg` definitions
//! ([`definitions`]), the conversions from Furrow's messages, and their CDR encoding, shared
//! by `furrow export --ros2` (rosbag2 logs) and anything that speaks DDS.
//!
//! Frames, as REP 105 names them: `map` is Furrow's local east/north/up frame, the one every
//! pose is in ([`crate::views::FRAME`]); the estimate is already global (GNSS fused in), so
//! `odom` coincides with `map` (a static identity transform) and `base_link` is the robot.

pub mod definitions;
pub mod msgs;

use byteorder::LittleEndian;
use furrow_control::msg::{fix_quality, CommandMsg, GpsFixMsg, PoseMsg, TrackingErrorMsg};

use crate::error::Error;
use crate::views;
use msgs::{
    nav_sat, Floats, Header, NavSatFix, NavSatStatus, Odometry, Pose, PoseWithCovariance,
    Quaternion, Time, TrackingError, Transform, TransformStamped, Twist, TwistWithCovariance,
    Vector3,
};

/// The robot's frame.
pub const BASE_LINK: &str = "base_link";
/// The odometry frame: the same as `map` (see the module's doc).
pub const ODOM: &str = "odom";
/// The GNSS antenna's frame.
pub const GPS: &str = "gps";

/// The CDR encapsulation header of little-endian plain CDR (`CDR_LE`), before every payload.
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// `msg` as a ROS 2 payload: [`CDR_LE`] then the CDR body, aligned from the body's start,
/// into `out` (cleared first).
pub fn encode<T: serde::Serialize>(msg: &T, out: &mut Vec<u8>) -> Result<(), Error> {
    out.clear();
    out.extend_from_slice(&CDR_LE);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut *out, msg).map_err(|e| Error::Encode {
        what: std::any::type_name::<T>(),
        detail: e.to_string(),
    })
}

fn header(ns: u64, frame: &str) -> Header {
    Header {
        stamp: Time::from_ns(ns),
        frame_id: frame.into(),
    }
}

fn planar(x: f64, y: f64, theta: f64) -> Pose {
    Pose {
        position: Vector3 { x, y, z: 0.0 },
        orientation: Quaternion::yaw(theta),
    }
}

/// `nav_msgs/msg/Odometry` of a pose in `frame` (`odom` for the estimate, `map` for the
/// simulator's truth). The pose covariance holds the estimate's variances of x, y and heading
/// (row-major over x, y, z, roll, pitch, yaw: entries 0, 7, 35); the robot is planar, so z,
/// roll and pitch are known exactly (0). The twist is in `base_link`: forward speed and yaw
/// rate, without a covariance (Furrow's estimators keep none for it: all zero).
pub fn odometry(p: &PoseMsg, frame: &str) -> Odometry {
    let mut covariance = Floats::<36>::default();
    covariance.0[0] = p.var_x;
    covariance.0[7] = p.var_y;
    covariance.0[35] = p.var_theta;
    Odometry {
        header: header(p.valid_ns, frame),
        child_frame_id: BASE_LINK.into(),
        pose: PoseWithCovariance {
            pose: planar(p.x, p.y, p.theta),
            covariance,
        },
        twist: TwistWithCovariance {
            twist: twist(p.v, p.omega),
            covariance: Floats::default(),
        },
    }
}

fn twist(v: f64, omega: f64) -> Twist {
    Twist {
        linear: Vector3 {
            x: v,
            ..Vector3::default()
        },
        angular: Vector3 {
            z: omega,
            ..Vector3::default()
        },
    }
}

/// `geometry_msgs/msg/Twist` of a command after the actuator limits, what `cmd_vel` carries.
pub fn command_twist(c: &CommandMsg) -> Twist {
    twist(c.v, c.omega)
}

/// A `geometry_msgs/msg/Twist` (ROS 2's `/cmd_vel`) as the command `seq` stamped `ns`: its
/// planar part, `linear.x` and `angular.z` (a differential drive has no other), as asked;
/// hw-io limits it (`furrow_control::teleop`).
pub fn twist_command(t: &Twist, seq: u64, ns: u64) -> CommandMsg {
    CommandMsg {
        seq,
        valid_ns: ns,
        publish_ns: ns,
        v: t.linear.x,
        omega: t.angular.z,
        v_requested: t.linear.x,
        omega_requested: t.angular.z,
        ..CommandMsg::default()
    }
}

/// `sensor_msgs/msg/NavSatFix` of a fix. The status follows `nmea_navsat_driver`'s reading of
/// the GGA quality: none → no fix, GPS → fix, DGPS → SBAS fix, RTK fixed or float → GBAS fix;
/// the covariance is the log's view's ([`views::fix_covariance`]).
pub fn nav_sat_fix(g: &GpsFixMsg) -> NavSatFix {
    let status = match g.quality {
        fix_quality::NONE => nav_sat::STATUS_NO_FIX,
        fix_quality::DGPS => nav_sat::STATUS_SBAS_FIX,
        fix_quality::RTK_FIXED | fix_quality::RTK_FLOAT => nav_sat::STATUS_GBAS_FIX,
        _ => nav_sat::STATUS_FIX,
    };
    NavSatFix {
        header: header(g.valid_ns, GPS),
        status: NavSatStatus {
            status,
            service: nav_sat::SERVICE_GPS,
        },
        latitude: g.latitude_deg,
        longitude: g.longitude_deg,
        altitude: g.altitude_m,
        position_covariance: Floats(views::fix_covariance(g)),
        position_covariance_type: nav_sat::COVARIANCE_TYPE_DIAGONAL_KNOWN,
    }
}

/// `geometry_msgs/msg/TransformStamped` `parent → base_link` of a pose.
pub fn pose_transform(p: &PoseMsg, parent: &str) -> TransformStamped {
    let pose = planar(p.x, p.y, p.theta);
    TransformStamped {
        header: header(p.valid_ns, parent),
        child_frame_id: BASE_LINK.into(),
        transform: Transform {
            translation: pose.position,
            rotation: pose.orientation,
        },
    }
}

/// The static `map → odom` transform: the identity (see the module's doc), stamped `ns`.
pub fn map_to_odom(ns: u64) -> TransformStamped {
    TransformStamped {
        header: header(ns, views::FRAME),
        child_frame_id: ODOM.into(),
        transform: Transform::default(),
    }
}

/// `furrow_msgs/msg/TrackingError` of a tracking error, in `map`.
pub fn tracking_error(e: &TrackingErrorMsg) -> TrackingError {
    TrackingError {
        header: header(e.valid_ns, views::FRAME),
        x_e: e.x_e,
        y_e: e.y_e,
        theta_e: e.theta_e,
        position_error: e.position_error,
        cross_track: e.cross_track,
        path_s: e.path_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `/cmd_vel` as it comes off the wire (a Twist's CDR body: linear x, y, z, then angular
    /// x, y, z, six f64) becomes a command of its planar part.
    #[test]
    fn a_cmd_vel_is_its_planar_part() {
        let body: Vec<u8> = [0.5f64, 9.0, 9.0, 9.0, 9.0, -0.25]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let (t, used) = cdr_encoding::from_bytes::<Twist, LittleEndian>(&body).unwrap();
        assert_eq!(used, 48);
        let c = twist_command(&t, 4, 11);
        assert_eq!(
            (c.v, c.omega, c.v_requested, c.omega_requested),
            (0.5, -0.25, 0.5, -0.25)
        );
        assert_eq!((c.seq, c.valid_ns, c.publish_ns), (4, 11, 11));
    }

    /// CDR's rules written out by hand (OMG CDR: each primitive aligned to its size from the
    /// body's start, a string as u32 length with its NUL, then the bytes): the bytes of a
    /// Header and of a NavSatFix's first fields, whose i8/u16/f64 run exercises the padding.
    #[test]
    fn payloads_are_ros2s_little_endian_cdr() {
        let mut out = Vec::new();
        encode(&header(3_000_000_005, "ab"), &mut out).unwrap();
        let mut want = CDR_LE.to_vec();
        want.extend(3i32.to_le_bytes());
        want.extend(5u32.to_le_bytes());
        want.extend(3u32.to_le_bytes());
        want.extend(b"ab\0");
        assert_eq!(out, want);

        let g = GpsFixMsg {
            valid_ns: 1,
            quality: fix_quality::RTK_FLOAT,
            latitude_deg: 48.5,
            sigma_m: 0.5,
            ..Default::default()
        };
        encode(&nav_sat_fix(&g), &mut out).unwrap();
        let mut want = CDR_LE.to_vec();
        want.extend(0i32.to_le_bytes());
        want.extend(1u32.to_le_bytes());
        want.extend(4u32.to_le_bytes());
        want.extend(b"gps\0");
        // Offset 16: status (i8), one pad byte, service (u16) at 18, then latitude at 24.
        want.push(nav_sat::STATUS_GBAS_FIX as u8);
        want.push(0);
        want.extend(nav_sat::SERVICE_GPS.to_le_bytes());
        want.extend([0u8; 4]);
        want.extend(48.5f64.to_le_bytes());
        assert_eq!(&out[..want.len()], &want[..]);
        // Then longitude, altitude, 9 covariances (8 bytes each) and the type byte.
        assert_eq!(out.len(), want.len() + 2 * 8 + 9 * 8 + 1);
        // The first covariance, σ² = 0.25, after longitude and altitude.
        let cov0 = want.len() + 16;
        assert_eq!(out[cov0..cov0 + 8], 0.25f64.to_le_bytes());
        assert_eq!(
            *out.last().unwrap(),
            nav_sat::COVARIANCE_TYPE_DIAGONAL_KNOWN
        );
    }

    /// Each definition's dependencies appear once, after it, each under its `MSG:` line, and
    /// every type a field names is among them: what a reader needs to build the type alone.
    #[test]
    fn a_schema_carries_every_type_it_uses_once() {
        let s = definitions::ODOMETRY.schema();
        for dep in [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/PoseWithCovariance",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "geometry_msgs/TwistWithCovariance",
            "geometry_msgs/Twist",
            "geometry_msgs/Vector3",
        ] {
            assert_eq!(
                s.matches(&format!("MSG: {dep}\n")).count(),
                1,
                "{dep} in\n{s}"
            );
        }
        for t in [
            &definitions::NAV_SAT_FIX,
            &definitions::TF_MESSAGE,
            &definitions::TRACKING_ERROR,
            &definitions::ODOMETRY,
        ] {
            let s = t.schema();
            let defined: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
            for l in s
                .lines()
                .filter(|l| !l.starts_with('#') && !l.starts_with("MSG"))
            {
                let Some(ty) = l.split_whitespace().next() else {
                    continue;
                };
                let ty = ty.trim_end_matches("[]").split('[').next().unwrap();
                if ty.contains('/') {
                    assert!(defined.contains(&ty), "{} uses {ty}, not defined", t.name);
                }
            }
        }
    }
}
