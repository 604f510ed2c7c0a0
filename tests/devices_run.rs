//! The whole stack on serial devices: `furrow emulate` (an RTK receiver and an ODrive on
//! pseudo-terminals, the plant behind them) driven by `furrow run` with `hw.kind = "serial"`,
//! through the same code that drives real devices. Tracking is judged on the emulator's truth
//! (the plant's position at every GPS epoch), which hw-io never sees.
//!
//! Each run has its own iceoryx2 prefix and leaves nothing in /dev/shm; the runs go one at a
//! time (seven processes on a 2-core machine, in real time).

mod common;
use common::emulator::Emulator;
use common::{assert_no_shm, decode_flat, f, fresh_dir, mcap_messages, num, u};
use std::collections::BTreeMap;
use std::process::Command;

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

const CONFIG: &str = "configs/field-circle-7m.toml";
/// The field circle: centre (0, 0), radius 7 m; its settle time (s).
const RADIUS: f64 = 7.0;
const SETTLE_S: f64 = 10.0;
const DT_NS: u64 = 10_000_000;

/// A serial run of `duration_s` against a fresh emulator with `emu_args`.
struct SerialRun {
    log: BTreeMap<String, Vec<(u64, u64, Vec<u8>)>>,
    summary: serde_json::Value,
    stderr: String,
    emu_stderr: String,
    truth: Vec<(f64, f64, f64)>,
    /// Unix time (ns) of period 0.
    origin_ns: u64,
}

