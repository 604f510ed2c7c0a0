//! The multi-process stack under faults: a killed controller, a killed logger, a hung process,
//! a process that ignores SIGTERM, two robots on one machine, and a real-time run.
//! Each run has its own iceoryx2 prefix and leaves nothing in /dev/shm.

mod common;
use common::{
    assert_no_shm, assert_same_messages, decode_flat, f, fresh_dir, mcap_messages, pid_of, u,
};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The stacks of these tests run one at a time: six processes each on a 2-core machine.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// One test's stack: the serial lock, a fresh output directory and a unique iceoryx2 prefix.
fn stack(
    name: &str,
) -> (
    std::sync::MutexGuard<'static, ()>,
    std::path::PathBuf,
    String,
) {
    let guard = serial();
    (
        guard,
        fresh_dir(name),
        format!("furrow_test_{name}_{}_", std::process::id()),
    )
}

/// `furrow run` of `config` on the real-time clock with each of `sets` as a `--set`.
fn realtime_run(config: &str, out: &std::path::Path, prefix: &str, sets: &[&str]) -> Command {
    let mut extra = vec!["--clock", "realtime"];
    for s in sets {
        extra.extend(["--set", s]);
    }
    run_cmd(config, out, prefix, &extra)
}

fn run_cmd(config: &str, out: &std::path::Path, prefix: &str, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_furrow"));
    c.current_dir(common::root())
        .args([
            "run",
            config,
            "--out",
            out.to_str().unwrap(),
            "--prefix",
            prefix,
            "--quiet",
        ])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn kill9_after(process: &str, prefix: &str, after: Duration) {
    let t0 = Instant::now();
    std::thread::sleep(after);
    loop {
        if let Some(pid) = pid_of(process, prefix) {
            let ok = Command::new("kill")
                .args(["-9", &pid.to_string()])
                .status()
                .unwrap()
                .success();
            assert!(ok, "kill -9 {process} ({pid})");
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "{process} never appeared"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// /latency records: (period, deadline miss, applied v, applied ω, watchdog state).
fn latency(path: &std::path::Path) -> Vec<(u64, bool, f64, f64, u64)> {
    // LatencyMsg fields: 1 seq, 2 valid_ns, 3 publish_ns, 4 pose_to_command_ns,
    // 5 command_to_applied_ns, 6 deadline_miss, 7 applied_v, 8 applied_omega, 9 watchdog.
    mcap_messages(path)["/latency"]
        .iter()
        .map(|(_, _, d)| {
            let m = decode_flat(d);
            (u(&m, 1), u(&m, 6) == 1, f(&m, 7), f(&m, 8), u(&m, 9))
        })
        .collect()
}

#[test]
fn killed_controller_stops_the_wheels_within_timeout_and_ramp() {
    let (_one_at_a_time, out, prefix) = stack("fault_kill_controller");
    // smc on the field circle, 100 Hz, no restart; the run starts 3 s after launch.
    let child = realtime_run(
        "configs/field-circle-7m.toml",
        &out,
        &prefix,
        &["sim.duration_s=20", "controller.kind=smc"],
    )
    .spawn()
    .unwrap();
    kill9_after("controller", &prefix, Duration::from_secs(6));
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("controller died (signal 9)"),
        "the launcher reports the death: {err}"
    );
    assert!(!o.status.success());
    let rec = latency(&out.join("run.mcap"));
    // The outage: the first run of 20 missed commands (0.2 s, the command timeout); a loaded
    // machine may miss the odd single period before it.
    let first_miss = (0..rec.len().saturating_sub(20))
        .find(|&i| rec[i..i + 20].iter().all(|r| r.1))
        .expect("the kill shows as missed commands");
    let (_, _, v0, w0, _) = rec[first_miss - 1];
    assert!(v0 > 0.5, "the robot was moving ({v0} m/s)");
    // Timeout 0.2 s, then each wheel ramps down at 2 m/s² from its last speed (b = 0.6);
    // two periods of slack for where the kill fell in its period.
    let wheel = v0.abs() + w0.abs() * 0.3;
    let bound = ((0.2 + wheel / 2.0) / 0.01).ceil() as usize + 2;
    let zero = rec[first_miss..]
        .iter()
        .position(|r| r.2 == 0.0 && r.3 == 0.0)
        .expect("wheels reach zero");
    assert!(
        zero <= bound,
        "zero after {zero} periods, bound {bound} (wheel {wheel} m/s)"
    );
    assert_eq!(rec[first_miss + zero].4, 2, "the watchdog fired");
    // The status channel in the log says so: hw-io (process 0) degraded (state 2) with the
    // command-watchdog flag (8). StatusMsg fields: 4 process, 5 state, 7 watchdog_fired, 10 flags.
    let status = &mcap_messages(&out.join("run.mcap"))["/status"];
    let hw_fired = status
        .iter()
        .map(|(_, _, d)| decode_flat(d))
        .any(|m| u(&m, 4) == 0 && u(&m, 5) == 2 && u(&m, 10) & 8 == 8 && u(&m, 7) >= 1);
    assert!(hw_fired, "hw-io reported the fired watchdog on /status");
    assert_no_shm(&prefix);
}

#[test]
fn restarted_estimator_resumes_from_the_last_pose_not_the_start() {
    let (_one_at_a_time, out, prefix) = stack("fault_restart_estimator");
    let child = realtime_run(
        "configs/field-circle-7m.toml",
        &out,
        &prefix,
        &[
            "sim.duration_s=8",
            "metrics.settle_s=0",
            "controller.kind=smc",
            "estimator.kind=ekf",
            "runtime.restart.estimator=on-failure",
        ],
    )
    .spawn()
    .unwrap();
    // 3 s into the run the robot is metres along the circle from its start pose.
    kill9_after("estimator", &prefix, Duration::from_secs(6));
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("restarting estimator"), "{err}");
    assert!(
        err.contains("the estimator resumes from the last pose"),
        "{err}"
    );
    assert!(
        o.status.success(),
        "the run completes after the restart: {err}"
    );
    assert_resumed(&out);
    assert_no_shm(&prefix);
}

/// Every pose against the truth of its period (PoseMsg fields: 1 seq, 4 x, 5 y). A new
/// estimator at the configured start would be metres off; resumed, it is off by what the
/// robot moved while no estimator ran (the watchdog stopping it), until the next fix.
fn assert_resumed(out: &std::path::Path) {
    let msgs = mcap_messages(&out.join("run.mcap"));
    let xy = |topic: &str| -> std::collections::BTreeMap<u64, (f64, f64)> {
        msgs[topic]
            .iter()
            .map(|(_, _, d)| {
                let m = decode_flat(d);
                (u(&m, 1), (f(&m, 4), f(&m, 5)))
            })
            .collect()
    };
    let (pose, truth) = (xy("/pose"), xy("/pose/truth"));
    let start = truth.values().next().copied().unwrap();
    let (mut worst, mut far) = (0.0f64, 0.0f64);
    for (k, (x, y)) in &pose {
        if let Some((tx, ty)) = truth.get(k) {
            worst = worst.max((x - tx).hypot(y - ty));
            far = far.max((tx - start.0).hypot(ty - start.1));
        }
    }
    assert!(far > 1.0, "the robot got {far} m from its start");
    assert!(worst < 0.3, "the pose was {worst} m off the truth at worst");
}

/// The three control nodes composed: one process (`furrow composed`, no process of a node's
/// own), and the killed process is restarted whole, its estimator resuming from the last pose.
#[test]
fn a_killed_composed_process_is_restarted_whole_and_resumes() {
    let (_one_at_a_time, out, prefix) = stack("fault_restart_composed");
    let child = realtime_run(
        "configs/field-circle-7m.toml",
        &out,
        &prefix,
        &[
            "sim.duration_s=8",
            "metrics.settle_s=0",
            "controller.kind=smc",
            "estimator.kind=ekf",
            r#"runtime.compose=["estimator","reference","controller"]"#,
            "runtime.restart.estimator=on-failure",
            "runtime.restart.reference=on-failure",
            "runtime.restart.controller=on-failure",
        ],
    )
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    for alone in ["estimator", "reference", "controller"] {
        assert_eq!(
            pid_of(alone, &prefix),
            None,
            "{alone} runs in its own process"
        );
    }
    kill9_after("composed", &prefix, Duration::from_secs(4));
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("estimator+reference+controller died (signal 9)")
            && err.contains("restarting estimator+reference+controller")
            && err.contains("the estimator resumes from the last pose"),
        "{err}"
    );
    assert!(
        o.status.success(),
        "the run completes after the restart: {err}"
    );
    assert_resumed(&out);
    let rec = latency(&out.join("run.mcap"));
    assert_eq!(rec.len(), 800, "hw-io kept its 800 periods");
    assert!(
        rec[700..].iter().filter(|r| !r.1).count() >= 90,
        "the new process commands the last second"
    );
    assert_no_shm(&prefix);
}

/// Estimator and controller composed, the reference apart and stopped for 1.5 s (SIGSTOP):
/// the composed process waits for the reference's answer a period at most, so its estimator
/// goes on at the control rate while the reference is stopped (before, each period waited
/// 250 ms for it: 4 periods a second), the watchdog stops the wheels, and the run completes
/// once the reference goes on. The estimator's rate is read from its own `/status` heartbeats
/// (the log's `/pose` loses those periods: the logger waits for their references).
#[test]
fn a_composed_estimator_goes_on_while_the_separate_reference_is_stopped() {
    let (_one_at_a_time, out, prefix) = stack("fault_composed_ec_reference");
    let child = realtime_run(
        "configs/field-circle-7m.toml",
        &out,
        &prefix,
        &[
            "sim.duration_s=8",
            "metrics.settle_s=0",
            "controller.kind=smc",
            r#"runtime.compose=["estimator","controller"]"#,
            // The stopped reference sends no heartbeat: 1.5 s stopped plus up to a 0.5 s
            // heartbeat gap must not be taken for a hang (2 s by default).
            "runtime.stall_timeout_s=4",
        ],
    )
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_secs(6));
    let pid = pid_of("reference", &prefix).expect("the reference runs");
    let signal = |s: &str| {
        let ok = Command::new("kill")
            .args([s, &pid.to_string()])
            .status()
            .unwrap();
        assert!(ok.success(), "kill {s} {pid}");
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos() as u64
    };
    let stopped = signal("-STOP");
    std::thread::sleep(Duration::from_millis(1500));
    let resumed = signal("-CONT");
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // StatusMsg fields: 3 publish_ns, 4 process, 6 periods. The estimator's statuses while the
    // reference was stopped (a heartbeat every 0.5 s at least).
    let during: Vec<(u64, u64)> = mcap_messages(&out.join("run.mcap"))["/status"]
        .iter()
        .map(|(_, _, d)| decode_flat(d))
        .filter(|m| u(m, 4) == furrow_control::msg::Process::Estimator as u64)
        .map(|m| (u(&m, 3), u(&m, 6)))
        .filter(|&(t, _)| t > stopped + 50_000_000 && t < resumed)
        .collect();
    assert!(
        during.len() >= 2,
        "estimator statuses while stopped: {during:?}"
    );
    let (first, last) = (during[0], during[during.len() - 1]);
    let rate = (last.1 - first.1) as f64 / ((last.0 - first.0) as f64 * 1e-9);
    assert!(
        rate > 50.0,
        "the estimator did {rate} periods/s while the reference was stopped"
    );
    // The watchdog stopped the wheels meanwhile, and the commands came back after.
    let rec = latency(&out.join("run.mcap"));
    assert!(rec.iter().any(|r| r.4 == 2), "the watchdog fired");
    assert!(
        rec[700..].iter().filter(|r| !r.1).count() >= 90,
        "commands again in the last second"
    );
    assert_no_shm(&prefix);
}

