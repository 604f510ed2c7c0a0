//! The fault matrix: every process of a real-time stack killed (SIGKILL), paused for 1 s
//! (SIGSTOP, then SIGCONT) and stopped for good (SIGSTOP), and the output directory full or
//! read-only — each fault made from outside, as a crash, a hang or a full disk would come.
//!
//! Each cell asserts, from the log and the launcher's exit:
//! - the wheels are commanded to zero within `command_timeout_s` plus the ramp down from full
//!   speed (plus two periods: the watchdog acts at a period boundary, and the last command
//!   before the fault is one period old) — where the robot is to stop; a device gone within
//!   the ramp and the two periods alone (hw-io holds the wheels at once);
//! - the run ends with the expected exit status and a message naming the process, within the
//!   stall timeout plus the time the launcher gives the watchdog and the ramp, plus 1 s;
//! - the log is readable up to at most 1 s before the fault (a chunk is closed every second);
//! - nothing of the run is left in /dev/shm.
//!
//! The device cells run the stack on `furrow emulate`'s serial devices and unplug the GPS
//! receiver's or the motor controller's port for good; the fault's time is the emulator's.
//!
//! The matrix is printed, and written to `docs/fault-matrix.md` with `FURROW_WRITE_DOCS=1`.
//!
//! The disk faults run the launcher in its own mount namespace (`unshare -m`, as root) with a
//! small tmpfs over /dev/shm or the output directory: the real file systems, full or read-only.

mod common;
use common::emulator::Emulator;
use common::{assert_no_shm, decode_flat, f, fresh_dir, mcap_messages, shm_entries, u};
use std::fmt::Write as _;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

const CONFIG: &str = "configs/field-circle-7m.toml";
/// `runtime.command_timeout_s` and the ramp from full speed of `CONFIG` (2 m/s at 2 m/s²).
const COMMAND_TIMEOUT_S: f64 = 0.2;
const RAMP_S: f64 = 1.0;
const PERIOD_S: f64 = 0.01;
const STALL_S: f64 = 2.0;
/// What the launcher waits after a failure for the watchdog and the ramp (launcher.rs).
const STOP_WAIT_S: f64 = COMMAND_TIMEOUT_S + RAMP_S + 0.3;
/// The run: 3 s to start (the real-time origin), the fault 2 s into the run.
const DURATION_S: f64 = 7.0;
const FAULT_AFTER_S: f64 = 5.0;

#[derive(Clone, Copy, PartialEq, Debug)]
enum Fault {
    Kill,
    Pause,
    StopForGood,
    /// A device's port gone (the emulator closes its pty and removes the link).
    Unplug,
}

impl Fault {
    fn name(self) -> &'static str {
        match self {
            Fault::Kill => "SIGKILL",
            Fault::Pause => "SIGSTOP 1 s, SIGCONT",
            Fault::StopForGood => "SIGSTOP for good",
            Fault::Unplug => "unplugged for good",
        }
    }
}

/// What a cell expects.
struct Expect {
    /// The wheels are to be stopped (not when the logger fails, by design; not when hw-io,
    /// which drives them, is gone — the motor controller's own watchdog stops a real robot).
    stop: bool,
    success: bool,
    /// In the stack's stderr.
    says: Vec<String>,
}

fn expect(process: &str, fault: Fault) -> Expect {
    let control = matches!(process, "estimator" | "reference" | "controller");
    let (stop, success, says) = match (process, fault) {
        (_, Fault::Pause) => (control, true, vec![]),
        (device, Fault::Unplug) => (
            true,
            false,
            vec![
                device.to_string(),
                "unavailable for 2 s (runtime.stall_timeout_s): the wheels are stopped".into(),
            ],
        ),
        ("logger", Fault::Kill) => (
            false,
            false,
            vec!["logger died (signal 9); the run goes on".into()],
        ),
        ("logger", Fault::StopForGood) => (false, false, vec!["logger stopped answering".into()]),
        (p, Fault::Kill) => (control, false, vec![format!("{p} died (signal 9)")]),
        (p, Fault::StopForGood) => (control, false, vec![format!("{p} stopped answering")]),
    };
    Expect {
        stop,
        success,
        says,
    }
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

fn signal(pid: i32, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig} {pid}");
}

/// One measured cell.
struct Measured {
    process: String,
    fault: Fault,
    stop_s: Option<f64>,
    end_s: f64,
    log_loss_s: f64,
    exit: Option<i32>,
    failures: Vec<String>,
}

