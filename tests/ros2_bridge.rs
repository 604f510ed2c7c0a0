//! `furrow run --ros2` (`furrow ros2-bridge`): a DDS implementation that is not ours (Eclipse
//! Cyclone DDS, the Python `cyclonedds` package, `tests/support/dds_peer.py`) subscribes with
//! ROS 2's names and types and drives the robot by teleop, against real runs on the wall clock.

mod common;

use std::collections::BTreeMap;
use std::process::{Child, Command, Stdio};

use common::{decode_flat, f, fresh_dir, u};
use furrow_control::msg::{command_source, status_flags, topic, Process};

/// One real-time run at a time: two at once on two cores would measure each other.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A DDS domain of this test alone (tests of other binaries run at other times; `furrow bench`
/// takes 51–100): 1–50, below 101, where RTPS's ports (7400 + 250·domain + …) stay out of
/// Linux's ephemeral range (from 32768).
fn domain(offset: u32) -> u32 {
    1 + (std::process::id() + offset) % 50
}

/// `furrow run configs/field-circle-7m.toml --clock realtime --ros2` with smc, on its own
/// iceoryx2 prefix and DDS domain.
fn bridged_run(out: &std::path::Path, prefix: &str, domain: u32, sets: &[&str]) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_furrow"));
    c.current_dir(common::root()).args([
        "run",
        "configs/field-circle-7m.toml",
        "--clock",
        "realtime",
        "--out",
        out.to_str().unwrap(),
        "--prefix",
        prefix,
        "--quiet",
        "--ros2",
        "--set",
        "controller.kind=smc",
        "--set",
        "metrics.settle_s=0",
        "--set",
        &format!("ros2.domain_id={domain}"),
    ]);
    for s in sets {
        c.args(["--set", s]);
    }
    c.stdout(Stdio::piped()).stderr(Stdio::piped());
    c.spawn().unwrap()
}

/// The peer, listening for `seconds`, with `args`; its JSON. `python` is
/// [`common::python_with_mcap`], found before the run starts (a first call installs it).
fn peer(python: &std::path::Path, domain: u32, seconds: f64, args: &[&str]) -> serde_json::Value {
    let o = Command::new(python)
        .arg(common::root().join("tests/support/dds_peer.py"))
        .arg(domain.to_string())
        .arg(seconds.to_string())
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

type Fields = BTreeMap<u32, common::Field>;

/// A log channel's messages, decoded, by `valid_ns` (field 2).
fn by_stamp(log: &common::Log, topic: &str) -> BTreeMap<u64, Fields> {
    log.get(topic)
        .unwrap_or_else(|| panic!("no {topic} in the log"))
        .iter()
        .map(|(_, _, b)| {
            let m = decode_flat(b);
            (u(&m, 2), m)
        })
        .collect()
}

fn row_f(row: &serde_json::Value, i: usize) -> f64 {
    row[i].as_f64().unwrap_or_else(|| panic!("{row}[{i}]"))
}

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() <= 1e-9, "{what}: {a} vs {b}");
}