/// Composed and with a core of its own (`runtime.spin_cpu`): the composed process is pinned
/// there and polls (its CPU time is its run time, where blocking processes take a few per
/// cent), every period is recorded, and the sensors-read → applied figure of each period is
/// at most its pose-valid → applied (the sensors are read after the tick).
#[test]
fn a_composed_process_on_its_own_core_polls_and_loses_nothing() {
    let (_one_at_a_time, out, prefix) = stack("realtime_composed_spin");
    let child = realtime_run(
        "configs/field-circle-7m.toml",
        &out,
        &prefix,
        &[
            "sim.duration_s=6",
            "metrics.settle_s=0",
            "controller.kind=smc",
            r#"runtime.compose=["estimator","reference","controller"]"#,
            "runtime.spin_cpu=1",
        ],
    )
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_secs(4));
    let pid = pid_of("composed", &prefix).expect("the composed process runs");
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let hw = pid_of("hw-io", &prefix).expect("hw-io runs");
    let hw_status = std::fs::read_to_string(format!("/proc/{hw}/status")).unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let pinned = status
        .lines()
        .any(|l| l.starts_with("Cpus_allowed_list:") && l.split_whitespace().nth(1) == Some("1"));
    assert!(
        pinned || err.contains("pinning to CPU 1 refused"),
        "neither pinned nor warned: {status}"
    );
    // The others keep off CPU 1 (proc(5) Cpus_allowed_list: "0", "0,2-3", …).
    let allowed = hw_status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        .unwrap()
        .trim()
        .to_string();
    let on_1 = allowed.split(',').any(|r| {
        let mut ends = r.split('-').map(|c| c.parse::<usize>().unwrap());
        let lo = ends.next().unwrap();
        (lo..=ends.next().unwrap_or(lo)).contains(&1)
    });
    assert!(
        !on_1 || err.contains("only CPU this run may use"),
        "hw-io may run on the spinning CPU: {allowed}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["steps"], 600, "every period recorded");
    assert_eq!(s["messages_lost"], 0, "{s}");
    let cpu = &s["cpu_s"];
    assert!(cpu.get("estimator").is_none(), "{cpu}");
    // Polling from its start to the end of the 6 s of periods (3 s of start-up before them
    // are spent connecting, partly blocked).
    let spun = cpu["estimator+reference+controller"].as_f64().unwrap();
    assert!(spun > 5.0, "the composed process polled: {spun} CPU-s");
    // LatencyMsg fields: 4 pose_to_command_ns, 5 command_to_applied_ns, 6 deadline_miss,
    // 10 sensed_to_applied_ns.
    let mut measured = 0;
    for (_, _, d) in &mcap_messages(&out.join("run.mcap"))["/latency"] {
        let m = decode_flat(d);
        if u(&m, 6) == 1 {
            continue;
        }
        let (p2c, c2a, s2a) = (u(&m, 4), u(&m, 5), u(&m, 10));
        assert!(
            s2a > 0 && s2a <= p2c + c2a,
            "{s2a} ns against {p2c} + {c2a} ns"
        );
        measured += 1;
    }
    assert!(measured >= 590, "{measured} periods measured");
    assert_no_shm(&prefix);
}

