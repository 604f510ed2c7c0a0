//! The device layer against the emulator, through real pseudo-terminals (no mocks): the same
//! `NmeaInput` and `OdriveDriver` code that opens `/dev/serial/by-id/…` on a robot opens the
//! emulator's `DIR/gps` and `DIR/motor` symlinks here.
//!
//! Each test runs the emulator in real time for a few seconds in a thread. Timing enters only
//! through generous timeouts (to avoid hangs) and through the emulator's fault schedule, which
//! is in simulated time; assertions are on counts and positions, not on durations.

use furrow_control::geodesy::LocalFrame;
use furrow_control::geometry::Pose2;
use furrow_hw_io::emulator::{self, EmulatorConfig, Faults, Paths, Summary};
use furrow_hw_io::motor::odrive::{OdriveConfig, OdriveDriver};
use furrow_hw_io::motor::MotorDriver;
use furrow_hw_io::nmea::fix::FixAssembler;
use furrow_hw_io::nmea::{FixQuality, Gga, RmcStatus, Sentence};
use furrow_hw_io::plant::PlantParams;
use furrow_hw_io::sensors::gps::GpsParams;
use furrow_hw_io::serial::{Backoff, NmeaInput, SerialConnector};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

const ORIGIN: [f64; 3] = [32.0583, 118.7965, 10.0];
const WHEEL_R: f64 = 0.2;
const TRACK: f64 = 0.6;

