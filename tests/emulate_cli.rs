//! `furrow emulate` as a process: it prints its device paths, streams the scenario's robot as
//! NMEA and an ODrive through pseudo-terminals, stops on SIGTERM or `--duration`, and rejects
//! bad arguments with a clear message.

mod common;
use common::{fresh_dir, root};
use furrow_control::geodesy::LocalFrame;
use furrow_hw_io::motor::odrive::{OdriveConfig, OdriveDriver};
use furrow_hw_io::motor::MotorDriver;
use furrow_hw_io::nmea::Sentence;
use furrow_hw_io::serial::{Backoff, NmeaInput, SerialConnector};
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn spawn(args: &[&str]) -> (Child, PathBuf, PathBuf) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_furrow"))
        .arg("emulate")
        .args(args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start furrow emulate");
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut paths = [PathBuf::new(), PathBuf::new()];
    for (i, key) in ["gps ", "motor "].iter().enumerate() {
        let mut line = String::new();
        out.read_line(&mut line).expect("read the device paths");
        let p = line
            .trim_end()
            .strip_prefix(key)
            .unwrap_or_else(|| panic!("expected {key:?}…, got {line:?}"));
        paths[i] = PathBuf::from(p);
    }
    let [gps, motor] = paths;
    (child, gps, motor)
}

/// Waits for the process to exit, at most `limit` (then kills it and fails).
fn wait(child: &mut Child, limit: Duration) -> std::process::ExitStatus {
    let until = Instant::now() + limit;
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if Instant::now() > until {
            let _ = child.kill();
            panic!("furrow emulate did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The field scenario through the real binary: drive the robot over the motor port, read the
/// GPS port, and compare each parsed fix with the plant truth the emulator wrote — the
/// difference is the configured receiver noise (σ = 1 cm), nothing else.
#[test]
fn emulated_field_robot_streams_its_true_position() {
    let dir = fresh_dir("emulate_field");
    let truth = dir.join("truth.csv");
    let (mut child, gps_path, motor_path) = spawn(&[
        "configs/field-circle-7m.toml",
        "--dir",
        dir.to_str().unwrap(),
        "--duration",
        "4",
        "--truth",
        truth.to_str().unwrap(),
        "--noise-bursts-per-s",
        "5",
        "--hdt",
    ]);
    assert_eq!(gps_path, dir.join("gps"));
    let mut gps = NmeaInput::new(
        SerialConnector {
            path: gps_path.clone(),
            baud: 115_200,
        },
        Backoff::default(),
    );
    let mut motor = OdriveDriver::new(
        SerialConnector {
            path: motor_path.clone(),
            baud: 115_200,
        },
        Backoff::default(),
        OdriveConfig {
            reply_timeout: Duration::from_millis(200),
            ..OdriveConfig::new(0.2)
        },
    )
    .unwrap();
    motor.enable().expect("enable the emulated ODrive");
    let mut sentences = Vec::new();
    let mut feedback = None;
    let until = Instant::now() + Duration::from_secs(30);
    while child.try_wait().unwrap().is_none() && Instant::now() < until {
        let _ = motor.set_wheel_speeds_mps(0.5, 0.5);
        if let Ok(f) = motor.read_feedback() {
            feedback = Some(f);
        }
        gps.poll(Duration::from_millis(20), |s| sentences.push(s));
    }
    let status = wait(&mut child, Duration::from_secs(10));
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    assert!(err.contains("epochs sent"), "{err}");
    // The symlinks are removed at exit.
    assert!(!gps_path.exists() && !motor_path.exists());

    let f = feedback.expect("motor feedback");
    // 0.5 m/s on 0.2 m wheels = 2.5 rad/s, reached through the 0.1 s motor lag.
    assert!((f.left_speed_radps - 2.5).abs() < 0.05, "{f:?}");

    let rows: Vec<Vec<f64>> = std::fs::read_to_string(&truth)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // 4 s at 5 Hz with 50 ms latency: epochs 0.2 … 3.8 s delivered (4.0 s is due at 4.05 s).
    assert_eq!(rows.len(), 19);
    let cfg =
        furrow_control::config::load(&root().join("configs/field-circle-7m.toml"), &[]).unwrap();
    let g0 = &cfg.gps;
    let frame = LocalFrame::new(g0.origin_lat_deg, g0.origin_lon_deg, g0.origin_alt_m);
    let mut matched = 0;
    for s in &sentences {
        let Sentence::Gga(g) = s else { continue };
        let tod = g.time.unwrap().seconds_of_day();
        let Some(r) = rows
            .iter()
            .find(|r| (r[1].rem_euclid(86_400.0) - tod).abs() < 0.004)
        else {
            continue;
        };
        let enu = frame.to_enu(
            g.lat_deg.unwrap(),
            g.lon_deg.unwrap(),
            g.altitude_msl_m.unwrap(),
        );
        // 5 σ of the 1 cm receiver noise: a per-value chance of 6e-7 of failing by noise.
        assert!(
            (enu.x - r[2]).abs() < 0.05 && (enu.y - r[3]).abs() < 0.05,
            "fix {enu} vs truth {r:?}"
        );
        matched += 1;
    }
    // The port is opened after the first epoch may have been sent; all later ones arrive.
    assert!(matched >= 17, "matched {matched} of {} epochs", rows.len());
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    let moved = (last[2] - first[2]).hypot(last[3] - first[3]);
    assert!(moved > 1.0, "the robot moved only {moved} m");
    assert!(gps.nmea_counters().accepted >= 4 * 17);
}

/// SIGTERM ends a run without `--duration` cleanly, with the summary.
#[test]
fn sigterm_stops_the_emulator() {
    let dir = fresh_dir("emulate_sigterm");
    let (mut child, gps, _) = spawn(&["configs/row-offset.toml", "--dir", dir.to_str().unwrap()]);
    assert!(gps.exists());
    std::thread::sleep(Duration::from_millis(300));
    let k = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let status = wait(&mut child, Duration::from_secs(10));
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{err}");
    assert!(err.contains("steps"), "{err}");
    assert!(!gps.exists());
}

fn fails_with(args: &[&str], expected: &[&str]) {
    let mut a = vec!["emulate"];
    a.extend_from_slice(args);
    common::fails_with(&a, expected);
}

#[test]
fn bad_arguments_are_reported() {
    let c = "configs/row-offset.toml";
    fails_with(&["configs/missing.toml"], &["configs/missing.toml"]);
    fails_with(
        &[c, "--fix", "great"],
        &["unknown fix quality \"great\"", "float"],
    );
    fails_with(&[c, "--fix-at", "10"], &["--fix-at \"10\"", "T=QUALITY"]);
    fails_with(&[c, "--gps-silent", "5"], &["START:DURATION"]);
    fails_with(
        &[c, "--motor-unplug", "a:1"],
        &["--motor-unplug", "seconds"],
    );
    fails_with(&[c, "--duration=-1"], &["--duration must be > 0"]);
    fails_with(&[c, "--set", "gps.rate_hz=0"], &["gps.rate_hz"]);
}