#[test]
fn restarted_controller_resumes_and_the_run_completes() {
    let (_one_at_a_time, out, prefix) = stack("fault_restart_controller");
    let child = realtime_run(
        "configs/field-circle-7m.toml",
        &out,
        &prefix,
        &[
            "sim.duration_s=10",
            "metrics.settle_s=0",
            "controller.kind=smc",
            "runtime.restart.controller=on-failure",
        ],
    )
    .spawn()
    .unwrap();
    kill9_after("controller", &prefix, Duration::from_secs(6));
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("controller died (signal 9)"), "{err}");
    assert!(err.contains("restarting controller"), "{err}");
    assert!(
        o.status.success(),
        "the run completes after the restart: {err}"
    );
    let rec = latency(&out.join("run.mcap"));
    assert_eq!(rec.len(), 1000, "hw-io kept its 1000 periods");
    // Commands flowed in the last second: the new controller drives the robot.
    let tail = &rec[900..];
    assert!(
        tail.iter().filter(|r| !r.1).count() >= 90,
        "commands arrive at the end"
    );
    assert!(tail.iter().all(|r| r.2 > 0.5), "and the robot moves");
    // The new controller (its period count starts again) answers the newest reference, not the
    // up to 512 its predecessor left in the channel's history (6 s at 100 Hz fill it): those
    // are skipped and counted, and none is answered late with a stop for a stale pose (the
    // newest reference is at most a period old, as hw-io kept ticking).
    // StatusMsg fields: 4 process, 6 periods, 7 watchdog_fired, 9 dropped.
    let status: Vec<_> = mcap_messages(&out.join("run.mcap"))["/status"]
        .iter()
        .map(|(_, _, d)| decode_flat(d))
        .filter(|m| u(m, 4) == furrow_control::msg::Process::Controller as u64)
        .map(|m| (u(&m, 6), u(&m, 7), u(&m, 9)))
        .collect();
    let restart = status
        .windows(2)
        .position(|w| w[1].0 < w[0].0)
        .expect("the new controller's periods start again")
        + 1;
    // Its first status after 100 answered periods (1 s at 100 Hz), before the run's end, when
    // a controller without references commands stops for the last, aging pose.
    let (_, stale_stops, skipped) = *status[restart..]
        .iter()
        .find(|s| s.0 >= 100)
        .expect("the new controller answers periods");
    eprintln!("restarted controller: {skipped} old messages skipped, {stale_stops} stale stops");
    assert!(skipped >= 100, "old references skipped: {skipped}");
    assert!(
        stale_stops < 10,
        "old references answered with a stop: {stale_stops}"
    );
    assert_no_shm(&prefix);
}

