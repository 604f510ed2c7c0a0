//! `furrow replay` re-runs a logged scenario on the simulator and says how close it came.

mod common;

use common::{assert_same_messages, fails_with, fresh_dir, furrow, sim};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn replay(log: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "replay",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = furrow(&args);
    assert!(
        o.status.success(),
        "furrow {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(out.join("replay.json")).unwrap()).unwrap()
}

fn logged(dir: &str, config: &str, sets: &[&str]) -> (PathBuf, PathBuf) {
    let d = fresh_dir(dir);
    sim(config, &d.join("run"), sets);
    (d.join("run/run.mcap"), d)
}

/// The log's own config and plant reproduce it message for message: checked by Furrow's
/// reader (`replay.json`) and, independently, by the `mcap` crate on the two files' bytes.
#[test]
fn a_lockstep_log_replayed_on_its_own_plant_is_reproduced_bit_for_bit() {
    let (log, d) = logged("replay_own", "configs/field-rows.toml", &[]);
    let r = replay(&log, &d.join("replay"), &[]);
    assert_eq!(r["plant"], "logged");
    assert_eq!(r["fidelity"]["own_config"], true);
    assert_eq!(r["fidelity"]["messages"]["identical"], true, "{r:#}");
    assert_eq!(r["fidelity"]["p95_relative_difference"].as_f64(), Some(0.0));
    assert_same_messages(&log, &d.join("replay/run.mcap"));
}

/// On the plant identified from the log (the wet robot of `tests/identify.rs`), the replay's
/// cross-track p95 is within the 10 % fidelity bound of the log's, though not its messages
/// (the identified values differ from the plant's in their last digits).
#[test]
fn a_replay_on_the_identified_plant_is_within_the_fidelity_bound() {
    let (log, d) = logged(
        "replay_identified",
        "configs/field-rows.toml",
        &[
            "plant.slip_ratio_left=0.03",
            "plant.slip_ratio_right=0.06",
            "plant.track_width_multiplier=1.04",
            "gps.noise_sigma_m=0.02",
        ],
    );
    let out = d.join("replay");
    let r = replay(&log, &out, &["--plant", "identified"]);
    let f = &r["fidelity"];
    let rel = f["p95_relative_difference"].as_f64().unwrap();
    println!(
        "log p95 {} m, replay p95 {} m: {:+.2} %",
        f["logged"]["cross_track_p95_m"],
        f["replay"]["cross_track_p95_m"],
        100.0 * rel
    );
    assert!(rel.abs() <= 0.10, "{f:#}");
    assert_eq!(f["within_bound"], true);
    assert_eq!(f["messages"]["identical"], false);
    for file in [
        "plant.toml",
        "identification.json",
        "replay.md",
        "report/report.md",
    ] {
        assert!(out.join(file).exists(), "{file} missing");
    }
    // The control: the same log replayed on the robot the config describes before anything
    // is identified (the wet preset's 5 % on both wheels, the configured track) is far outside
    // the bound, so the bound tells a right plant from a plausible wrong one.
    let r = replay(
        &log,
        &d.join("nominal"),
        &[
            "--plant",
            "logged",
            "--set",
            "plant.slip_ratio_left=0.05",
            "--set",
            "plant.slip_ratio_right=0.05",
            "--set",
            "plant.track_width_multiplier=1.0",
        ],
    );
    let nominal = r["fidelity"]["p95_relative_difference"].as_f64().unwrap();
    println!("on the nominal plant: {:+.1} %", 100.0 * nominal);
    assert!(nominal.abs() > 0.10, "{:#}", r["fidelity"]);
    assert_eq!(r["fidelity"]["within_bound"], false);
}

/// Another controller on the same log: the report puts both runs side by side, and the
/// replay is said to differ.
#[test]
fn a_counterfactual_replay_is_compared_side_by_side() {
    let (log, d) = logged("replay_counterfactual", "configs/field-circle-7m.toml", &[]);
    let out = d.join("replay");
    let r = replay(&log, &out, &["--set", "controller.kind=smc"]);
    assert_eq!(r["fidelity"]["own_config"], false);
    assert_eq!(r["fidelity"]["messages"]["identical"], false);
    let (a, b) = (
        r["fidelity"]["logged"]["cross_track_p95_m"]
            .as_f64()
            .unwrap(),
        r["fidelity"]["replay"]["cross_track_p95_m"]
            .as_f64()
            .unwrap(),
    );
    // The paper's law as printed stays decimetres off this circle, smc centimetres
    // (README, docs/paper.md): the counterfactual shows it.
    assert!(a > 0.2 && b < 0.05, "xue2018 {a} m, smc {b} m");
    let report = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    assert!(report.contains("## Comparison"), "{report}");
    assert!(
        report.contains("| xue2018 |") && report.contains("| smc |"),
        "{report}"
    );
    assert!(out.join("replay.md").exists());
}

/// A log cut in the middle is replayed up to where it ends, and the result says so.
#[test]
fn a_truncated_log_is_replayed_up_to_its_end() {
    let (log, d) = logged("replay_truncated", "configs/field-circle-7m.toml", &[]);
    let bytes = std::fs::read(&log).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let r = replay(&cut, &d.join("replay"), &[]);
    let t = r["truncated_at_s"].as_f64().expect("truncation reported");
    assert!(t > 10.0 && t < 100.0, "{t}");
    let dur = r["fidelity"]["replay"]["duration_s"].as_f64().unwrap();
    assert!((dur - t).abs() < 1e-9, "replayed {dur} s of {t}");
    let md = std::fs::read_to_string(d.join("replay/replay.md")).unwrap();
    assert!(md.contains("ends early"), "{md}");
}

/// A log without its config, another tool's log and a bad override are refused by name
/// before anything is written.
#[test]
fn bad_input_is_refused_before_anything_is_written() {
    let d = fresh_dir("replay_bad");
    let foreign = d.join("foreign.mcap");
    common::foreign_mcap(&foreign);
    let out = d.join("out");
    let o = out.to_str().unwrap();
    fails_with(
        &["replay", foreign.to_str().unwrap(), "--out", o],
        &["foreign.mcap", "furrow.config"],
    );
    let text = d.join("config.toml");
    std::fs::copy(common::root().join("configs/field-rows.toml"), &text).unwrap();
    fails_with(
        &["replay", text.to_str().unwrap(), "--out", o],
        &["config.toml", "not an MCAP file"],
    );
    let (log, _) = logged("replay_bad_log", "configs/paper-circle.toml", &[]);
    fails_with(
        &[
            "replay",
            log.to_str().unwrap(),
            "--out",
            o,
            "--set",
            "controller.k9=1",
        ],
        &["cannot replay", "k9"],
    );
    assert!(!out.exists(), "an output directory was created");
}