fn serial_run(name: &str, duration_s: f64, emu_args: &[&str], sets: &[&str]) -> SerialRun {
    let _one_at_a_time = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = fresh_dir(name);
    let out = dir.join("out");
    let prefix = format!("furrow_test_{name}_{}_", std::process::id());
    let emu = Emulator::start(CONFIG, &dir, emu_args);
    let mut c = Command::new(env!("CARGO_BIN_EXE_furrow"));
    c.current_dir(common::root())
        .args([
            "run",
            CONFIG,
            "--out",
            out.to_str().unwrap(),
            "--prefix",
            &prefix,
        ])
        .arg("--quiet")
        .args(emu.hw_sets().iter().flat_map(|s| ["--set", s]))
        .arg("--set")
        .arg(format!("sim.duration_s={duration_s}"));
    for s in sets {
        c.args(["--set", s]);
    }
    let o = c.output().unwrap();
    let (emu_stderr, truth) = emu.finish();
    let stderr = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "furrow run: {stderr}");
    assert_no_shm(&prefix);
    let log = mcap_messages(&out.join("run.mcap"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // CommandMsg: 1 seq, 2 valid_ns = the period's start.
    let c0 = decode_flat(&log["/command"][0].2);
    let origin_ns = u(&c0, 2) - u(&c0, 1) * DT_NS;
    SerialRun {
        log,
        summary,
        stderr,
        emu_stderr,
        truth,
        origin_ns,
    }
}

impl SerialRun {
    fn messages(&self, topic: &str) -> Vec<BTreeMap<u32, common::Field>> {
        self.log
            .get(topic)
            .map(|v| v.iter().map(|(_, _, d)| decode_flat(d)).collect())
            .unwrap_or_default()
    }

    /// Seconds of run time of a unix ns stamp.
    fn t(&self, ns: u64) -> f64 {
        (ns as f64 - self.origin_ns as f64) * 1e-9
    }

    /// Cross-track p95 of the plant's truth (distance to the circle) after the settle time.
    fn truth_p95(&self, duration_s: f64) -> (f64, usize) {
        let o = self.origin_ns as f64 * 1e-9;
        let mut e: Vec<f64> = self
            .truth
            .iter()
            .filter(|(t, _, _)| *t >= o + SETTLE_S && *t <= o + duration_s)
            .map(|(_, x, y)| (x.hypot(*y) - RADIUS).abs())
            .collect();
        e.sort_by(f64::total_cmp);
        let n = e.len();
        assert!(n > 0, "no truth rows in the run");
        (e[((n - 1) as f64 * 0.95).round() as usize], n)
    }

    /// The last `/status/devices` message.
    fn devices(&self) -> BTreeMap<u32, common::Field> {
        self.messages("/status/devices")
            .pop()
            .expect("a /status/devices message")
    }

    /// Statuses of `process` (0 hw-io, 1 estimator, 3 controller): (run time, flags).
    fn status_flags(&self, process: u64) -> Vec<(f64, u64)> {
        // StatusMsg: 3 publish_ns, 4 process, 10 flags.
        self.messages("/status")
            .iter()
            .filter(|m| u(m, 4) == process)
            .map(|m| (self.t(u(m, 3)), u(m, 10)))
            .collect()
    }

    /// /latency: (run time of the period, applied v).
    fn applied(&self) -> Vec<(f64, f64)> {
        // LatencyMsg: 2 valid_ns, 7 applied_v.
        self.messages("/latency")
            .iter()
            .map(|m| (self.t(u(m, 2)), f(m, 7)))
            .collect()
    }
}

/// DeviceStatusMsg field numbers (declaration order).
mod dev {
    pub const GPS_UP: u32 = 4;
    pub const NMEA_SENTENCES: u32 = 7;
    pub const BAD_CHECKSUM: u32 = 8;
    pub const TOO_LONG: u32 = 9;
    pub const GARBAGE_BYTES: u32 = 11;
    pub const FIXES: u32 = 12;
    pub const LAST_QUALITY: u32 = 16;
    pub const MOTOR_UP: u32 = 17;
    pub const MOTOR_REOPENS: u32 = 18;
    pub const MOTOR_FEEDBACK_OK: u32 = 21;
    pub const MOTOR_ENABLES: u32 = 25;
}

/// A number after `label` in the emulator's summary line (`GPS 99 epochs sent`).
fn emu_count(s: &str, before: &str) -> u64 {
    let i = s
        .find(before)
        .unwrap_or_else(|| panic!("{before:?} in {s}"));
    s[..i]
        .split_whitespace()
        .last()
        .and_then(|w| w.trim_start_matches('(').parse().ok())
        .unwrap_or_else(|| panic!("count before {before:?} in {s}"))
}

#[test]
fn serial_run_tracks_within_20_percent_of_the_simulated_hw_io() {
    // smc: xue2018's saturated chatter makes its p95 depend on timing itself (see
    // runtime_faults), which is not what this compares.
    let d = 30.0;
    let run = serial_run("dev_e2e", d, &[], &["controller.kind=smc"]);
    let (p95, n) = run.truth_p95(d);
    // 20 s after settling at 5 Hz: about 100 epochs.
    assert!(n >= 90, "{n} truth rows");
    let sim_dir = fresh_dir("dev_e2e_sim");
    let sim = common::sim(
        CONFIG,
        &sim_dir,
        &["controller.kind=smc", "sim.duration_s=30"],
    );
    let sim_p95 = num(&sim, "/cross_track_error_m/p95");
    assert!(
        (p95 - sim_p95).abs() <= 0.2 * sim_p95,
        "serial p95 {p95} vs simulated hw-io {sim_p95}"
    );
    // Every period ran, nothing was lost on the control path, and the log says the summary
    // comes from the estimate (no truth on real hardware).
    assert_eq!(run.log["/command"].len(), 3000);
    assert_eq!(num(&run.summary, "/messages_lost"), 0.0);
    assert_eq!(run.summary["error_source"], "estimate");
    assert!(!run.log.contains_key("/pose/truth"));
    // The devices as hw-io saw them: RTK fixed (4), one fix per epoch, a feedback reading per
    // period bar the odd reply timeout.
    let dv = run.devices();
    assert_eq!(u(&dv, dev::GPS_UP), 1);
    assert_eq!(u(&dv, dev::MOTOR_UP), 1);
    assert_eq!(u(&dv, dev::LAST_QUALITY), 4);
    // 30 s at 5 Hz: 150 epochs logged (one either way at the ends); hw-io counted those
    // of the start-up too.
    let logged = run.log["/gps"].len() as u64;
    assert!(
        (149..=151).contains(&logged),
        "{logged} fixes logged in 30 s at 5 Hz"
    );
    let fixes = u(&dv, dev::FIXES);
    assert!(fixes >= logged);
    assert!(
        u(&dv, dev::NMEA_SENTENCES) >= 3 * fixes,
        "GGA, RMC, GST per epoch"
    );
    assert!(u(&dv, dev::MOTOR_FEEDBACK_OK) >= 2970);
    assert_eq!(u(&dv, dev::MOTOR_ENABLES), 1);
}

/// A real-time serial log replayed (`furrow replay`) on the plant identified from it, on the
/// simulated hardware in lockstep: the mean cross-track p95 of replays on 8 seeds within 10 %
/// of the log's, both on the estimate (the log has no truth). One seed is not enough: the
/// emulator's noise is not the simulator's. The receiver is a 2 mm one: with the config's 1 cm
/// the p95 of 20 s after settling is itself a ±10 % draw of the noise (two serial logs:
/// 0.0165 and 0.0156 m; replays on 8 seeds 0.0167 ± 0.0016 m), which no replay can match to
/// 10 %; at 2 mm the dynamics dominate it (logs 0.0066 m, replays ± 0.0003 m).
#[test]
fn a_serial_log_replays_on_its_identified_plant_within_ten_percent() {
    let d = 30.0;
    let run = serial_run(
        "dev_replay",
        d,
        &["--set", "gps.noise_sigma_m=0.002"],
        &["controller.kind=smc", "gps.noise_sigma_m=0.002"],
    );
    let (truth_p95, _) = run.truth_p95(d);
    let log = common::fresh_dir_path("dev_replay").join("out/run.mcap");
    let out = fresh_dir("dev_replay_out");
    let o = common::furrow(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--seeds",
        "8",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("replay.json")).unwrap()).unwrap();
    assert_eq!(r["plant"], "identified");
    let f = &r["fidelity"];
    assert_eq!(f["logged"]["error_source"], "estimate");
    assert_eq!(f["replay"]["error_source"], "estimate");
    let k = &f["seeds"];
    assert_eq!(k["p95_m"].as_array().unwrap().len(), 8);
    let logged = f["logged"]["cross_track_p95_m"].as_f64().unwrap();
    let mean = k["mean_m"].as_f64().unwrap();
    println!(
        "estimate p95: log {logged:.5} m, replays {mean:.5} ± {:.5} m ({:+.1} %); the emulator's \
         true p95 {truth_p95:.5} m",
        k["std_m"].as_f64().unwrap(),
        100.0 * (mean - logged) / logged
    );
    assert!((mean - logged).abs() <= 0.10 * logged, "{f:#}");
    assert_eq!(f["within_bound"], true);
    // The circle is one curvature: the wheels cannot be told apart, and the identification
    // says so by giving both the common scale (the emulator's plant: 5 % slip on both).
    let id: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identification.json")).unwrap())
            .unwrap();
    assert_eq!(id["wheels"]["per_wheel"], false, "{id:#}");
}