#[test]
fn killed_logger_leaves_the_loop_running_and_a_readable_partial_log() {
    let (_one_at_a_time, out, prefix) = stack("fault_kill_logger");
    let child = realtime_run(
        "configs/field-circle-7m.toml",
        &out,
        &prefix,
        &[
            "sim.duration_s=6",
            "metrics.settle_s=0",
            "controller.kind=smc",
        ],
    )
    .spawn()
    .unwrap();
    // 3 s to start, then 2.5 s of logging: at least two chunks flushed (once a second).
    kill9_after("logger", &prefix, Duration::from_millis(5500));
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("logger died (signal 9)"), "{err}");
    // The control loop did all its periods, and commands never stopped flowing.
    assert!(
        err.contains("hw-io: 600 periods, command watchdog fired 0 times"),
        "{err}"
    );
    assert!(!o.status.success(), "the launcher reports the lost log");
    let msgs = mcap_messages(&out.join("run.mcap"));
    let n = msgs.get("/pose/truth").map_or(0, |v| v.len());
    assert!(
        n >= 100,
        "at least one flushed second of periods is readable, got {n}"
    );
    assert!(n < 600, "the file really is partial ({n} periods)");
    assert_no_shm(&prefix);
}

#[test]
fn a_process_that_does_not_answer_sigterm_is_killed_and_the_log_says_it_ended_early() {
    let (_one_at_a_time, out, prefix) = stack("fault_sigterm");
    // A long real-time run: the estimator is stopped (SIGSTOP: it cannot handle SIGTERM), then
    // the launcher is asked to stop before its stall timeout (2 s) would notice.
    let child = run_cmd(
        "configs/row-offset.toml",
        &out,
        &prefix,
        &["--clock", "realtime", "--set", "sim.duration_s=60"],
    )
    .spawn()
    .unwrap();
    let launcher = child.id().to_string();
    std::thread::sleep(Duration::from_secs(5));
    let estimator = common::wait_pid("estimator", &prefix);
    let kill = |sig: &str, pid: &str| {
        assert!(Command::new("kill")
            .args([sig, pid])
            .status()
            .unwrap()
            .success());
    };
    kill("-STOP", &estimator.to_string());
    std::thread::sleep(Duration::from_millis(500));
    kill("-TERM", &launcher);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("estimator ignored SIGTERM for 3 s; killed"),
        "{err}"
    );
    assert!(err.contains("interrupted"), "{err}");
    assert!(
        !o.status.success(),
        "an interrupted run is not a complete one"
    );
    // The logger got its SIGTERM and wrote what it had, saying why it ended early.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let ended = summary["ended_early"].as_str().unwrap_or_default();
    assert!(
        ended.starts_with("stop requested (SIGTERM or SIGINT) after "),
        "{summary}"
    );
    let periods = summary["steps"].as_u64().unwrap();
    // 5 s after launch is 2 s into the run (100 Hz): about 200 periods and the 0.5 s after.
    assert!((100..600).contains(&periods), "{periods} periods recorded");
    assert_no_shm(&prefix);
}

