//! `furrow identify` recovers the plant a simulated log was driven on.
//!
//! Two plants, each on `field-rows.toml` (two passes and a headland turn, so the wheels run at
//! more than one curvature and slip per wheel separates from the track width), driven by smc:
//!
//! - a wet-ground robot whose wheels slip unequally (3 % and 6 %), whose real track is 4 %
//!   wider and whose real wheels 2 % smaller than configured, with 0.1 s motor lag and 2 cm,
//!   50 ms GNSS;
//! - a dry-ground robot with larger wheels (+2 %, so the wheels roll further than the encoders
//!   say), a 3 % narrower track, 0.25 s motor lag and 5 cm, 100 ms GNSS.
//!
//! Each identified value must cover the plant's within its reported 95 % interval, or lie
//! within 5 % of it (the bound), both measured against how far the plant departs
//! from a robot as configured (see `check`), so that a fit that returned the config would
//! fail. The plant's ground speed over encoder speed is `m_r·(1 − s)`:
//! a radius error and an equal slip cannot be told apart from GPS and encoders, so that
//! product is what is checked per wheel.

mod common;

use common::{fresh_dir, furrow, sim};
use serde_json::Value;

struct Plant {
    sets: &'static [&'static str],
    /// The wheels slip differently.
    unequal: bool,
    ground_scale: (f64, f64),
    track: f64,
    side_slip: f64,
    tau: f64,
    sigma: f64,
    latency: f64,
}

fn identified(dir: &str, sets: &[&str]) -> Value {
    let d = fresh_dir(dir);
    sim("configs/field-rows.toml", &d.join("run"), sets);
    let log = d.join("run/run.mcap");
    let out = d.join("id");
    let o = furrow(&[
        "identify",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let id: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identification.json")).unwrap())
            .unwrap();
    assert_eq!(id["rejected"], serde_json::json!([]), "{id:#}");
    // The fragment carries every value, and the scenario runs with it.
    let fragment = std::fs::read_to_string(out.join("plant.toml")).unwrap();
    let t: toml::Value = toml::from_str(&fragment).unwrap();
    let mut sets = Vec::new();
    for (section, keys) in [
        (
            "plant",
            &[
                "slip_ratio_left",
                "slip_ratio_right",
                "track_width_multiplier",
                "side_slip_gain_rad_per_mps2",
                "motor_time_constant_s",
            ][..],
        ),
        ("gps", &["noise_sigma_m", "latency_s"][..]),
    ] {
        for k in keys {
            let v = t[section][k]
                .as_float()
                .unwrap_or_else(|| panic!("{section}.{k} missing: {fragment}"));
            sets.push(format!("{section}.{k}={v:?}"));
        }
    }
    let set_refs: Vec<&str> = sets.iter().map(String::as_str).collect();
    sim(
        "configs/field-rows.toml",
        &d.join("with-fragment"),
        &set_refs,
    );
    id
}

/// `truth` must be recovered relative to how far it lies from `nominal` (the value of a
/// robot as configured: 1 for scales and multipliers, 0 for slip, lag, noise and latency), so
/// that a fit returning the nominal value fails: within the reported 95 % interval when that
/// interval is narrower than half the departure, or within 5 % of the departure.
fn check(id: &Value, pointer: &str, truth: f64, nominal: f64) {
    let e = id
        .pointer(pointer)
        .unwrap_or_else(|| panic!("{pointer} missing in {id:#}"));
    let (v, ci) = (e["value"].as_f64().unwrap(), e["ci95"].as_f64().unwrap());
    let departure = (truth - nominal).abs();
    assert!(
        departure > 0.0,
        "{pointer}: a plant at its nominal value tests nothing"
    );
    let covered = (v - truth).abs() <= ci && ci <= 0.5 * departure;
    let close = (v - truth).abs() <= 0.05 * departure;
    println!(
        "{pointer}: {v:.5} ± {ci:.2e} against {truth:.5} (nominal {nominal}): covered {covered}, \
         within 5 % of the departure {close}"
    );
    assert!(
        covered || close,
        "{pointer}: identified {v} ± {ci} (95 %), the plant's is {truth} (nominal {nominal})"
    );
}

fn recovers(dir: &str, p: &Plant) {
    let id = identified(dir, p.sets);
    // Passes and a turn: the data tell the wheels apart when, and only when, they differ.
    assert_eq!(id["wheels"]["per_wheel"], p.unequal, "{:#}", id["wheels"]);
    check(&id, "/wheels/ground_scale_left", p.ground_scale.0, 1.0);
    check(&id, "/wheels/ground_scale_right", p.ground_scale.1, 1.0);
    check(&id, "/track_width_multiplier", p.track, 1.0);
    check(&id, "/side_slip_gain", p.side_slip, 0.0);
    check(&id, "/motor_time_constant_s", p.tau, 0.0);
    check(&id, "/gnss/noise_sigma_m", p.sigma, 0.0);
    check(&id, "/gnss/latency_s", p.latency, 0.0);
}

#[test]
fn a_wet_robot_with_unequal_slip_and_the_wrong_geometry_is_recovered() {
    recovers(
        "identify_wet",
        &Plant {
            sets: &[
                "plant.slip_ratio_left=0.03",
                "plant.slip_ratio_right=0.06",
                "plant.track_width_multiplier=1.04",
                "plant.wheel_radius_multiplier=0.98",
                "gps.noise_sigma_m=0.02",
            ],
            unequal: true,
            ground_scale: (0.98 * (1.0 - 0.03), 0.98 * (1.0 - 0.06)),
            track: 1.04,
            // ground = "wet": 0.05 rad per m/s² (PlantConfig::slip).
            side_slip: 0.05,
            tau: 0.1,
            sigma: 0.02,
            latency: 0.05,
        },
    );
}

#[test]
fn a_dry_robot_with_large_wheels_and_a_slow_receiver_is_recovered() {
    recovers(
        "identify_dry",
        &Plant {
            sets: &[
                "plant.ground=\"dry\"",
                "plant.wheel_radius_multiplier=1.02",
                "plant.track_width_multiplier=0.97",
                "plant.motor_time_constant_s=0.25",
                "gps.noise_sigma_m=0.05",
                "gps.latency_s=0.1",
                "sim.seed=5",
            ],
            unequal: false,
            // dry: 1 % slip on both wheels, 0.01 rad per m/s².
            ground_scale: (1.02 * 0.99, 1.02 * 0.99),
            track: 0.97,
            side_slip: 0.01,
            tau: 0.25,
            sigma: 0.05,
            latency: 0.1,
        },
    );
}

#[test]
fn a_log_without_its_config_or_of_another_tool_is_refused_by_name() {
    let d = fresh_dir("identify_bad");
    let not_mcap = d.join("notes.txt");
    std::fs::write(&not_mcap, "not a log").unwrap();
    common::fails_with(
        &[
            "identify",
            not_mcap.to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
        ],
        &["notes.txt", "not an MCAP file"],
    );
    // An MCAP file another tool wrote: a channel, no Furrow config record.
    let foreign = d.join("foreign.mcap");
    common::foreign_mcap(&foreign);
    common::fails_with(
        &[
            "identify",
            foreign.to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
        ],
        &["foreign.mcap", "furrow.config"],
    );
}