/// The config's own law, the paper's, through the devices. Saturated and chattering all the
/// time it is chaotic: a period's different timing puts it on another orbit (30 s runs:
/// 0.204 m, 0.563 m, 0.125 m against the simulated hw-io's 0.493 m), so its p95 is no figure
/// to compare within a factor. What holds is the regime: the wheel limits bind in nearly every
/// period through the devices as on the simulated hw-io (99.97 % there in 30 s; smc's 10 %),
/// it stays tens of centimetres off (never smc's 2 cm), and bounded (at most 3 times the
/// simulated hw-io's p95).
#[test]
fn serial_xue2018_stays_in_the_regime_of_the_simulated_hw_io() {
    let d = 30.0;
    let run = serial_run("dev_e2e_xue2018", d, &[], &["controller.kind=xue2018"]);
    let (p95, n) = run.truth_p95(d);
    assert!(n >= 90, "{n} truth rows");
    let sim_dir = fresh_dir("dev_e2e_xue2018_sim");
    let sim = common::sim(
        CONFIG,
        &sim_dir,
        &["controller.kind=xue2018", "sim.duration_s=30"],
    );
    let sim_p95 = num(&sim, "/cross_track_error_m/p95");
    // `/command` field 10: the limits scaled the law's command.
    let saturated = |log: &common::Log| {
        let c = &log["/command"];
        let n = c
            .iter()
            .filter(|(_, _, b)| common::u(&common::decode_flat(b), 10) == 1);
        n.count() as f64 / c.len() as f64
    };
    let (serial_sat, sim_sat) = (
        saturated(&run.log),
        saturated(&common::mcap_messages(&sim_dir.join("run.mcap"))),
    );
    eprintln!(
        "xue2018 cross-track p95: serial {p95} m, simulated hw-io {sim_p95} m; saturated in \
         {serial_sat} and {sim_sat} of the periods"
    );
    assert!(
        sim_sat > 0.99,
        "the simulated hw-io's xue2018 saturates: {sim_sat}"
    );
    assert!(serial_sat > 0.9, "through the devices too: {serial_sat}");
    assert!(p95 > 0.1, "xue2018 does not track like smc: {p95} m");
    assert!(
        p95 <= 3.0 * sim_p95,
        "serial p95 {p95} vs simulated hw-io {sim_p95}"
    );
}