/// Files under `prefix` in /dev/shm and /tmp/iceoryx2 (what a run left).
fn left_under(prefix: &str) -> Vec<String> {
    [
        "/dev/shm",
        "/tmp/iceoryx2",
        "/tmp/iceoryx2/nodes",
        "/tmp/iceoryx2/services",
    ]
    .iter()
    .flat_map(|d| std::fs::read_dir(d).into_iter().flatten().flatten())
    .map(|e| e.file_name().to_string_lossy().to_string())
    .filter(|n| n.starts_with(prefix))
    .collect()
}

#[test]
fn a_second_run_of_the_robot_is_refused_and_a_killed_launchers_run_is_cleaned_by_the_next() {
    let (_one_at_a_time, out, prefix) = stack("fault_kill_launcher");
    let long = ["--clock", "realtime", "--set", "sim.duration_s=60"];
    let child = run_cmd("configs/row-offset.toml", &out, &prefix, &long)
        .spawn()
        .unwrap();
    let launcher = child.id().to_string();
    common::wait_pid("hw-io", &prefix);
    std::thread::sleep(Duration::from_secs(1));
    // The same robot and prefix while it runs: refused, naming the live run.
    let o = run_cmd(
        "configs/row-offset.toml",
        &fresh_dir("fault_kill_launcher_2"),
        &prefix,
        &[],
    )
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("robot 'row' is already running"), "{err}");
    // kill -9 of the launcher: its children get SIGTERM (they die with it) and go.
    assert!(Command::new("kill")
        .args(["-9", &launcher])
        .status()
        .unwrap()
        .success());
    let _ = child.wait_with_output();
    let t1 = Instant::now();
    while ["hw-io", "estimator", "reference", "controller", "logger"]
        .iter()
        .any(|p| pid_of(p, &prefix).is_some())
    {
        assert!(
            t1.elapsed() < Duration::from_secs(5),
            "children outlived the launcher by 5 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // The next start of the robot cleans what the killed launcher left, runs, and leaves
    // nothing itself.
    let left = left_under(&prefix);
    eprintln!("left by the killed launcher: {left:?}");
    let o = run_cmd(
        "configs/row-offset.toml",
        &fresh_dir("fault_kill_launcher_3"),
        &prefix,
        &["--set", "sim.duration_s=2", "--set", "metrics.settle_s=0"],
    )
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // A launcher killed with -9 cannot remove its own node: something is always left.
    assert!(!left.is_empty(), "the killed launcher left nothing?");
    assert!(
        err.contains("an earlier run"),
        "left {left:?}, yet no clean-up said: {err}"
    );
    let after = left_under(&prefix);
    assert!(after.is_empty(), "left after the next run: {after:?}");
}

/// The second robot starts once the first one's processes run, so its start-up checks see a
/// live run of another robot under the prefix, which is not its own (before the launcher
/// told the two apart this failed 3 of 3 runs: "robot 'row' is already running (iceoryx2
/// node field-launcher …)").
#[test]
fn two_robots_share_a_machine_and_a_prefix_without_crosstalk() {
    let _one_at_a_time = serial();
    // Same iceoryx2 prefix on purpose: only the robot names keep the services apart.
    let prefix = format!("furrow_test_two_{}_", std::process::id());
    let a = fresh_dir("two_robots_a");
    let b = fresh_dir("two_robots_b");
    let ca = run_cmd(
        "configs/field-circle-7m.toml",
        &a,
        &prefix,
        &["--set", "sim.duration_s=20"],
    )
    .spawn()
    .unwrap();
    common::wait_pid("hw-io", &prefix);
    let cb = run_cmd("configs/row-offset.toml", &b, &prefix, &[])
        .spawn()
        .unwrap();
    let (oa, ob) = (
        ca.wait_with_output().unwrap(),
        cb.wait_with_output().unwrap(),
    );
    assert!(
        oa.status.success(),
        "{}",
        String::from_utf8_lossy(&oa.stderr)
    );
    assert!(
        ob.status.success(),
        "{}",
        String::from_utf8_lossy(&ob.stderr)
    );
    let (sa, sb) = (fresh_dir("two_robots_sim_a"), fresh_dir("two_robots_sim_b"));
    common::sim("configs/field-circle-7m.toml", &sa, &["sim.duration_s=20"]);
    common::sim("configs/row-offset.toml", &sb, &[]);
    // Any crosstalk would put the other robot's messages (or lose some) in a log.
    assert_same_messages(&a.join("run.mcap"), &sa.join("run.mcap"));
    assert_same_messages(&b.join("run.mcap"), &sb.join("run.mcap"));
    assert_no_shm(&prefix);
}

/// A 30 s real-time run of `law` on the field circle next to lockstep: without a missed
/// deadline every command was computed from lockstep's messages, only later, so the trajectory
/// is lockstep's to the bit; with misses (a held command) the cross-track p95 is within
/// `ratio` (low, high) of lockstep's. Returns (real-time p95, lockstep p95, deadline misses).
fn realtime_against_lockstep(law: &str, ratio: (f64, f64)) -> (f64, f64, u64) {
    let (_one_at_a_time, out, prefix) = stack(&format!("realtime_30s_{law}"));
    let k = format!("controller.kind={law}");
    let sets = ["--set", "sim.duration_s=30", "--set", &k];
    let child = run_cmd(
        "configs/field-circle-7m.toml",
        &out,
        &prefix,
        &[&["--clock", "realtime"][..], &sets].concat(),
    )
    .spawn()
    .unwrap();
    // Normal scheduling: every process runs with a 1 ns timer slack (proc(5), default 50 000).
    std::thread::sleep(Duration::from_secs(5));
    for p in ["hw-io", "estimator", "controller"] {
        let pid = pid_of(p, &prefix).unwrap_or_else(|| panic!("{p} running"));
        let slack = std::fs::read_to_string(format!("/proc/{pid}/timerslack_ns")).unwrap();
        assert_eq!(slack.trim(), "1", "timer slack of {p}");
    }
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rt: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let ls = common::sim(
        "configs/field-circle-7m.toml",
        &fresh_dir(&format!("realtime_30s_{law}_lockstep")),
        &["sim.duration_s=30", &k],
    );
    let (p_rt, p_ls) = (
        common::num(&rt, "/cross_track_error_m/p95"),
        common::num(&ls, "/cross_track_error_m/p95"),
    );
    let misses = rt["deadline_misses"].as_u64().unwrap();
    eprintln!(
        "{law} cross-track p95: realtime {p_rt} m, lockstep {p_ls} m; {misses} deadline misses; latency {}",
        rt["latency_us"]
    );
    if misses == 0 {
        assert_eq!(
            rt["cross_track_error_m"], ls["cross_track_error_m"],
            "no deadline missed, yet the trajectory differs from lockstep"
        );
    }
    assert!(
        (ratio.0 * p_ls..=ratio.1 * p_ls).contains(&p_rt),
        "{law}: realtime p95 {p_rt} vs lockstep {p_ls}"
    );
    assert_eq!(rt["steps"], 3000, "every period recorded");
    assert_eq!(
        rt["messages_lost"], 0,
        "no message lost on the control path"
    );
    assert!(
        rt["latency_us"]["p50"].as_f64().unwrap() > 0.0,
        "latency measured"
    );
    assert_no_shm(&prefix);
    (p_rt, p_ls, misses)
}

#[test]
fn realtime_run_tracks_like_lockstep_and_loses_no_message() {
    realtime_against_lockstep("smc", (0.8, 1.2));
}

/// The config's own law, the paper's: saturated and chattering all the time, it is chaotic —
/// one held command puts it on another orbit (two 30 s runs: 0.4927 m with no miss, lockstep's
/// to the bit; 0.3520 m with 2 misses; through the serial devices 0.20–0.56 m, see
/// devices_run). So without a miss it is lockstep's exactly, and with misses the bound it
/// meets is the regime: within a factor of 3 of lockstep, tens of centimetres off, never
/// smc's 2 cm.
#[test]
fn realtime_xue2018_stays_in_its_lockstep_regime() {
    let (p_rt, _, _) = realtime_against_lockstep("xue2018", (1.0 / 3.0, 3.0));
    assert!(p_rt > 0.1, "xue2018 does not track like smc: {p_rt} m");
}

#[test]
fn realtime_settings_are_applied_or_warned_about() {
    let (_one_at_a_time, out, prefix) = stack("rt_settings");
    let child = realtime_run(
        "configs/row-offset.toml",
        &out,
        &prefix,
        &[
            "sim.duration_s=4",
            "metrics.settle_s=0",
            "runtime.rt.hw_io.cpu=1",
            "runtime.rt.hw_io.sched_fifo_priority=10",
        ],
    )
    .spawn()
    .unwrap();
    // hw-io applies its settings once connected, before period 0 (3 s after launch).
    std::thread::sleep(Duration::from_secs(4));
    let pid = pid_of("hw-io", &prefix).expect("hw-io running");
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // proc(5): the main thread's timer slack in ns (the default is 50 000).
    let slack = std::fs::read_to_string(format!("/proc/{pid}/timerslack_ns")).unwrap();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // proc(5): Cpus_allowed_list in status; policy is field 41 of stat (1 = SCHED_FIFO), counted
    // after the command name in parentheses.
    let pinned = status
        .lines()
        .any(|l| l.starts_with("Cpus_allowed_list:") && l.split_whitespace().nth(1) == Some("1"));
    let after_comm = &stat[stat.rfind(')').unwrap() + 2..];
    let policy: u32 = after_comm
        .split_whitespace()
        .nth(41 - 3)
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        pinned || err.contains("pinning to CPU 1 refused"),
        "neither pinned nor warned: {status}"
    );
    assert!(
        policy == 1 || err.contains("SCHED_FIFO priority 10 refused"),
        "policy {policy}, no warning: {err}"
    );
    // 1 ns as set; a SCHED_FIFO thread's slack reads 0 (real-time threads have none).
    let slack = slack.trim();
    assert!(
        slack == "1" || (policy == 1 && slack == "0"),
        "timer slack of hw-io {slack} ns (policy {policy})"
    );
    assert_no_shm(&prefix);
}