/// Every topic the bridge publishes reaches Cyclone DDS with the log's values (`/tf_static`
/// a reader that joined late); Twists on `rt/cmd_vel` are not applied while the controller
/// drives, drive the wheels once the peer switched the source to teleop (a NaN one refused),
/// and when they stop the watchdog stops the wheels after `ros2.teleop_timeout_s`; switched
/// back, the controller drives again. An unknown source is refused.
#[test]
fn cyclone_dds_hears_the_bridge_and_drives_the_robot_by_teleop() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = fresh_dir("ros2_bridge_teleop");
    let prefix = "ros2_bridge_teleop";
    let d = domain(0);
    let python = common::python_with_mcap();
    let run = bridged_run(
        &out,
        prefix,
        d,
        &[
            "sim.duration_s=20",
            "ros2.teleop=true",
            "ros2.teleop_timeout_s=0.5",
        ],
    );
    // 0.3 m/s on 0.2 rad/s, for 3 s; back to the controller 2 s after the last.
    let (v, w) = (0.3, 0.2);
    let got = peer(&python, d, 16.0, &["--teleop", "0.3", "0.2", "3", "2"]);
    let err = common::finish_run(run, prefix);
    assert_eq!(got["state"], "back", "the peer never drove: {err}");

    let log = common::mcap_messages(&out.join("run.mcap"));
    let poses = by_stamp(&log, topic::POSE);
    let errors = by_stamp(&log, topic::TRACKING_ERROR);
    let fixes = by_stamp(&log, topic::GPS);

    // /odom: each message is the pose of its stamp (x 4, y 5, θ 6, v 7, ω 8, var 9/10/11).
    let odom = got["odom"].as_array().unwrap();
    assert!(odom.len() >= 500, "{} /odom", odom.len());
    for r in odom {
        let stamp = r[0].as_u64().unwrap();
        let p = &poses[&stamp];
        assert_eq!(
            (r[1].as_str(), r[2].as_str()),
            (Some("odom"), Some("base_link"))
        );
        close(row_f(r, 3), f(p, 4), "x");
        close(row_f(r, 4), f(p, 5), "y");
        let yaw = 2.0 * row_f(r, 8).atan2(row_f(r, 9));
        close(furrow_control::angle::wrap(yaw - f(p, 6)), 0.0, "yaw");
        close(row_f(r, 10), f(p, 9), "var x");
        close(row_f(r, 11), f(p, 10), "var y");
        close(row_f(r, 12), f(p, 11), "var θ");
        close(row_f(r, 13), f(p, 7), "v");
        close(row_f(r, 14), f(p, 8), "ω");
    }
    // /tf: odom → base_link at the pose.
    let tf = got["tf"].as_array().unwrap();
    assert!(tf.len() >= 500, "{} /tf", tf.len());
    for r in tf {
        let p = &poses[&r[0].as_u64().unwrap()];
        assert_eq!(
            (r[1].as_str(), r[2].as_str()),
            (Some("odom"), Some("base_link"))
        );
        close(row_f(r, 3), f(p, 4), "tf x");
        close(row_f(r, 4), f(p, 5), "tf y");
        let yaw = 2.0 * row_f(r, 8).atan2(row_f(r, 9));
        close(furrow_control::angle::wrap(yaw - f(p, 6)), 0.0, "tf yaw");
    }
    // /tf_static: the one identity map → odom, to a reader that joined after it was sent.
    let st = got["tf_static"].as_array().unwrap();
    assert_eq!(st.len(), 1, "{st:?}");
    assert_eq!(
        (st[0][1].as_str(), st[0][2].as_str()),
        (Some("map"), Some("odom"))
    );
    let identity: Vec<f64> = (3..10).map(|i| row_f(&st[0], i)).collect();
    assert_eq!(identity, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    // /furrow/tracking_error: x_e 4, y_e 5, θ_e 6, position 7, cross-track 8, s 9.
    let te = got["tracking_error"].as_array().unwrap();
    assert!(te.len() >= 500, "{} tracking errors", te.len());
    for r in te {
        let e = &errors[&r[0].as_u64().unwrap()];
        for (i, field) in (2..8).zip(4..10) {
            close(row_f(r, i), f(e, field), "tracking error");
        }
    }
    // /fix at 5 Hz: latitude 6, longitude 7, altitude 8, σ 9 (covariance σ², σ², (2σ)²).
    let fix = got["fix"].as_array().unwrap();
    assert!(fix.len() >= 25, "{} fixes", fix.len());
    for r in fix {
        let g = &fixes[&r[0].as_u64().unwrap()];
        assert_eq!(r[1].as_str(), Some("gps"));
        close(row_f(r, 4), f(g, 6), "latitude");
        close(row_f(r, 5), f(g, 7), "longitude");
        close(row_f(r, 6), f(g, 8), "altitude");
        let s2 = f(g, 9).powi(2);
        let cov: Vec<f64> = r[7]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_f64().unwrap())
            .collect();
        assert_eq!([cov[0], cov[4], cov[8]], [s2, s2, 4.0 * s2]);
    }

    // Teleop. The bridge forwarded the newest Twist of each poll: what it took, superseded
    // or found stale is every Twist sent (5 early, the hold's, its NaN one), and the log has
    // each one it took, as sent.
    let t = &got["teleop"];
    let n = |k: &str| t[k].as_u64().unwrap();
    let sent = n("early_twists") + n("twists") + n("nan_twists");
    let teleop = &log[topic::TELEOP];
    let counted = format!(
        "took {} /cmd_vel (0 superseded, 0 stale), 2 source switches (1 refused), 0 undecodable",
        teleop.len()
    );
    assert!(err.contains(&counted), "{counted} not in {err}");
    assert_eq!(teleop.len() as u64, sent, "{err}");
    let nan = teleop
        .iter()
        .map(|(_, _, b)| decode_flat(b))
        .filter(|c| f(c, 4).is_nan())
        .count();
    assert_eq!(nan, 1);
    // The switches hw-io got: teleop, then the controller ("joystick" was refused).
    let switches: Vec<u64> = log[topic::COMMAND_SOURCE]
        .iter()
        .map(|(_, _, b)| u(&decode_flat(b), 4))
        .collect();
    assert_eq!(
        switches,
        [command_source::TELEOP, command_source::CONTROLLER].map(u64::from)
    );
    // hw-io, per period: when it applied (publish 3, the wall clock, which the peer's times
    // are on), deadline miss 6, applied v 7 and ω 8, watchdog 9, source 11; and the
    // controller's command of the period (v 4, ω 5 by seq 1), the one applied unless it came
    // late.
    let commands: BTreeMap<u64, (f64, f64)> = log[topic::COMMAND]
        .iter()
        .map(|(_, _, b)| {
            let c = decode_flat(b);
            (u(&c, 1), (f(&c, 4), f(&c, 5)))
        })
        .collect();
    struct Period {
        at: u64,
        /// The period's command came late: the one before it was applied.
        miss: bool,
        applied: (f64, f64),
        watchdog: u64,
        source: u64,
        command: Option<(f64, f64)>,
    }
    let periods: Vec<Period> = log[topic::LATENCY]
        .iter()
        .map(|(_, _, b)| {
            let m = decode_flat(b);
            Period {
                at: u(&m, 3),
                miss: u(&m, 6) == 1,
                applied: (f(&m, 7), f(&m, 8)),
                watchdog: u(&m, 9),
                source: u(&m, 11),
                command: commands.get(&u(&m, 1)).copied(),
            }
        })
        .collect();
    let between = |from: u64, to: u64| periods.iter().filter(move |p| p.at > from && p.at < to);
    const S: u64 = 1_000_000_000;
    const MS: u64 = 1_000_000;
    // The bridge's poll (1 ms) and DDS on loopback: a Twist reaches hw-io this soon.
    const DELIVERY: u64 = 50 * MS;
    let (early, switched) = (n("early_ns"), n("source_sent_ns"));
    let (first, last, back) = (n("first_ns"), n("last_ns"), n("back_ns"));
    // Before the switch the controller drives: the early Twists (1.9 m/s) are not applied.
    let before: Vec<_> = between(early - S, switched).collect();
    assert!(before.len() > 100, "{}", before.len());
    for p in &before {
        assert_eq!((p.source, p.watchdog), (0, 1));
        if !p.miss {
            assert_eq!(Some(p.applied), p.command, "at {}", p.at);
        }
    }
    // From the first Twist the wheels ramp to it at 2 m/s² a wheel: from the circle's 1 m/s
    // (wheels 1 ∓ ω·0.3), down from the switch, then up to 0.3 ∓ 0.06, well within 1 s.
    // Then exactly it while Twists come, the NaN one refused.
    let held: Vec<_> = between(first + S, last).collect();
    assert!(held.len() > 150, "{} periods of teleop", held.len());
    for p in &held {
        assert_eq!(
            (p.applied, p.watchdog, p.source),
            ((v, w), 1, 1),
            "at {}",
            p.at
        );
    }
    // The watchdog holds on for the 0.5 s timeout from the last Twist's arrival, then stops
    // the wheels (state 2); they ramp down (the faster wheel 0.36 m/s at 2 m/s²: 0.18 s)
    // and stay at zero until the switch back.
    let timeout = last + 500 * MS;
    for p in between(last, timeout) {
        assert_eq!(p.watchdog, 1, "stopped early, at {}", p.at);
    }
    let stopped: Vec<_> = between(timeout + DELIVERY + 10 * MS, back).collect();
    assert!(stopped.len() > 100, "{}", stopped.len());
    for p in &stopped {
        assert_eq!((p.watchdog, p.source), (2, 1), "not stopped at {}", p.at);
    }
    for p in between(timeout + DELIVERY + 200 * MS, back) {
        assert_eq!(p.applied, (0.0, 0.0), "still moving at {}", p.at);
    }
    // Back to the controller: its commands, through the ramp from rest (under 1 s again).
    let again: Vec<_> = between(back + DELIVERY + S, u64::MAX).collect();
    assert!(again.len() > 100, "{}", again.len());
    for p in &again {
        assert_eq!((p.source, p.watchdog), (0, 1));
        if !p.miss {
            assert_eq!(Some(p.applied), p.command, "at {}", p.at);
        }
    }
    // /status of hw-io (process 4, rejected 8, flags 10, by publish time 3): teleop only
    // between the switches; the NaN Twist refused and counted.
    let hw: Vec<(u64, u64, u64)> = log[topic::STATUS]
        .iter()
        .map(|(_, _, b)| decode_flat(b))
        .filter(|m| u(m, 4) == Process::HwIo as u64)
        .map(|m| (u(&m, 3), u(&m, 10), u(&m, 8)))
        .collect();
    let teleop_flag = u64::from(status_flags::TELEOP);
    for s in &hw {
        // (A status of the period the switch back came in may still carry it.)
        if s.0 < switched || s.0 > back + DELIVERY + 20 * MS {
            assert_eq!(s.1 & teleop_flag, 0, "{s:?}");
        }
    }
    assert!(hw
        .iter()
        .any(|s| s.0 > first && s.0 < last && s.1 & teleop_flag != 0));
    assert_eq!(hw.last().unwrap().2, 1, "the NaN Twist, refused once");
    assert!(
        err.contains("hw-io: the wheels follow the teleop from now"),
        "{err}"
    );
    assert!(
        err.contains("hw-io: the wheels follow the controller from now"),
        "{err}"
    );
    assert!(err.contains("unknown source \"joystick\""), "{err}");
}