#[test]
fn gps_silence_coasts_flags_the_loss_and_stops_then_resumes() {
    // The receiver goes silent for 2 s in the middle of a 20 s run.
    let d = 20.0;
    let run = serial_run(
        "dev_gps_silent",
        d,
        &["--gps-silent", "10:2"],
        &["controller.kind=smc"],
    );
    // The gap in /gps (GpsFixMsg 2 valid_ns: the epoch).
    let epochs: Vec<f64> = run
        .messages("/gps")
        .iter()
        .map(|m| run.t(u(m, 2)))
        .collect();
    let (g0, g1) = epochs
        .windows(2)
        .map(|w| (w[0], w[1]))
        .find(|(a, b)| b - a > 1.5)
        .expect("a gap in /gps");
    assert!((1.9..2.5).contains(&(g1 - g0)), "gap {g0}..{g1}");
    // Coasting: the pose keeps moving on odometry in the first second of the gap, with its
    // dead-reckoning age (PoseMsg 12 fix_age_s) growing; PoseMsg 2 valid_ns, 4 x, 5 y.
    let poses: Vec<(f64, f64, f64, f64)> = run
        .messages("/pose")
        .iter()
        .map(|m| (run.t(u(m, 2)), f(m, 4), f(m, 5), f(m, 12)))
        .collect();
    let at = |t: f64| *poses.iter().find(|p| p.0 >= t).unwrap();
    let (a, b) = (at(g0 + 0.1), at(g0 + 0.9));
    let moved = (b.1 - a.1).hypot(b.2 - a.2);
    assert!(moved > 0.6, "moved {moved} m in 0.8 s of coasting at 1 m/s");
    assert!(b.3 - a.3 > 0.75, "fix age {} -> {}", a.3, b.3);
    // Flags: the estimator reports GPS lost (1), the controller dead reckoning (16), hw-io a
    // silent receiver (128), each within the gap.
    for (proc_id, bit, what) in [
        (1, 1, "GPS_LOST"),
        (3, 16, "DEAD_RECKONING"),
        (0, 128, "GPS_SILENT"),
    ] {
        let s = run.status_flags(proc_id);
        assert!(
            s.iter()
                .any(|&(t, fl)| fl & bit != 0 && t > g0 && t < g1 + 0.3),
            "{what} during {g0}..{g1}: {s:?}"
        );
        assert!(
            s.iter().any(|&(t, fl)| fl & bit == 0 && t > g1 + 1.0),
            "{what} cleared after the gap: {s:?}"
        );
    }
    // The stop: dead reckoning is refused after runtime.max_dead_reckoning_s = 1 s (counted
    // from the last epoch), then 1 m/s ramps down at the 2 m/s² wheel limit in 0.5 s.
    let applied = run.applied();
    let v_at = |t: f64| applied.iter().find(|a| a.0 >= t).unwrap().1;
    assert!(v_at(g0 + 0.9) > 0.8, "still driving at {}", g0 + 0.9);
    let stopped = applied
        .iter()
        .find(|a| a.0 > g0 && a.1.abs() < 1e-9)
        .expect("the wheels stop during the gap");
    assert!(
        stopped.0 <= g0 + 1.0 + 0.5 + 0.1,
        "stopped at {} (gap from {g0})",
        stopped.0
    );
    assert!(
        stopped.0 >= g0 + 1.0,
        "stopped at {} before 1 s of dead reckoning",
        stopped.0
    );
    // It resumes once fixes are back.
    assert!(v_at(g1 + 1.5) > 0.8, "resumed after {g1}");
}