/// The stacks of these tests run one at a time: their timing bounds assume the machine.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The devices of the device cells: their name in hw-io's message, the emulator's option that
/// unplugs them.
const DEVICES: [(&str, &str); 2] = [
    ("the GPS receiver (hw.gps.port = ", "--gps-unplug"),
    ("the motor controller (hw.motor.port = ", "--motor-unplug"),
];

/// `process`: a process of the stack, or for [`Fault::Unplug`] a device of [`DEVICES`].
fn run_cell(process: &str, fault: Fault) -> Measured {
    let label = process
        .split(" (")
        .next()
        .unwrap()
        .trim_start_matches("the ");
    let name = format!("matrix_{}_{fault:?}", label.replace(' ', "_"));
    let out = fresh_dir(&name);
    let prefix = format!("furrow_test_{name}_{}_", std::process::id());
    // A device cell: the stack on the emulator's serial devices, one of them unplugged
    // FAULT_AFTER_S after the start, for good.
    let emu = DEVICES.iter().find(|d| d.0 == process).map(|&(_, unplug)| {
        let at = format!("{FAULT_AFTER_S}:1000");
        Emulator::start(CONFIG, &fresh_dir(&format!("{name}_emu")), &[unplug, &at])
    });
    let mut serial = Vec::new();
    if let Some(e) = &emu {
        serial = e.hw_sets().to_vec();
    }
    let child = Command::new(env!("CARGO_BIN_EXE_furrow"))
        .current_dir(common::root())
        .args([
            "run",
            CONFIG,
            "--out",
            out.to_str().unwrap(),
            "--prefix",
            &prefix,
        ])
        .args(["--clock", "realtime", "--quiet"])
        .args(["--set", &format!("sim.duration_s={DURATION_S}")])
        .args([
            "--set",
            "metrics.settle_s=0",
            "--set",
            "controller.kind=smc",
        ])
        .args(serial.iter().flat_map(|s| ["--set", s]))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let pid = (fault != Fault::Unplug).then(|| common::wait_pid(process, &prefix));
    std::thread::sleep(Duration::from_secs_f64(FAULT_AFTER_S).saturating_sub(t0.elapsed()));
    let mut fault_ns = now_ns();
    let pid = pid.unwrap_or(0);
    match fault {
        Fault::Kill => signal(pid, "-KILL"),
        Fault::Pause => {
            signal(pid, "-STOP");
            std::thread::sleep(Duration::from_secs(1));
            signal(pid, "-CONT");
        }
        Fault::StopForGood => signal(pid, "-STOP"),
        Fault::Unplug => {}
    }
    let o = child.wait_with_output().unwrap();
    let ended_ns = now_ns();
    let mut err = String::from_utf8_lossy(&o.stderr).to_string();
    if let Some(e) = emu {
        // The emulator says when it unplugged the port.
        let (emu_err, _) = e.finish();
        fault_ns = emu_err
            .lines()
            .find_map(|l| {
                l.split_once("port unplugged at unix ")?
                    .1
                    .parse::<f64>()
                    .ok()
            })
            .map(|s| (s * 1e9) as u64)
            .unwrap_or_else(|| panic!("the emulator reports no unplug: {emu_err}"));
        err += &format!("--- emulator:\n{emu_err}");
    }
    let end_s = ended_ns.saturating_sub(fault_ns) as f64 * 1e-9;
    let want = expect(process, fault);
    let mut failures = Vec::new();
    let mut fail = |what: String| failures.push(format!("{what}\n--- stderr:\n{err}"));

    if o.status.success() != want.success {
        fail(format!(
            "exit {:?}, expected success = {}",
            o.status.code(),
            want.success
        ));
    }
    for says in &want.says {
        if !err.contains(says) {
            fail(format!("stderr lacks '{says}'"));
        }
    }
    // A failed run ends once detected (at once for a kill, after the stall timeout for a
    // hang) and stopped; a paused one runs to its end.
    let end_bound = if want.success || process == "logger" {
        DURATION_S - (FAULT_AFTER_S - 3.0) + 1.0
    } else {
        STALL_S + STOP_WAIT_S + 1.0
    };
    if end_s > end_bound {
        fail(format!(
            "ended {end_s:.2} s after the fault, bound {end_bound:.2} s"
        ));
    }

    let msgs = mcap_messages(&out.join("run.mcap"));
    let newest = msgs
        .values()
        .flat_map(|v| v.iter().map(|(_, publish, _)| *publish))
        .max()
        .unwrap_or(0);
    let log_loss_s = fault_ns.saturating_sub(newest) as f64 * 1e-9;
    if log_loss_s > 1.0 {
        fail(format!("the log ends {log_loss_s:.2} s before the fault"));
    }
    // LatencyMsg fields: 3 publish_ns, 7 applied_v, 8 applied_omega.
    let applied: Vec<(u64, f64, f64)> = msgs
        .get("/latency")
        .map(|v| {
            v.iter()
                .map(|(_, _, d)| {
                    let m = decode_flat(d);
                    (u(&m, 3), f(&m, 7), f(&m, 8))
                })
                .collect()
        })
        .unwrap_or_default();
    let moving_before = applied
        .iter()
        .any(|&(t, v, _)| t < fault_ns && t + 1_500_000_000 > fault_ns && v.abs() > 0.1);
    if !moving_before {
        fail("the robot was not moving in the 1.5 s before the fault".into());
    }
    let stop_s = applied
        .iter()
        .find(|&&(t, v, w)| t > fault_ns && v.abs() < 1e-9 && w.abs() < 1e-9)
        .map(|&(t, _, _)| (t - fault_ns) as f64 * 1e-9);
    // A device gone holds the wheels at once: no command timeout is waited for.
    let timeout = if fault == Fault::Unplug {
        0.0
    } else {
        COMMAND_TIMEOUT_S
    };
    let stop_bound = timeout + RAMP_S + 2.0 * PERIOD_S;
    if want.stop {
        match stop_s {
            Some(s) if s <= stop_bound => {}
            Some(s) => fail(format!(
                "wheels at zero {s:.3} s after the fault, bound {stop_bound:.3} s"
            )),
            None => fail("the wheels were never commanded to zero after the fault".into()),
        }
    }
    let left = shm_entries(&prefix);
    if !left.is_empty() {
        fail(format!("left in /dev/shm: {left:?}"));
    }
    Measured {
        process: label.into(),
        fault,
        stop_s: stop_s.filter(|_| want.stop),
        end_s,
        log_loss_s,
        exit: o.status.code(),
        failures,
    }
}

