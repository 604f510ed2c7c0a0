//! The fits of `furrow report` recover the coefficients the simulated plant was given.
//!
//! Scenario: the paper's sine path (amplitude 1 m, wavelength 2π m, so curvature up to 1/m)
//! driven at 1 m/s by the Kanayama law, 100 Hz control, noise-free 5 Hz GPS (so the fits'
//! scatter is the model's, not the receiver's). The sine's varying curvature spreads the lateral
//! acceleration over ±1 m/s², which separates the side-slip slope from a heading bias.
//!
//! Tolerances: the GPS speed is a chord over 0.2 s, corrected to the arc by `1/sinc(Δθ/2)`
//! (exact for constant `v, ω`); what is left is the encoders' tick quantisation (±1 tick in
//! about 870 per interval at 1 m/s, 0.1 %, averaging down over ~170 intervals) and `v, ω`
//! changing within an interval: slip ratios within 2e−4, multipliers within 0.1 %. The
//! side-slip angle compares the chord's direction with the mid-time heading, which is exact
//! only for constant `ω`: gain within 1 %.

mod common;

use common::{fresh_dir, num, sim};
use serde_json::Value;
use std::path::Path;

const SCENARIO: [&str; 4] = [
    "controller.kind=kanayama",
    "reference.speed_mps=1.0",
    "sim.control_period_s=0.01",
    "gps.noise_sigma_m=0",
];

fn report_json(log: &Path, out: &Path) -> Value {
    let o = common::furrow(&[
        "report",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn run(dir: &str, extra: &[&str]) -> Value {
    let d = fresh_dir(dir);
    let mut sets: Vec<&str> = SCENARIO.to_vec();
    sets.extend_from_slice(extra);
    sim("configs/paper-sine.toml", &d.join("s"), &sets);
    report_json(&d.join("s/run.mcap"), &d.join("r"))
}

#[test]
fn lateral_slip_gain_is_recovered() {
    for (k, dir) in [(0.02, "report_fits_side_002"), (0.1, "report_fits_side_01")] {
        let j = run(dir, &[&format!("plant.side_slip_gain_rad_per_mps2={k}")]);
        let g = num(&j, "/fits/lateral_slip/side_slip_gain_rad_per_mps2");
        let se = num(&j, "/fits/lateral_slip/side_slip_gain_std_error");
        assert!((g - k).abs() < 0.01 * k, "gain {g} ± {se}, plant {k}");
        assert!(se < 0.01 * k, "standard error {se} too large to test {k}");
        assert!(num(&j, "/fits/lateral_slip/fit/r_squared") > 0.95);
        // No heading bias in the simulation: the intercept is within 1 mrad of 0.
        let c0 = j
            .pointer("/fits/lateral_slip/fit/coefficients/0")
            .unwrap()
            .as_f64()
            .unwrap();
        assert!(c0.abs() < 1e-3, "intercept {c0}");
    }
}

#[test]
fn per_wheel_slip_ratios_are_recovered() {
    let j = run(
        "report_fits_slip",
        &["plant.slip_ratio_left=0.03", "plant.slip_ratio_right=0.08"],
    );
    let l = num(&j, "/fits/longitudinal_slip/left/mean/coefficients/0");
    let r = num(&j, "/fits/longitudinal_slip/right/mean/coefficients/0");
    assert!((l - 0.03).abs() < 2e-4, "left {l}");
    assert!((r - 0.08).abs() < 2e-4, "right {r}");
    // The plant's slip ratio is constant: no dependence on acceleration or speed (each slope
    // within 3 standard errors of 0).
    for w in ["left", "right"] {
        let f = j
            .pointer(&format!("/fits/longitudinal_slip/{w}/vs_accel_speed"))
            .filter(|v| !v.is_null())
            .unwrap_or_else(|| panic!("{w}: regression on acceleration and speed not fitted"));
        for i in 1..3 {
            let c = f["coefficients"][i].as_f64().unwrap();
            let se = f["std_errors"][i].as_f64().unwrap();
            assert!(c.abs() < 3.0 * se, "{w} slope {i}: {c} ± {se}");
        }
    }
}

#[test]
fn equal_slip_gives_the_wheel_radius_multiplier() {
    // Equal slip s scales every wheel's ground speed by 1 − s: odometry needs the wheel radius
    // × 0.94 and the track width unchanged.
    let j = run(
        "report_fits_radius",
        &["plant.slip_ratio_left=0.06", "plant.slip_ratio_right=0.06"],
    );
    let mr = num(&j, "/fits/kinematic_calibration/wheel_radius_multiplier");
    let mb = num(&j, "/fits/kinematic_calibration/track_width_multiplier");
    assert!((mr - 0.94).abs() < 0.001 * 0.94, "radius × {mr}");
    assert!((mb - 1.0).abs() < 0.001, "track × {mb}");
}

/// The robot's real track is 0.66 m but its config says 0.60 m: the calibration must report
/// track width × 1.1. The log of a 0.66 m run gets the 0.60 m config by changing the two
/// characters in its `furrow.config` record (the same length, so no offset moves) and clearing
/// the data-section CRC (0 means "not computed" in MCAP).
#[test]
fn a_wrong_track_width_is_found() {
    let d = fresh_dir("report_fits_track");
    let mut sets: Vec<&str> = SCENARIO.to_vec();
    sets.push("robot.track_width_m=0.66");
    sim("configs/paper-sine.toml", &d.join("s"), &sets);
    let mut b = std::fs::read(d.join("s/run.mcap")).unwrap();
    let from = b"track_width_m = 0.66";
    let at: Vec<usize> = (0..b.len() - from.len())
        .filter(|&i| &b[i..i + from.len()] == from)
        .collect();
    assert_eq!(at.len(), 1, "the config record holds the track width once");
    b[at[0]..at[0] + from.len()].copy_from_slice(b"track_width_m = 0.60");
    // DataEnd: opcode 0x0F, length 4, then the CRC, right before the summary section, whose
    // offset is in the footer (28 bytes before the 8-byte end magic: opcode, length, offset).
    let n = b.len();
    let footer = n - 8 - 29;
    assert_eq!(b[footer], 0x02, "footer opcode");
    let summary_start = u64::from_le_bytes(b[footer + 9..footer + 17].try_into().unwrap()) as usize;
    let de = summary_start - 13;
    assert_eq!(
        &b[de..de + 9],
        &[0x0f, 4, 0, 0, 0, 0, 0, 0, 0],
        "DataEnd record"
    );
    b[de + 9..de + 13].copy_from_slice(&[0; 4]);
    let log = d.join("patched.mcap");
    std::fs::write(&log, &b).unwrap();
    let j = report_json(&log, &d.join("r"));
    let mb = num(&j, "/fits/kinematic_calibration/track_width_multiplier");
    let mr = num(&j, "/fits/kinematic_calibration/wheel_radius_multiplier");
    assert!((mb - 1.1).abs() < 0.001 * 1.1, "track × {mb}");
    assert!((mr - 1.0).abs() < 0.001, "radius × {mr}");
}