/// The bridge stopped (SIGSTOP) for 3 s and then killed costs the robot nothing: hw-io applies
/// a command in every period (one `/latency` record each) and its watchdog never fires, and
/// the launcher says the bridge is gone. As in the live view's test, deadline misses vary
/// from run to run on this VM with or without it: `furrow bench e2e` compares them.
#[test]
fn a_stalled_then_killed_bridge_costs_the_robot_nothing() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = fresh_dir("ros2_bridge_killed");
    let prefix = "ros2_bridge_killed";
    let run = bridged_run(&out, prefix, domain(1), &["sim.duration_s=10"]);
    let pid = common::wait_pid("ros2-bridge", prefix);
    let signal = |sig| assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
    // Past the run's origin (3 s after the launcher starts): the stack drives.
    std::thread::sleep(std::time::Duration::from_secs(4));
    signal(libc::SIGSTOP);
    std::thread::sleep(std::time::Duration::from_secs(3));
    signal(libc::SIGCONT);
    std::thread::sleep(std::time::Duration::from_millis(500));
    signal(libc::SIGKILL);
    let err = common::finish_run(run, prefix);
    assert!(
        err.contains("run: the ROS 2 bridge stopped (signal 9); the run goes on without it"),
        "{err}"
    );
    common::assert_every_period_applied(&out, &err, 1000);
}
