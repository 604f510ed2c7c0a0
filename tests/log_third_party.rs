//! The log opens in a third-party reader: the Python `mcap` package with its protobuf support
//! (installed by .ci/run) decodes every channel through the schemas embedded in the file.

mod common;
use common::{fresh_dir, sim};
use std::process::Command;

#[test]
fn python_mcap_reads_every_channel() {
    let out = fresh_dir("third_party");
    let s = sim(
        "configs/field-circle-7m.toml",
        &out,
        &["sim.duration_s=10", "metrics.settle_s=0"],
    );
    let script = common::root().join("tests/support/read_mcap.py");
    let o = Command::new(common::python_with_mcap())
        .arg(&script)
        .arg(out.join("run.mcap"))
        .output()
        .expect("python3");
    assert!(
        o.status.success(),
        "python mcap reader failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let steps = s["steps"].as_u64().unwrap();
    assert_eq!(steps, 1000, "10 s at 100 Hz");
    let ch = &v["channels"];
    let count = |t: &str| {
        ch[t]["count"]
            .as_u64()
            .unwrap_or_else(|| panic!("no channel {t}: {v}"))
    };
    let schema = |t: &str| ch[t]["schema"].as_str().unwrap().to_string();
    // One message per control period on the control channels.
    for t in [
        "/pose",
        "/pose/truth",
        "/reference",
        "/command",
        "/tracking_error",
    ] {
        assert_eq!(count(t), steps, "{t}");
        assert_eq!(ch[t]["encoding"], "protobuf");
    }
    // Encoders at the control rate; RTK at 5 Hz for 10 s: epochs 0, 0.2, …, 9.8 delivered 50 ms
    // later, i.e. 50 fixes within the run.
    assert_eq!(count("/wheels"), steps);
    assert_eq!(count("/gps"), 50);
    assert_eq!(schema("/pose"), "furrow.PoseMsg");
    assert_eq!(schema("/command"), "furrow.CommandMsg");
    assert_eq!(schema("/tracking_error"), "furrow.TrackingErrorMsg");
    assert_eq!(schema("/foxglove/robot"), "foxglove.PoseInFrame");
    assert_eq!(schema("/foxglove/gps"), "foxglove.LocationFix");
    assert_eq!(schema("/foxglove/path"), "foxglove.SceneUpdate");
    assert_eq!(count("/foxglove/path"), 1);
    // Views at 50 Hz: every second control period.
    assert_eq!(count("/foxglove/robot"), steps / 2);
    // Decoded content: the first true pose is the configured start (7.1, 0) heading 95°.
    let first = &ch["/pose/truth"]["first"];
    assert!(
        (first["x"].as_f64().unwrap() - 7.1).abs() < 1e-12,
        "{first}"
    );
    assert!((first["theta"].as_f64().unwrap() - 95f64.to_radians()).abs() < 1e-12);
    // log time = the config's epoch (2026-05-01T00:00:00Z) at t = 0.
    assert_eq!(
        ch["/pose/truth"]["first_log_time"].as_u64().unwrap(),
        1_777_593_600_000_000_000
    );
    // The resolved config is in the file, and the summary section is written.
    assert!(
        v["metadata"]["furrow.config"]["config.toml"]
            .as_u64()
            .unwrap()
            > 100
    );
    assert_eq!(v["has_summary"], true);
}