#[test]
fn motor_port_unplugged_is_reported_and_reopened() {
    let d = 16.0;
    let run = serial_run(
        "dev_motor_unplug",
        d,
        &["--motor-unplug", "9:1"],
        &["controller.kind=smc"],
    );
    // hw-io flags the motor down (64), then recovers.
    let s = run.status_flags(0);
    let down: Vec<f64> = s.iter().filter(|x| x.1 & 64 != 0).map(|x| x.0).collect();
    assert!(!down.is_empty(), "MOTOR_PORT_DOWN never reported: {s:?}");
    let last_down = *down.last().unwrap();
    assert!(
        s.iter().any(|&(t, fl)| fl & 64 == 0 && t > last_down),
        "never recovered: {s:?}"
    );
    assert!(
        run.stderr.contains("motor controller down"),
        "{}",
        run.stderr
    );
    // Reopened and re-armed (closed loop and the device watchdog) once.
    let dv = run.devices();
    assert!(u(&dv, dev::MOTOR_REOPENS) >= 1);
    assert!(u(&dv, dev::MOTOR_ENABLES) >= 2);
    assert_eq!(u(&dv, dev::MOTOR_UP), 1);
    assert_eq!(
        emu_count(&run.emu_stderr, "unplugs, "),
        1,
        "one motor unplug"
    );
    assert_eq!(emu_count(&run.emu_stderr, "unplugs)"), 0, "no GPS unplug");
    // No wheel feedback while unplugged, moving wheels again after (WheelsMsg 2 valid_ns,
    // 4 left_mps, 5 right_mps).
    let wheels: Vec<(f64, f64)> = run
        .messages("/wheels")
        .iter()
        .map(|m| (run.t(u(m, 2)), 0.5 * (f(m, 4) + f(m, 5))))
        .collect();
    let gap = wheels
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .fold(0.0, f64::max);
    assert!(gap > 0.5, "longest gap in /wheels {gap} s");
    let end = wheels.last().unwrap();
    assert!(end.0 > d - 0.5 && end.1 > 0.8, "moving at the end: {end:?}");
    // The wheels are held at zero while the port is gone: from 1 m/s at the 2 m/s² wheel
    // limit that takes 0.5 s (the emulator says when it unplugged).
    let unplug_s = run
        .emu_stderr
        .lines()
        .find_map(|l| {
            l.split_once("motor port unplugged at unix ")?
                .1
                .parse::<f64>()
                .ok()
        })
        .map(|s| run.t((s * 1e9) as u64))
        .expect("the emulator reports the unplug");
    let zero = run
        .applied()
        .into_iter()
        .find(|&(t, v)| t > unplug_s && v.abs() < 1e-9)
        .expect("the wheels held at zero");
    assert!(
        zero.0 < unplug_s + 0.5 + 0.1,
        "at zero {} s after the unplug",
        zero.0 - unplug_s
    );
    // And kept there while the port is gone (1 s; the reopen then takes its backoff).
    let moved: Vec<(f64, f64)> = run
        .applied()
        .into_iter()
        .filter(|&(t, v)| t >= zero.0 && t <= unplug_s + 1.0 && v.abs() > 1e-9)
        .collect();
    assert!(moved.is_empty(), "moving while unplugged: {moved:?}");
}

