"""Reads a bag written by `furrow export --ros2` with two third-party ROS 2 readers and the log
it came from with the `mcap` protobuf reader, none of them Furrow code, and prints JSON:

{"log": {topic: count},
 "rosbags": {topic: {"type", "count", "durability", "reliability"}},
 "mcap_ros2": {topic: {"type", "count"}},
 "worst": {what: largest |difference| between the bag and the log},
 "mismatched": {"stamps": n}, "files": [bag files], "qualities": [GGA qualities in the log]}

- rosbags (`AnyReader`, types from the bag's own `ros2msg` definitions) deserialises every
  message of every topic;
- mcap-ros2-support (`read_ros2_messages`) decodes every message from the schemas in the file;
- each bag message is matched, in order, with the log message it came from, and the fields
  compared: poses (x, y, yaw from the quaternion, speeds, variances), fixes (latitude,
  longitude, altitude, σ², the status nmea_navsat_driver gives the GGA quality), commands and
  tracking errors; stamps must equal the log's `valid_ns` exactly (counted as mismatches).
"""
import json
import math
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from mcap_ros2.reader import read_ros2_messages
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

# nmea_navsat_driver's GGA quality -> NavSatStatus.status (no fix -1, fix 0, SBAS 1, GBAS 2).
STATUS = {0: -1, 1: 0, 2: 1, 4: 2, 5: 2}


def log_messages(path):
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, m in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append(m)
    return out


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def stamp(h):
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


def main(log_path, bag_dir):
    log = log_messages(log_path)
    worst = {}
    mismatched = {"stamps": 0}

    def diff(what, a, b):
        worst[what] = max(worst.get(what, 0.0), abs(a - b))

    def same_stamp(h, ns):
        if stamp(h) != ns:
            mismatched["stamps"] += 1

    def odom(m, p, what):
        same_stamp(m.header, p.valid_ns)
        q = m.pose.pose.orientation
        diff(what + ".x", m.pose.pose.position.x, p.x)
        diff(what + ".y", m.pose.pose.position.y, p.y)
        diff(what + ".yaw", wrap(2 * math.atan2(q.z, q.w) - p.theta), 0.0)
        diff(what + ".v", m.twist.twist.linear.x, p.v)
        diff(what + ".omega", m.twist.twist.angular.z, p.omega)
        diff(what + ".var_x", m.pose.covariance[0], p.var_x)
        diff(what + ".var_y", m.pose.covariance[7], p.var_y)
        diff(what + ".var_theta", m.pose.covariance[35], p.var_theta)

    def fix(m, g):
        same_stamp(m.header, g.valid_ns)
        diff("fix.latitude", m.latitude, g.latitude_deg)
        diff("fix.longitude", m.longitude, g.longitude_deg)
        diff("fix.altitude", m.altitude, g.altitude_m)
        diff("fix.variance", m.position_covariance[0], g.sigma_m**2)
        diff("fix.variance_up", m.position_covariance[8], (2 * g.sigma_m) ** 2)
        diff("fix.status", m.status.status, STATUS.get(g.quality, 0))

    def cmd(m, c):
        diff("cmd_vel.v", m.linear.x, c.v)
        diff("cmd_vel.omega", m.angular.z, c.omega)

    def err(m, e):
        same_stamp(m.header, e.valid_ns)
        for f in ["x_e", "y_e", "theta_e", "position_error", "cross_track", "path_s"]:
            diff("tracking_error." + f, getattr(m, f), getattr(e, f))

    def tf(m, p):
        (t,) = m.transforms
        same_stamp(t.header, p.valid_ns)
        diff("tf.x", t.transform.translation.x, p.x)
        diff("tf.y", t.transform.translation.y, p.y)
        r = t.transform.rotation
        diff("tf.yaw", wrap(2 * math.atan2(r.z, r.w) - p.theta), 0.0)

    checks = {
        "/odom": ("/pose", lambda m, p: odom(m, p, "odom")),
        "/ground_truth/odom": ("/pose/truth", lambda m, p: odom(m, p, "truth")),
        "/tf": ("/pose", tf),
        "/fix": ("/gps", fix),
        "/cmd_vel": ("/command", cmd),
        "/furrow/tracking_error": ("/tracking_error", err),
    }

    rb = {}
    store = get_typestore(Stores.ROS2_HUMBLE)
    with AnyReader([Path(bag_dir)], default_typestore=store) as reader:
        for c in reader.connections:
            q = c.ext.offered_qos_profiles[0]
            rb[c.topic] = {
                "type": c.msgtype,
                "count": 0,
                "durability": q.durability.name,
                "reliability": q.reliability.name,
            }
        index = {}
        for c, _, raw in reader.messages():
            m = reader.deserialize(raw, c.msgtype)
            rb[c.topic]["count"] += 1
            if c.topic in checks:
                source, check = checks[c.topic]
                i = index.get(c.topic, 0)
                index[c.topic] = i + 1
                check(m, log[source][i])
            elif c.topic == "/tf_static":
                (t,) = m.transforms
                rb[c.topic]["frames"] = [t.header.frame_id, t.child_frame_id]

    mr = {}
    bags = sorted(Path(bag_dir).glob("*.mcap"))
    for path in bags:
        for m in read_ros2_messages(str(path)):
            e = mr.setdefault(m.channel.topic, {"type": m.schema.name, "count": 0})
            e["count"] += 1
            if m.channel.topic == "/odom" and e["count"] == 1:
                # The first odometry again, decoded by the second reader.
                odom(m.ros_msg, log["/pose"][0], "odom_mcap_ros2")

    json.dump(
        {
            "log": {t: len(v) for t, v in log.items()},
            "rosbags": rb,
            "mcap_ros2": mr,
            "worst": worst,
            "mismatched": mismatched,
            "files": [p.name for p in bags],
            "qualities": sorted({g.quality for g in log.get("/gps", [])}),
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