fn base_config(duration_s: f64) -> EmulatorConfig {
    EmulatorConfig {
        plant: PlantParams::ideal(TRACK, WHEEL_R),
        start: Pose2 {
            x: 1.0,
            y: -2.0,
            theta: 0.3,
        },
        gps: GpsParams::ideal(10.0),
        gps_enabled: true,
        origin: ORIGIN,
        epoch_unix_s: 1_777_593_600.0,
        utc_now: false,
        seed: 11,
        step_hz: 100.0,
        wiring: OdriveConfig::new(WHEEL_R),
        encoder_cpr: 4096,
        sentences: Default::default(),
        quality: FixQuality::RtkFixed,
        faults: Faults::default(),
        duration_s: Some(duration_s),
        field: None,
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("furrow-devices-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

struct Running {
    paths: Paths,
    gps: Option<NmeaInput<SerialConnector>>,
    handle: JoinHandle<Result<Summary, furrow_hw_io::Error>>,
    _stop: Arc<AtomicBool>,
}

/// Starts the emulator; with `open_gps`, the GPS port is opened before the first plant step
/// (opening flushes the terminal, so a later open would miss the first epochs).
fn start(cfg: EmulatorConfig, name: &str, open_gps: bool) -> Running {
    let dir = temp_dir(name);
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let handle = {
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            emulator::run(&cfg, &dir, &stop, |p| {
                let gps = open_gps.then(|| {
                    let mut g = NmeaInput::new(
                        SerialConnector {
                            path: p.gps.clone(),
                            baud: 115_200,
                        },
                        Backoff::default(),
                    );
                    assert!(g.ensure_open(), "{:?}", g.link_status().last_error);
                    g
                });
                let _ = tx.send((p.clone(), gps));
            })
        })
    };
    let (paths, gps) = rx
        .recv_timeout(Duration::from_secs(20))
        .expect("emulator did not start within 20 s");
    Running {
        paths,
        gps,
        handle,
        _stop: stop,
    }
}

/// Reads sentences until the emulator has finished and 0.5 s passed without data.
fn collect(
    gps: &mut NmeaInput<SerialConnector>,
    handle: &JoinHandle<Result<Summary, furrow_hw_io::Error>>,
) -> Vec<Sentence> {
    let mut out = Vec::new();
    let mut quiet_since = Instant::now();
    let hard_limit = Instant::now() + Duration::from_secs(60);
    while Instant::now() < hard_limit {
        let n = gps.poll(Duration::from_millis(50), |s| out.push(s));
        if n > 0 {
            quiet_since = Instant::now();
        } else if handle.is_finished() && quiet_since.elapsed() > Duration::from_millis(500) {
            break;
        }
    }
    out
}

fn driver(path: PathBuf, backoff: Backoff) -> OdriveDriver<SerialConnector> {
    OdriveDriver::new(
        SerialConnector {
            path,
            baud: 115_200,
        },
        backoff,
        OdriveConfig {
            reply_timeout: Duration::from_millis(200),
            ..OdriveConfig::new(WHEEL_R)
        },
    )
    .unwrap()
}

fn ggas(s: &[Sentence]) -> Vec<Gga> {
    s.iter()
        .filter_map(|s| match s {
            Sentence::Gga(g) => Some(*g),
            _ => None,
        })
        .collect()
}

/// Matches parsed GGAs to the emulator's truth rows by time of day; returns (truth, gga).
fn matched(summary: &Summary, g: &[Gga]) -> Vec<(emulator::TruthRow, Gga)> {
    g.iter()
        .filter_map(|g| {
            let tod = g.time?.seconds_of_day();
            summary
                .truth
                .iter()
                .find(|t| ((t.unix_s.rem_euclid(86_400.0)) - tod).abs() < 0.004)
                .map(|t| (*t, *g))
        })
        .collect()
}

/// Drives the robot through the motor port while the GPS is read: the parsed NMEA positions,
/// converted back through `LocalFrame`, reproduce the plant's truth — to the rounding of the
/// sentences (1e-7 arc minute ≤ 0.19 mm) without noise, to the configured σ with it.
#[test]
fn nmea_positions_reproduce_the_plant_through_local_frame() {
    for (sigma, name) in [(0.0, "nmea-exact"), (0.02, "nmea-noisy")] {
        let mut cfg = base_config(5.0);
        cfg.gps.noise_sigma_m = sigma;
        let mut run = start(cfg, name, true);
        let mut motor = driver(run.paths.motor.clone(), Backoff::default());
        motor.enable().expect("enable");
        // 0.5 m/s forward while turning left: v = r(ωl+ωr)/2, ω = r(ωr−ωl)/b.
        motor.set_wheel_speeds_mps(0.4, 0.6).expect("command");
        let mut gps = run.gps.take().unwrap();
        // Keep feeding the device watchdog (0.5 s) from another thread while we read.
        let feeding = Arc::new(AtomicBool::new(true));
        let feeder = {
            let feeding = Arc::clone(&feeding);
            std::thread::spawn(move || {
                while feeding.load(Ordering::Relaxed) {
                    let _ = motor.set_wheel_speeds_mps(0.4, 0.6);
                    std::thread::sleep(Duration::from_millis(50));
                }
            })
        };
        let sentences = collect(&mut gps, &run.handle);
        feeding.store(false, Ordering::Relaxed);
        feeder.join().unwrap();
        let summary = run.handle.join().unwrap().expect("emulator run");
        let g = ggas(&sentences);
        let pairs = matched(&summary, &g);
        // 5 s at 10 Hz: 50 epochs; all were sent and, with the port open from the start and read
        // continuously, all parsed.
        assert_eq!(summary.epochs_sent, 50, "{summary:?}");
        assert_eq!(summary.gps_bytes_dropped, 0);
        assert_eq!(pairs.len(), 50, "parsed {} GGA", g.len());
        // The robot did move (else the comparison would be trivial): about 0.5 m/s.
        let first = pairs.first().unwrap().0;
        let last = pairs.last().unwrap().0;
        let moved = (last.x - first.x).hypot(last.y - first.y);
        assert!(moved > 1.5, "moved {moved} m");
        let frame = LocalFrame::new(ORIGIN[0], ORIGIN[1], ORIGIN[2]);
        let mut sq = 0.0;
        let mut max: f64 = 0.0;
        for (t, g) in &pairs {
            let enu = frame.to_enu(
                g.lat_deg.unwrap(),
                g.lon_deg.unwrap(),
                g.altitude_msl_m.unwrap(),
            );
            let (de, dn) = (enu.x - t.x, enu.y - t.y);
            sq += de * de + dn * dn;
            max = max.max(de.abs()).max(dn.abs());
            assert_eq!(g.quality, Some(FixQuality::RtkFixed));
        }
        // One fix per epoch from the assembler, carrying the GST σ the receiver stated.
        let mut asm = FixAssembler::new();
        let mut fixes = Vec::new();
        for s in &sentences {
            asm.push(s, |f| fixes.push(f));
        }
        asm.flush(|f| fixes.push(f));
        assert_eq!(fixes.len(), 50);
        assert!(fixes
            .iter()
            .all(|f| (f.sigma_m().unwrap() - sigma).abs() < 5e-4 && f.date.is_some()));
        let rms = (sq / (2.0 * pairs.len() as f64)).sqrt();
        eprintln!(
            "σ = {sigma}: {} fixes, per-axis rms {rms:.5} m, max {max:.5} m",
            pairs.len()
        );
        if sigma == 0.0 {
            // Rounding only: 0.19 mm of latitude, 0.16 mm of longitude at 32°, 1 mm altitude.
            assert!(max < 5e-4, "max {max}");
        } else {
            // 100 normal deviates: the sample σ has a standard error of σ/√200 ≈ 7 %; ±30 % is
            // over 4 standard errors (and the seed is fixed, so this is deterministic).
            assert!((rms / sigma - 1.0).abs() < 0.3, "rms {rms}");
        }
    }
}

/// Command a wheel speed, the emulated plant moves accordingly, feedback agrees.
#[test]
fn motor_round_trip_moves_the_plant_and_feedback_agrees() {
    let cfg = base_config(3.0);
    let start_pose = cfg.start;
    let run = start(cfg, "motor", false);
    let mut m = driver(run.paths.motor.clone(), Backoff::default());
    m.enable().expect("enable");
    let h = m.health().expect("health");
    assert!(
        h.closed_loop && h.axis_errors == [0, 0] && h.bus_voltage_v > 0.0,
        "{h:?}"
    );
    let (wl, wr) = (2.0, 3.0); // rad/s
    let mut last = None;
    let until = Instant::now() + Duration::from_millis(1500);
    while Instant::now() < until {
        m.set_wheel_speeds_radps(wl, wr).unwrap();
        last = Some(m.read_feedback().expect("feedback"));
        std::thread::sleep(Duration::from_millis(20));
    }
    // Ideal plant (no lag, no slip): the measured speeds are the commanded ones, to the
    // 6 decimals of turns/s the ODrive prints (2π·1e-6 rad/s).
    let f = last.unwrap();
    assert!((f.left_speed_radps - wl).abs() < 1e-5, "{f:?}");
    assert!((f.right_speed_radps - wr).abs() < 1e-5, "{f:?}");
    m.stop().unwrap();
    // Let the emulator see the stop, then read the final angles.
    std::thread::sleep(Duration::from_millis(200));
    let f = m.read_feedback().unwrap();
    assert_eq!((f.left_speed_radps, f.right_speed_radps), (0.0, 0.0));
    assert!(f.left_angle_rad > 1.0, "{f:?}");
    let c = m.counters();
    let summary = run.handle.join().unwrap().unwrap();
    // Exact kinematics of the ideal plant: heading change r(φr−φl)/b and, for constant wheel
    // speeds (an arc), chord length = 2·R·sin(Δθ/2) with R = b/2·(φr+φl)/(φr−φl).
    let dtheta = WHEEL_R * (f.right_angle_rad - f.left_angle_rad) / TRACK;
    let p = summary.final_pose;
    let turned = furrow_control::angle::wrap(p.theta - start_pose.theta);
    // Encoder quantisation: 1/4096 turn per wheel → 2π/4096·r/b·2 ≈ 1e-3 rad at most.
    assert!(
        (turned - dtheta).abs() < 1.2e-3,
        "turned {turned}, feedback {dtheta}"
    );
    let radius = TRACK / 2.0 * (f.right_angle_rad + f.left_angle_rad)
        / (f.right_angle_rad - f.left_angle_rad);
    let chord = 2.0 * radius * (dtheta / 2.0).sin();
    let moved = (p.x - start_pose.x).hypot(p.y - start_pose.y);
    assert!(
        (moved - chord).abs() < 2e-3,
        "moved {moved}, feedback chord {chord}"
    );
    assert!(
        c.feedback_ok >= 10 && c.reply_timeouts == 0 && c.bad_replies == 0,
        "{c:?}"
    );
    assert!(
        summary.device.velocity_commands >= 20,
        "{:?}",
        summary.device
    );
}

/// The ODrive's own watchdog, armed by `enable`, stops a wheel left without commands.
#[test]
fn device_watchdog_stops_the_wheels() {
    let run = start(base_config(3.0), "watchdog", false);
    let mut m = OdriveDriver::new(
        SerialConnector {
            path: run.paths.motor.clone(),
            baud: 115_200,
        },
        Backoff::default(),
        OdriveConfig {
            watchdog_timeout_s: Some(0.6),
            reply_timeout: Duration::from_millis(200),
            ..OdriveConfig::new(WHEEL_R)
        },
    )
    .unwrap();
    m.enable().unwrap();
    m.set_wheel_speeds_radps(1.0, 1.0).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    assert!((m.read_feedback().unwrap().left_speed_radps - 1.0).abs() < 1e-5);
    // No command for 1.5 s (> 0.6 s): the device stops and latches the watchdog error.
    std::thread::sleep(Duration::from_millis(1500));
    let f = m.read_feedback().unwrap();
    assert_eq!((f.left_speed_radps, f.right_speed_radps), (0.0, 0.0));
    let h = m.health().unwrap();
    assert!(!h.closed_loop);
    assert_eq!(h.axis_errors, [0x800, 0x800]);
    let s = run.handle.join().unwrap().unwrap();
    assert_eq!(s.device.watchdog_expiries, 2);
}

/// Bursts of random bytes between sentences: every valid fix still gets through, and the
/// garbage is counted, not parsed.
#[test]
fn noise_bytes_in_the_nmea_stream_do_not_lose_fixes() {
    let mut cfg = base_config(4.0);
    cfg.faults.noise_bursts_per_s = 20.0; // two bursts per 10 Hz epoch on average
    cfg.sentences.hdt = true;
    let mut run = start(cfg, "noise", true);
    let mut gps = run.gps.take().unwrap();
    let sentences = collect(&mut gps, &run.handle);
    let summary = run.handle.join().unwrap().unwrap();
    let c = gps.nmea_counters();
    let n_gga = ggas(&sentences).len() as u64;
    let n_hdt = sentences
        .iter()
        .filter(|s| matches!(s, Sentence::Hdt(_)))
        .count() as u64;
    eprintln!(
        "{} epochs, {} bursts ({} bytes); parsed {n_gga} GGA, {n_hdt} HDT; counters {c:?}, \
         skipped bytes {}",
        summary.epochs_sent,
        summary.noise_bursts,
        summary.noise_bytes,
        gps.skipped_bytes()
    );
    assert_eq!(summary.epochs_sent, 40);
    assert!(summary.noise_bursts >= 40, "{summary:?}"); // expected 80, Poisson-ish
    assert_eq!(summary.gps_bytes_dropped, 0);
    // Noise is inserted only between sentences, so every sentence must survive.
    assert_eq!(n_gga, 40);
    assert_eq!(n_hdt, 40);
    // GGA + RMC + GST + HDT per epoch.
    assert_eq!(c.accepted, 160);
    // The garbage was seen and rejected or skipped, not silently accepted.
    let rejected = c.bad_checksum + c.no_checksum + c.malformed + c.too_long + c.interrupted;
    assert!(rejected + gps.skipped_bytes() > 0);
}

/// RTK fixed → float → none at 1 s and 2 s: the parsed GGA and RMC report it.
#[test]
fn fix_quality_degradation_is_reported() {
    let mut cfg = base_config(3.0);
    cfg.gps.rate_hz = 5.0;
    cfg.faults.quality = vec![(1.0, FixQuality::RtkFloat), (2.0, FixQuality::Invalid)];
    let mut run = start(cfg, "quality", true);
    let mut gps = run.gps.take().unwrap();
    let sentences = collect(&mut gps, &run.handle);
    let summary = run.handle.join().unwrap().unwrap();
    let g = ggas(&sentences);
    let q: Vec<FixQuality> = g.iter().map(|g| g.quality.unwrap()).collect();
    // Epochs 0.2…3.0 s: 0.2–0.8 fixed (4), 1.0–1.8 float (5), 2.0–3.0 none (6).
    let expect: Vec<FixQuality> = [
        (4, FixQuality::RtkFixed),
        (5, FixQuality::RtkFloat),
        (6, FixQuality::Invalid),
    ]
    .iter()
    .flat_map(|&(n, q)| std::iter::repeat_n(q, n))
    .collect();
    assert_eq!(q, expect);
    assert_eq!(summary.truth.len(), 15);
    for (t, g) in matched(&summary, &g) {
        assert_eq!(Some(t.quality), g.quality);
        // No fix: no position.
        assert_eq!(g.lat_deg.is_none(), t.quality == FixQuality::Invalid);
    }
    let rmc_status: Vec<RmcStatus> = sentences
        .iter()
        .filter_map(|s| match s {
            Sentence::Rmc(r) => r.status,
            _ => None,
        })
        .collect();
    assert_eq!(rmc_status.len(), 15);
    assert!(rmc_status[..9].iter().all(|s| *s == RmcStatus::Valid));
    assert!(rmc_status[9..].iter().all(|s| *s == RmcStatus::Invalid));
    // GST σ follows the mode (RTK float 0.25 m), and there is none without a fix.
    let gst: Vec<f64> = sentences
        .iter()
        .filter_map(|s| match s {
            Sentence::Gst(g) => g.sigma_lat_m,
            _ => None,
        })
        .collect();
    assert_eq!(gst.len(), 9);
    assert!(gst[4..].iter().all(|s| *s == 0.25), "{gst:?}");
}

/// The motor port disappears for 1 s (pty closed, symlink removed: a USB unplug) and comes
/// back as a new terminal: the driver notices, reopens with backoff, counts it, and drives
/// again.
#[test]
fn motor_port_unplugged_is_reopened_with_backoff() {
    let mut cfg = base_config(4.0);
    cfg.faults.motor_unplug = vec![(1.0, 1.0)];
    let run = start(cfg, "unplug", false);
    let backoff = Backoff::new(Duration::from_millis(20), 2.0, Duration::from_millis(320)).unwrap();
    let mut m = driver(run.paths.motor.clone(), backoff);
    m.enable().unwrap();
    let mut ok_before = 0;
    let mut ok_after = 0;
    let mut failed = 0;
    let mut seen_down = false;
    let until = Instant::now() + Duration::from_secs(30);
    // Until 10 good exchanges after the replug (≈ 0.3 s after it, long before the run ends:
    // the emulator's exit would be a second hang-up).
    while ok_after < 10 && !run.handle.is_finished() && Instant::now() < until {
        let r = m
            .set_wheel_speeds_radps(1.0, 1.0)
            .and_then(|_| m.read_feedback());
        match r {
            Ok(_) if seen_down => ok_after += 1,
            Ok(_) => ok_before += 1,
            Err(_) => {
                failed += 1;
                seen_down = true;
            }
        }
        if seen_down && ok_after == 1 {
            // The device watchdog expired while the port was gone: enable again (clears the
            // latched error), as hw-io does after a reopen.
            let _ = m.enable();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = m.link_status();
    let summary = run.handle.join().unwrap().unwrap();
    eprintln!(
        "ok before {ok_before}, failed {failed}, ok after {ok_after}; link {:?}",
        st.counters
    );
    assert_eq!(summary.motor_unplugs, 1);
    assert!(ok_before > 5 && failed > 0 && ok_after == 10);
    let c = st.counters;
    assert_eq!(c.disconnects, 1, "{c:?}");
    assert_eq!(c.reopens, 1, "{c:?}");
    assert_eq!(c.opens, 2, "{c:?}");
    // Backoff 20, 40, 80, 160, 320, 320… ms covers a 1 s absence in about 6 attempts; polling
    // at the loop's 20 ms would have made about 50.
    assert!(
        (1..=15).contains(&c.open_failures),
        "open failures {}",
        c.open_failures
    );
    assert!(st
        .last_error
        .unwrap()
        .contains(&run.paths.motor.display().to_string()));
}

/// The GPS stream stops for 2 s (a receiver that stops sending, not an unplug): exactly the
/// silenced epochs are missing, the port stays open, the reads time out (counted) and fixes
/// resume.
#[test]
fn gps_silence_leaves_a_gap_of_exactly_the_silenced_epochs() {
    let mut cfg = base_config(5.0);
    cfg.gps.rate_hz = 5.0;
    cfg.faults.gps_silent = vec![(1.5, 2.0)];
    let mut run = start(cfg, "silence", true);
    let mut gps = run.gps.take().unwrap();
    let sentences = collect(&mut gps, &run.handle);
    let summary = run.handle.join().unwrap().unwrap();
    let t: Vec<f64> = ggas(&sentences)
        .iter()
        .map(|g| g.time.unwrap().seconds_of_day())
        .collect();
    // Epochs 0.2 … 5.0 s: 25; silenced 1.6 … 3.4 s: 10.
    assert_eq!(summary.epochs_silenced, 10);
    assert_eq!(t.len(), 15, "{t:?}");
    let gaps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let widest = gaps.iter().cloned().fold(0.0, f64::max);
    assert!((widest - 2.2).abs() < 1e-6, "{gaps:?}"); // 1.4 s → 3.6 s
    assert_eq!(gaps.iter().filter(|g| (**g - 0.2).abs() < 1e-6).count(), 13);
    let st = gps.link_status();
    // One hang-up: the emulator's exit at the end. None during the silence (a second one,
    // and a reopen, would show).
    assert_eq!(st.counters.disconnects, 1, "{:?}", st.counters);
    assert_eq!(st.counters.reopens, 0);
    // Polled every 50 ms through a 2 s silence: tens of timeouts (not asserted exactly).
    assert!(st.counters.read_timeouts >= 10, "{:?}", st.counters);
}

/// Sentences with a corrupted character and over-long lines in the stream: each corrupted one
/// is rejected by its checksum and each long line by its length, exactly, and all the others
/// parse.
#[test]
fn corrupted_and_overlong_lines_are_counted_exactly() {
    let mut cfg = base_config(4.0);
    cfg.faults.corrupt_per_s = 10.0; // one sentence per 10 Hz epoch on average
    cfg.faults.overlong_per_s = 5.0;
    let mut run = start(cfg, "corrupt", true);
    let mut gps = run.gps.take().unwrap();
    let _ = collect(&mut gps, &run.handle);
    let summary = run.handle.join().unwrap().unwrap();
    let c = gps.nmea_counters();
    eprintln!(
        "{} corrupted, {} over-long; counters {c:?}",
        summary.corrupted, summary.overlong
    );
    assert_eq!(summary.epochs_sent, 40);
    assert_eq!(summary.gps_bytes_dropped, 0);
    assert!(
        summary.corrupted >= 20 && summary.overlong >= 8,
        "{summary:?}"
    );
    // GGA + RMC + GST per epoch.
    assert_eq!(c.accepted, 3 * 40 - summary.corrupted);
    assert_eq!(c.bad_checksum, summary.corrupted);
    assert_eq!(c.too_long, summary.overlong);
}

/// The GPS port disappears for 1 s and comes back as a new terminal behind the same
/// symlink: the input notices the hang-up, reopens with backoff, and fixes resume.
#[test]
fn gps_port_unplugged_is_reopened_and_fixes_resume() {
    let mut cfg = base_config(4.0);
    cfg.faults.gps_unplug = vec![(1.0, 1.0)];
    let mut run = start(cfg, "gps-unplug", true);
    // Replace the input opened with the default backoff by one that reopens within 20 → 320 ms.
    drop(run.gps.take());
    let mut gps = NmeaInput::new(
        SerialConnector {
            path: run.paths.gps.clone(),
            baud: 115_200,
        },
        Backoff::new(Duration::from_millis(20), 2.0, Duration::from_millis(320)).unwrap(),
    );
    let sentences = collect(&mut gps, &run.handle);
    let summary = run.handle.join().unwrap().unwrap();
    let t: Vec<f64> = ggas(&sentences)
        .iter()
        .map(|g| g.time.unwrap().seconds_of_day())
        .collect();
    let st = gps.link_status();
    eprintln!("{} GGA; {:?}", t.len(), st.counters);
    assert_eq!(summary.gps_unplugs, 1);
    assert_eq!(summary.epochs_unplugged, 10); // 1.0 … 1.9 s at 10 Hz
                                              // Hang-ups: the unplug, and the emulator's exit at the end.
    assert_eq!(st.counters.disconnects, 2, "{:?}", st.counters);
    assert_eq!(st.counters.reopens, 1, "{:?}", st.counters);
    // Every epoch from 3.0 s on (a second after the replug, far beyond the 320 ms backoff cap)
    // arrives.
    let late = t.iter().filter(|&&x| x >= 3.0 - 1e-6).count();
    assert_eq!(late, 11, "{t:?}");
    assert!(!t.iter().any(|&x| (1.0 - 1e-6..2.0 - 1e-6).contains(&x)));
}

/// Scripted `[[events]]` on the wire: RTK fixed, then RTK float with no GST from 1 s, then no
/// fix from 2 s (the last time event lasts to the end). The GGA carries the quality, GST is sent
/// only while the stated σ is not 0 and there is a fix, and a no-fix GGA has no position.
#[test]
fn scripted_events_set_the_gga_quality_and_the_gst() {
    let text = r#"
[robot]
name = "r"
track_width_m = 0.6
wheel_radius_m = 0.2
[sim]
duration_s = 3
control_period_s = 0.01
[controller]
kind = "smc"
[reference]
kind = "line"
timing = "path"
speed_mps = 1.0
a_m = [0.0, 0.0]
b_m = [100.0, 0.0]
[start]
x_m = 0.0
y_m = 0.0
theta_deg = 0
[gps]
noise_sigma_m = 0.0
[[events]]
at_s = 1.0
gnss = "rtk_float"
gst_sigma_m = 0.0
[[events]]
at_s = 2.0
gnss = "none"
"#;
    let scenario =
        furrow_control::Scenario::from_str(text, "t.toml", std::path::Path::new("."), &[]).unwrap();
    let mut cfg = base_config(3.0);
    cfg.gps.rate_hz = 5.0;
    cfg.field = EmulatorConfig::from_config(&scenario).field;
    assert!(cfg.field.is_some());
    let mut run = start(cfg, "events", true);
    let mut gps = run.gps.take().unwrap();
    let sentences = collect(&mut gps, &run.handle);
    run.handle.join().unwrap().unwrap();
    let g = ggas(&sentences);
    let q: Vec<FixQuality> = g.iter().map(|g| g.quality.unwrap()).collect();
    // Epochs 0.2…3.0 s: 0.2–0.8 fixed (4), 1.0–1.8 float (5), 2.0–3.0 none (6).
    let expect: Vec<FixQuality> = [
        (4, FixQuality::RtkFixed),
        (5, FixQuality::RtkFloat),
        (6, FixQuality::Invalid),
    ]
    .iter()
    .flat_map(|&(n, q)| std::iter::repeat_n(q, n))
    .collect();
    assert_eq!(q, expect);
    assert!(g
        .iter()
        .all(|g| g.lat_deg.is_none() == (g.quality == Some(FixQuality::Invalid))));
    let gst = sentences
        .iter()
        .filter(|s| matches!(s, Sentence::Gst(_)))
        .count();
    assert_eq!(gst, 4, "GST only for the RTK fixed epochs");
}