#[test]
fn noise_in_the_nmea_stream_lets_valid_fixes_through() {
    let d = 16.0;
    let run = serial_run(
        "dev_nmea_noise",
        d,
        &[
            "--noise-bursts-per-s",
            "10",
            "--corrupt-per-s",
            "1",
            "--overlong-per-s",
            "1",
        ],
        &["controller.kind=smc"],
    );
    let dv = run.devices();
    assert!(u(&dv, dev::GARBAGE_BYTES) > 0);
    assert!(u(&dv, dev::BAD_CHECKSUM) > 0);
    assert!(u(&dv, dev::TOO_LONG) > 0);
    // Noise and over-long lines sit between sentences and cost no epoch; a corrupted sentence
    // costs at most its own (if it is the GGA). 16 s at 5 Hz: 80 epochs (one either way at
    // the ends); the emulator's count covers its whole run, a bound for the run's part.
    let corrupted = emu_count(&run.emu_stderr, "corrupted sentences");
    assert!(corrupted > 0, "{}", run.emu_stderr);
    let logged = run.log["/gps"].len() as u64;
    assert!(
        logged + corrupted + 1 >= 80,
        "{logged} fixes logged, {corrupted} sentences corrupted"
    );
    let (p95, _) = run.truth_p95(d);
    assert!(p95 < 0.05, "tracking p95 {p95} m with a noisy receiver");
}

#[test]
fn rtk_fixed_only_policy_stops_on_float_and_resumes_on_fixed() {
    // The receiver drops from RTK fixed to float, then to no fix, then back to fixed; the
    // estimator is told to use RTK fixed only.
    let d = 18.0;
    let run = serial_run(
        "dev_fix_quality",
        d,
        &[
            "--fix-at",
            "10=float",
            "--fix-at",
            "11.4=none",
            "--fix-at",
            "12=fixed",
        ],
        &["controller.kind=smc", "estimator.min_fix_quality=rtk_fixed"],
    );
    // /gps carries every fix with its quality (GpsFixMsg 2 valid_ns, 12 quality); epochs
    // without a fix are not published, only counted.
    let q: Vec<(f64, u64)> = run
        .messages("/gps")
        .iter()
        .map(|m| (run.t(u(m, 2)), u(m, 12)))
        .collect();
    let float: Vec<f64> = q.iter().filter(|x| x.1 == 5).map(|x| x.0).collect();
    assert!(
        (6..=8).contains(&float.len()),
        "1.4 s of float at 5 Hz: {q:?}"
    );
    let (f0, f1) = (float[0], *float.last().unwrap());
    let back = q
        .iter()
        .find(|x| x.0 > f1 && x.1 == 4)
        .expect("fixed again")
        .0;
    assert!(
        (0.7..1.0).contains(&(back - f1)),
        "no fix from {f1} to {back}"
    );
    let dv = run.devices();
    assert!(u(&dv, 13) >= 2, "epochs without a fix counted");
    // Float is not used: dead reckoning from the last fixed epoch (PoseMsg 12 fix_age_s)
    // passes 1 s and the controller stops the wheels (flag 16), then drives on once fixed.
    let poses: Vec<(f64, f64)> = run
        .messages("/pose")
        .iter()
        .map(|m| (run.t(u(m, 2)), f(m, 12)))
        .collect();
    let age_at = |t: f64| poses.iter().find(|p| p.0 >= t).unwrap().1;
    assert!(
        age_at(f0 + 1.2) > 1.2,
        "age {} at {}",
        age_at(f0 + 1.2),
        f0 + 1.2
    );
    let c = run.status_flags(3);
    assert!(
        c.iter()
            .any(|&(t, fl)| fl & 16 != 0 && t > f0 && t < back + 0.5),
        "{c:?}"
    );
    let applied = run.applied();
    let stopped = applied
        .iter()
        .find(|a| a.0 > f0 && a.1.abs() < 1e-9)
        .expect("stopped while only float");
    assert!(
        stopped.0 < back,
        "stopped at {} after fixed returned at {back}",
        stopped.0
    );
    let v_end = applied.iter().find(|a| a.0 >= back + 1.5).unwrap().1;
    assert!(v_end > 0.8, "resumed: {v_end}");
}