/// Markdown table of the cells.
fn table(cells: &[Measured]) -> String {
    let mut t = String::from(
        "| process | fault | wheels at zero after (s) | run ended after (s) | exit | log lost before the fault (s) | result |\n|---|---|---|---|---|---|---|\n",
    );
    for c in cells {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {:.2} | {} | {:.2} | {} |",
            c.process,
            c.fault.name(),
            c.stop_s
                .map_or("— (robot goes on)".into(), |s| format!("{s:.3}")),
            c.end_s,
            c.exit.map_or("signal".into(), |e| e.to_string()),
            c.log_loss_s,
            if c.failures.is_empty() {
                "pass"
            } else {
                "FAIL"
            }
        );
    }
    t
}

#[test]
fn every_process_fault_stops_the_wheels_ends_the_run_and_keeps_the_log() {
    let _one_at_a_time = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut cells = Vec::new();
    for process in ["hw-io", "estimator", "reference", "controller", "logger"] {
        for fault in [Fault::Kill, Fault::Pause, Fault::StopForGood] {
            cells.push(run_cell(process, fault));
        }
    }
    for (device, _) in DEVICES {
        cells.push(run_cell(device, Fault::Unplug));
    }
    let t = table(&cells);
    println!("{t}");
    if std::env::var_os("FURROW_WRITE_DOCS").is_some() {
        std::fs::write(common::root().join("docs/fault-matrix.md"), format!("# Fault matrix\n\nWritten by `FURROW_WRITE_DOCS=1 cargo test --release --test fault_matrix`; the bounds are in that test's header. hw-io's cells show no wheel stop: the simulated robot is inside hw-io, and a real one's motor controller stops by its own watchdog (`watchdog_timeout_s`, [devices.md](devices.md)). A failing logger does not stop the robot: the run goes on without a log and ends with an error. A device unplugged for good holds the wheels at zero at once and ends the run after `runtime.stall_timeout_s` (2 s), with the launcher's wait for the stop after it.\n\n{t}")).unwrap();
    }
    let failed: Vec<String> = cells
        .iter()
        .flat_map(|c| {
            c.failures
                .iter()
                .map(move |f| format!("{} {}: {f}", c.process, c.fault.name()))
        })
        .collect();
    assert!(failed.is_empty(), "{}\n{}", t, failed.join("\n\n"));
    for c in &cells {
        let name = c.process.replace(' ', "_");
        assert_no_shm(&format!("furrow_test_matrix_{name}_{:?}_", c.fault));
    }
}

