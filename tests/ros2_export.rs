//! `furrow export --ros2`: the bag is read by two ROS 2 readers that are not ours (rosbags and
//! mcap-ros2-support), message for message against the log read by the `mcap` protobuf reader.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::{fresh_dir, furrow, sim};

/// Bag topic, its ROS 2 type, and the log channel each message comes from.
const TOPICS: [(&str, &str, &str); 6] = [
    ("/odom", "nav_msgs/msg/Odometry", "/pose"),
    ("/ground_truth/odom", "nav_msgs/msg/Odometry", "/pose/truth"),
    ("/tf", "tf2_msgs/msg/TFMessage", "/pose"),
    ("/cmd_vel", "geometry_msgs/msg/Twist", "/command"),
    ("/fix", "sensor_msgs/msg/NavSatFix", "/gps"),
    (
        "/furrow/tracking_error",
        "furrow_msgs/msg/TrackingError",
        "/tracking_error",
    ),
];

/// `furrow export --ros2 LOG --out BAG`.
fn export(log: &Path, bag: &Path) -> Output {
    furrow(&[
        "export",
        "--ros2",
        log.to_str().unwrap(),
        "--out",
        bag.to_str().unwrap(),
    ])
}

/// The RTK-float scenario, so the fixes have more than one quality and the status mapping is
/// exercised; every message deserialises in both readers, counts and types match the log's
/// channels, and every field agrees with the log's to 1e-9 (the only difference allowed is
/// the rounding of the heading through a quaternion), stamps exactly.
#[test]
fn an_exported_bag_reads_in_rosbags_and_mcap_ros2_as_the_log() {
    let out = fresh_dir("ros2_export");
    sim("configs/field-float.toml", &out, &["sim.duration_s=40"]);
    let log = out.join("run.mcap");
    let bag = out.join("bag");
    let o = export(&log, &bag);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let o = Command::new(common::python_with_mcap())
        .arg(common::root().join("tests/support/check_ros2_bag.py"))
        .arg(&log)
        .arg(&bag)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();

    let qualities = v["qualities"].as_array().unwrap();
    assert!(qualities.len() >= 2, "one fix quality only: {qualities:?}");
    for (topic, ty, source) in TOPICS {
        let n = v["log"][source].as_u64().unwrap();
        assert!(n > 0, "{source} empty");
        for reader in ["rosbags", "mcap_ros2"] {
            assert_eq!(v[reader][topic]["type"], ty, "{reader} {topic}");
            assert_eq!(
                v[reader][topic]["count"], n,
                "{reader} {topic} against {source}"
            );
        }
        assert_eq!(v["rosbags"][topic]["durability"], "VOLATILE", "{topic}");
        // The command's table: the topic, its type and its count on one line.
        let words: Vec<&str> = stdout
            .lines()
            .map(|l| l.split_whitespace().collect::<Vec<_>>())
            .find(|w| w.first() == Some(&topic))
            .unwrap_or_default();
        assert_eq!(words, [topic, ty, &n.to_string()], "{stdout}");
    }
    let st = &v["rosbags"]["/tf_static"];
    assert_eq!(st["count"], 1);
    assert_eq!(
        st["durability"], "TRANSIENT_LOCAL",
        "late subscribers get map → odom"
    );
    assert_eq!(st["frames"], serde_json::json!(["map", "odom"]));
    assert_eq!(v["mcap_ros2"]["/tf_static"]["count"], 1);
    let worst = v["worst"].as_object().unwrap();
    // Each compared group, poses through both readers.
    for what in [
        "odom.x",
        "odom.yaw",
        "odom.var_y",
        "truth.y",
        "tf.yaw",
        "fix.latitude",
        "fix.status",
        "fix.variance_up",
        "cmd_vel.omega",
        "tracking_error.cross_track",
        "odom_mcap_ros2.x",
    ] {
        assert!(worst.contains_key(what), "{what} not compared: {worst:?}");
    }
    for (what, d) in worst {
        assert!(d.as_f64().unwrap() <= 1e-9, "{what} differs by {d}");
    }
    assert_eq!(v["mismatched"]["stamps"], 0);
    assert_eq!(v["files"], serde_json::json!(["bag_0.mcap"]));
}

/// What `furrow export` refuses, each with the path and what to do, leaving what was there.
#[test]
fn an_export_never_overwrites_and_names_what_is_wrong() {
    let out = fresh_dir("ros2_export_refused");
    sim(
        "configs/paper-circle.toml",
        &out,
        &["sim.duration_s=2", "metrics.settle_s=0"],
    );
    let log = out.join("run.mcap");
    let log = log.to_str().unwrap();

    // An existing destination is left as it was.
    let taken = out.join("taken");
    std::fs::create_dir(&taken).unwrap();
    std::fs::write(taken.join("keep.txt"), "mine").unwrap();
    let t = taken.to_str().unwrap();
    common::fails_with(
        &["export", "--ros2", log, "--out", t],
        &[t, "already exists", "--out"],
    );
    assert_eq!(
        std::fs::read_to_string(taken.join("keep.txt")).unwrap(),
        "mine"
    );

    // Not a log: the file is named, and no bag or staging directory is left.
    let bad = out.join("notes.mcap");
    std::fs::write(&bad, "not a log").unwrap();
    let b = bad.to_str().unwrap();
    let dest = out.join("from_notes");
    common::fails_with(
        &["export", "--ros2", b, "--out", dest.to_str().unwrap()],
        &[b, "not an MCAP file"],
    );
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.contains("from_notes"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");

    // No format named.
    common::fails_with(&["export", log], &["--ros2"]);

    // The default destination is beside the log.
    let o = furrow(&["export", "--ros2", log]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("run_ros2/metadata.yaml").is_file());
    assert!(out.join("run_ros2/run_ros2_0.mcap").is_file());
}

/// A log cut in the middle (a robot switched off) is exported up to the cut, with the
/// report's warning, and the bag still opens and deserialises.
#[test]
fn a_cut_log_is_exported_up_to_its_cut() {
    let out = fresh_dir("ros2_export_cut");
    sim("configs/paper-circle.toml", &out, &["sim.duration_s=20"]);
    let full = out.join("run.mcap");
    let bytes = std::fs::read(&full).unwrap();
    let cut = out.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let count = |log: &Path, bag: &str, warned: bool| -> u64 {
        let bag = out.join(bag);
        let o = export(log, &bag);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert_eq!(err.contains("warning"), warned, "{err}");
        let o = Command::new(common::python_with_mcap())
            .args([
                "-c",
                "import sys, pathlib\n\
                 from rosbags.highlevel import AnyReader\n\
                 with AnyReader([pathlib.Path(sys.argv[1])]) as r:\n\
                 \x20   print(sum(1 for c, t, raw in r.messages() if r.deserialize(raw, c.msgtype)))",
            ])
            .arg(&bag)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).trim().parse().unwrap()
    };
    let whole = count(&full, "full_bag", false);
    let part = count(&cut, "cut_bag", true);
    // Half the file holds some of the messages, not all.
    assert!(part > 0 && part < whole, "{part} of {whole} messages");
}
