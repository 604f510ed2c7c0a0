"""A ROS 2 peer that is not ours, for `furrow ros2-bridge`: Eclipse Cyclone DDS (the Python
`cyclonedds` package), with ROS 2's DDS names (`rt/odom`, `nav_msgs::msg::dds_::Odometry_`)
and the types written out here from their `.msg` definitions (ROS 2 Jazzy's).

    dds_peer.py DOMAIN SECONDS [--teleop V W HOLD_S BACK_S]

Subscribes to rt/odom, rt/fix, rt/tf and rt/furrow/tracking_error for SECONDS and prints what it
received as JSON; once 100 odometry messages came it also subscribes to rt/tf_static (a late
joiner, which only a transient-local writer still serves). With --teleop, after those 100:
- sends "joystick" on rt/furrow/command_source (no such source) and 5 Twists of 1.9 m/s on
  rt/cmd_vel, 20 ms apart, while the controller is the source;
- 0.2 s later sends "teleop", and 0.2 s after that Twist(V, 0, 0; 0, 0, W) at 20 Hz for HOLD_S,
  one of them (the middle one) with a NaN speed;
- then nothing, and BACK_S after the last Twist sends "controller".
It reports when (CLOCK_REALTIME, ns) it sent each of these.
"""

import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int8, int32, sequence, uint8, uint16, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: array[float64, 36]


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist
    covariance: array[float64, 36]


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass
class NavSatStatus(IdlStruct, typename="sensor_msgs::msg::dds_::NavSatStatus_"):
    status: int8
    service: uint16


@dataclass
class NavSatFix(IdlStruct, typename="sensor_msgs::msg::dds_::NavSatFix_"):
    header: Header
    status: NavSatStatus
    latitude: float64
    longitude: float64
    altitude: float64
    position_covariance: array[float64, 9]
    position_covariance_type: uint8


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped]


@dataclass
class TrackingError(IdlStruct, typename="furrow_msgs::msg::dds_::TrackingError_"):
    header: Header
    x_e: float64
    y_e: float64
    theta_e: float64
    position_error: float64
    cross_track: float64
    path_s: float64


def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def odom_row(m):
    p, q, c = m.pose.pose.position, m.pose.pose.orientation, m.pose.covariance
    t = m.twist.twist
    return [ns(m.header.stamp), m.header.frame_id, m.child_frame_id, p.x, p.y, p.z,
            q.x, q.y, q.z, q.w, c[0], c[7], c[35], t.linear.x, t.angular.z]


def tf_rows(m):
    rows = []
    for t in m.transforms:
        tr, q = t.transform.translation, t.transform.rotation
        rows.append([ns(t.header.stamp), t.header.frame_id, t.child_frame_id,
                     tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w])
    return rows


def fix_row(m):
    return [ns(m.header.stamp), m.header.frame_id, m.status.status, m.status.service,
            m.latitude, m.longitude, m.altitude, list(m.position_covariance),
            m.position_covariance_type]


def error_row(m):
    return [ns(m.header.stamp), m.header.frame_id, m.x_e, m.y_e, m.theta_e,
            m.position_error, m.cross_track, m.path_s]


def main():
    domain, seconds = int(sys.argv[1]), float(sys.argv[2])
    teleop = None
    if "--teleop" in sys.argv:
        i = sys.argv.index("--teleop")
        teleop = tuple(float(a) for a in sys.argv[i + 1:i + 5])
    dp = DomainParticipant(domain)
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(1000))
    latched = Qos(Policy.Reliability.Reliable(duration(seconds=1)),
                  Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
    readers = {
        "odom": (DataReader(dp, Topic(dp, "rt/odom", Odometry), qos=reliable), odom_row),
        "fix": (DataReader(dp, Topic(dp, "rt/fix", NavSatFix), qos=reliable), fix_row),
        "tf": (DataReader(dp, Topic(dp, "rt/tf", TFMessage), qos=reliable), tf_rows),
        "tracking_error": (DataReader(dp, Topic(dp, "rt/furrow/tracking_error", TrackingError),
                                      qos=reliable), error_row),
    }
    got = {k: [] for k in readers}
    got["tf_static"] = []
    cmd_vel = source = None
    if teleop:
        cmd_vel = DataWriter(dp, Topic(dp, "rt/cmd_vel", Twist))
        source = DataWriter(dp, Topic(dp, "rt/furrow/command_source", String))
    sent = {"twists": 0, "nan_twists": 0, "early_twists": 0, "first_ns": None, "last_ns": None,
            "early_ns": None, "source_sent_ns": None, "back_ns": None}

    def twist(v, w):
        cmd_vel.write(Twist(linear=Vector3(v, 0.0, 0.0), angular=Vector3(0.0, 0.0, w)))
        return time.time_ns()

    state = "listening"
    next_twist = 0.0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for k, (r, row) in readers.items():
            for m in r.take(N=1000):
                v = row(m)
                if k in ("tf", "tf_static"):
                    got[k].extend(v)
                else:
                    got[k].append(v)
        now = time.monotonic()
        if "tf_static" not in readers and len(got["odom"]) >= 100:
            readers["tf_static"] = (
                DataReader(dp, Topic(dp, "rt/tf_static", TFMessage), qos=latched), tf_rows)
        if teleop and state == "listening" and len(got["odom"]) >= 100:
            # Matched first: a volatile sample sent before discovery reaches nobody.
            if cmd_vel.get_matched_subscriptions() and source.get_matched_subscriptions():
                source.write(String(data="joystick"))
                sent["early_ns"] = time.time_ns()
                for _ in range(5):
                    twist(1.9, 0.0)
                    sent["early_twists"] += 1
                    time.sleep(0.02)
                state, switch_at = "early", time.monotonic() + 0.2
        if state == "early" and now >= switch_at:
            source.write(String(data="teleop"))
            sent["source_sent_ns"] = time.time_ns()
            state, next_twist = "driving", now + 0.2
            hold_end, middle = next_twist + teleop[2], next_twist + teleop[2] / 2
        if state == "driving" and now >= next_twist:
            if now >= hold_end:
                state, back_at = "silent", now + teleop[3]
            else:
                nan = sent["nan_twists"] == 0 and now >= middle
                t = twist(float("nan") if nan else teleop[0], teleop[1])
                sent["nan_twists" if nan else "twists"] += 1
                sent["first_ns"] = sent["first_ns"] or t
                sent["last_ns"] = t
                next_twist += 0.05
        if state == "silent" and now >= back_at:
            source.write(String(data="controller"))
            sent["back_ns"] = time.time_ns()
            state = "back"
        time.sleep(0.002)
    got["teleop"] = sent
    got["state"] = state
    json.dump(got, sys.stdout)


if __name__ == "__main__":
    main()