/// Runs `furrow run` in a private mount namespace after `mounts` (shell commands); copies the
/// output directory's `run.mcap` to `keep` before the namespace goes. Returns the exit status
/// and stderr, each line with the wall time (ns) it arrived.
fn run_in_namespace(
    mounts: &str,
    out: &std::path::Path,
    keep: &std::path::Path,
    prefix: &str,
    sets: &[&str],
) -> (std::process::ExitStatus, Vec<(u64, String)>) {
    use std::io::BufRead as _;
    let exe = env!("CARGO_BIN_EXE_furrow");
    let mut run = format!(
        "{exe} run {CONFIG} --out {} --prefix {prefix} --quiet --clock realtime",
        out.display()
    );
    for s in sets {
        run += &format!(" --set {s}");
    }
    let script = format!(
        "set -e; {mounts}; set +e; {run}; rc=$?; cp {0}/run.mcap {1}/ 2>/dev/null; exit $rc",
        out.display(),
        keep.display()
    );
    let mut child = Command::new("unshare")
        .args(["-m", "sh", "-c", &script])
        .current_dir(common::root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("unshare (util-linux) runs the launcher in its own mount namespace");
    let lines: Vec<(u64, String)> = std::io::BufReader::new(child.stderr.take().unwrap())
        .lines()
        .map_while(Result::ok)
        .map(|l| (now_ns(), l))
        .collect();
    (child.wait().unwrap(), lines)
}

fn text(lines: &[(u64, String)]) -> String {
    lines
        .iter()
        .map(|(_, l)| l.as_str())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn a_full_or_read_only_disk_is_a_clear_error_and_the_log_so_far_survives() {
    let _one_at_a_time = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let base = fresh_dir("matrix_disk");
    let keep = base.join("keep");
    std::fs::create_dir_all(&keep).unwrap();
    let out = base.join("out");
    let pid = std::process::id();
    let run_sets = [
        "sim.duration_s=7",
        "metrics.settle_s=0",
        "controller.kind=smc",
    ];

    // /dev/shm with 8 MiB: refused before any process starts, nothing left behind.
    let prefix = format!("furrow_test_shm_full_{pid}_");
    let t = Instant::now();
    let (st, err) = run_in_namespace(
        "mount -t tmpfs -o size=8m tmpfs /dev/shm",
        &out,
        &keep,
        &prefix,
        &run_sets,
    );
    let err = text(&err);
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(
        err.contains("/dev/shm has 8192 KiB free, a run needs 32 MiB"),
        "{err}"
    );
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "refused at once, not after a stall"
    );
    let left: Vec<_> = std::fs::read_dir("/tmp/iceoryx2/nodes")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "{left:?}");

    // A read-only output directory: refused before any process starts.
    let prefix = format!("furrow_test_out_ro_{pid}_");
    let (st, err) = run_in_namespace(
        &format!(
            "mkdir -p {0}; mount -t tmpfs -o ro,size=1m tmpfs {0}",
            out.display()
        ),
        &out,
        &keep,
        &prefix,
        &run_sets,
    );
    let err = text(&err);
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "cannot write to the output directory {}",
            out.display()
        )) && err.contains("Read-only file system"),
        "{err}"
    );
    assert_no_shm(&prefix);

    // An output directory that fills 2-3 s into the run (the log grows ~57 KB/s): the logger
    // fails with the reason, the robot is not stopped for it, the log so far is readable.
    let prefix = format!("furrow_test_out_full_{pid}_");
    let (st, lines) = run_in_namespace(
        &format!(
            "mkdir -p {0}; mount -t tmpfs -o size=160k tmpfs {0}",
            out.display()
        ),
        &out,
        &keep,
        &prefix,
        &run_sets,
    );
    let err = text(&lines);
    assert_eq!(st.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    let (fault_ns, _) = lines
        .iter()
        .find(|(_, l)| l.contains("logger died"))
        .unwrap_or_else(|| panic!("the launcher reports the logger: {err}"));
    assert!(
        err.contains("hw-io: 700 periods"),
        "the robot went on: {err}"
    );
    let msgs = mcap_messages(&keep.join("run.mcap"));
    let newest = msgs
        .values()
        .flat_map(|v| v.iter().map(|(_, p, _)| *p))
        .max()
        .expect("the log so far is readable");
    let loss_s = fault_ns.saturating_sub(newest) as f64 * 1e-9;
    assert!(
        loss_s <= 1.0,
        "the log ends {loss_s:.2} s before the disk filled"
    );
    println!("out of disk: the log ends {loss_s:.2} s before the logger failed");
    assert_no_shm(&prefix);
}
