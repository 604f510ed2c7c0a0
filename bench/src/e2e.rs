//! `furrow bench e2e`: the real stack end to end — `furrow run` on the real-time clock with
//! simulated hw-io over iceoryx2 — at 1 kHz and at 100 Hz, as five processes, on one CPU,
//! and with estimator, reference and controller composed in one process (blocking, and
//! polling on a core of its own); and the five processes with their channels over Unix
//! sockets, blocking and polling, against the same over iceoryx2; and the five processes with
//! the live view (`--live`) and a WebSocket client reading every channel, and the ROS 2
//! bridge (`--ros2`), against without.
//!
//! Latency is hw-io's own measurement, one record per period on the log's `/latency` channel:
//! pose valid (the period's tick) → command published by the controller → command taken by
//! hw-io, and sensors read (when the late tick woke hw-io) → command taken. Percentiles are
//! computed here from every record of the MCAP log (the summary's figures, computed by the
//! logger from the same records, are checked against them). CPU per
//! process comes from the launcher (`cpu_s` in summary.json).

use crate::error::{bail, Context, Result};
use serde_json::{json, Value};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use furrow_control::msg::Process;
use furrow_log::summary::{CpuSummary, RunSummary};

use super::stats::Stats;
use super::table::{us, Table};
use super::{Report, Target};

/// Default periods at 1 kHz (20 s); the 100 Hz run lasts as long.
pub const DEFAULT_SAMPLES: u64 = 20_000;
const CONFIG: &str = include_str!("../../configs/field-circle-7m.toml");
const LIVE_CLIENT_PY: &str = include_str!("../../tests/support/live_client.py");
/// Samples (ns) of every period whose command was in time.
type Samples = Vec<u64>;

/// Per period of `/latency` with its command in time: (pose→command, command→applied,
/// sensors read→applied) ns, and the number of deadline misses, read with the analysis's
/// schema-driven reader.
fn latencies(log: &Path) -> Result<(Samples, Samples, Samples, u64)> {
    use furrow_analysis::frame::{bools, f64s};
    use furrow_analysis::read::{read_log, ReadOptions};
    use furrow_control::msg::topic::LATENCY;
    let opts = ReadOptions {
        topics: Some(vec![LATENCY.to_string()]),
        ..ReadOptions::default()
    };
    let read = read_log(log, &opts)?;
    let df = read
        .channel(LATENCY)
        .with_context(|| format!("{}: no {LATENCY} channel", log.display()))?;
    let miss = bools(df, LATENCY, "deadline_miss")?;
    let p2c = f64s(df, LATENCY, "pose_to_command_ns")?;
    let c2a = f64s(df, LATENCY, "command_to_applied_ns")?;
    let s2a = f64s(df, LATENCY, "sensed_to_applied_ns")?;
    let source = f64s(df, LATENCY, "source")?;
    let (mut a, mut b, mut c, mut misses) = (Vec::new(), Vec::new(), Vec::new(), 0);
    for i in 0..miss.len() {
        // A teleop period has no command of its own to time.
        if source[i] == f64::from(furrow_control::msg::command_source::TELEOP) {
            continue;
        }
        if miss[i] {
            misses += 1;
            continue;
        }
        // −1 means none arrived; a period in time always has both.
        a.push(p2c[i].max(0.0) as u64);
        b.push(c2a[i].max(0.0) as u64);
        c.push(s2a[i].max(0.0) as u64);
    }
    Ok((a, b, c, misses))
}

/// The CPU table's rows: every process of any run (composed ones by their nodes' names), then
/// the launcher.
fn cpu_names(runs: &[RunResult]) -> Vec<String> {
    let mut names: Vec<String> = Process::ALL.iter().map(|p| p.name().to_string()).collect();
    for r in runs {
        for k in r.summary.cpu.iter().flat_map(|c| c.cpu_s.keys()) {
            if !names.contains(k) && k != CpuSummary::LAUNCHER {
                names.push(k.clone());
            }
        }
    }
    names.push(CpuSummary::LAUNCHER.into());
    names
}

/// How the stack is deployed for a run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
enum Deployment {
    /// A process per node.
    Separate,
    /// A process per node, all pinned to one CPU (`[runtime.rt.<process>] cpu`).
    OneCpu,
    /// Estimator, reference and controller in one process (`runtime.compose`).
    Composed,
    /// Composed, on a CPU of its own that it polls on (`runtime.spin_cpu`).
    ComposedSpin,
    /// A process per node, the estimator polling on a CPU of its own.
    SeparateSpin,
    /// A process per node over Unix sockets (`runtime.transport = "unix"`).
    Unix,
    /// Over Unix sockets, the estimator polling on a CPU of its own.
    UnixSpin,
    /// A process per node, with the live view (`--live`) and a client reading every channel,
    /// and the ROS 2 bridge (`--ros2`) publishing on DDS.
    Live,
}

impl Deployment {
    fn label(self) -> &'static str {
        match self {
            Deployment::Separate => "",
            Deployment::OneCpu => ", 1 CPU",
            Deployment::Composed => ", composed",
            Deployment::ComposedSpin => ", composed, spin",
            Deployment::SeparateSpin => ", spin",
            Deployment::Unix => ", Unix sockets",
            Deployment::UnixSpin => ", Unix sockets, spin",
            Deployment::Live => ", live view + client, ROS 2 bridge",
        }
    }

    fn tag(self) -> &'static str {
        match self {
            Deployment::Separate => "",
            Deployment::OneCpu => "-1cpu",
            Deployment::Composed => "-composed",
            Deployment::ComposedSpin => "-composed-spin",
            Deployment::SeparateSpin => "-spin",
            Deployment::Unix => "-unix",
            Deployment::UnixSpin => "-unix-spin",
            Deployment::Live => "-live",
        }
    }

    /// The config overrides, on a machine of `cpus` CPUs.
    fn sets(self, cpus: i64) -> Vec<String> {
        const ALL: &str = r#"runtime.compose=["estimator","reference","controller"]"#;
        const UNIX: &str = r#"runtime.transport="unix""#;
        let spin = format!("runtime.spin_cpu={}", cpus - 1);
        match self {
            Deployment::Separate | Deployment::Live => vec![],
            // The last CPU: the first takes most device interrupts.
            Deployment::OneCpu => Process::ALL
                .iter()
                .map(|p| format!("runtime.rt.{}.cpu={}", p.config_key(), cpus - 1))
                .collect(),
            Deployment::Composed => vec![ALL.into()],
            Deployment::ComposedSpin => vec![ALL.into(), spin],
            Deployment::SeparateSpin => vec![spin],
            Deployment::Unix => vec![UNIX.into()],
            Deployment::UnixSpin => vec![UNIX.into(), spin],
        }
    }
}

struct RunResult {
    hz: u64,
    deployment: Deployment,
    periods: u64,
    wall_s: f64,
    pose_to_applied: Stats,
    pose_to_command: Stats,
    command_to_applied: Stats,
    sensed_to_applied: Stats,
    misses: u64,
    summary: RunSummary,
    /// Live runs: messages the client decoded, or why it decoded none.
    client: Option<std::result::Result<u64, String>>,
}

fn run_stack(
    cfg: &Path,
    out: &Path,
    (hz, deployment): (u64, Deployment),
    duration_s: f64,
) -> Result<RunResult> {
    let tag = format!("{hz}hz{}", deployment.tag());
    let dir = out.join(format!("e2e-{tag}"));
    let exe = std::env::current_exe().context("cannot find the furrow executable")?;
    let prefix = format!("furrow-bench-{}-e2e{tag}-", std::process::id());
    let mut cmd = Command::new(exe);
    cmd.arg("run").arg(cfg);
    // SAFETY: sysconf has no preconditions.
    let cpus = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1);
    for set in deployment.sets(cpus) {
        cmd.arg("--set").arg(set);
    }
    let client = if deployment == Deployment::Live {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .context("cannot find a free port for the live view")?
            .port();
        cmd.arg("--live").arg(format!("127.0.0.1:{port}"));
        // A DDS domain of this bench alone (the tests take 1–50), below 101 (RTPS ports out
        // of Linux's ephemeral range).
        let domain = 51 + std::process::id() % 50;
        cmd.arg("--ros2")
            .arg("--set")
            .arg(format!("ros2.domain_id={domain}"));
        Some(live_client(out, port, duration_s + 3.0))
    } else {
        None
    };
    let t0 = Instant::now();
    let st = cmd
        .arg("--out")
        .arg(&dir)
        .args(["--clock", "realtime", "--quiet", "--prefix", &prefix])
        .args([
            "--set",
            &format!("sim.control_period_s={}", 1.0 / hz as f64),
        ])
        .args(["--set", &format!("sim.duration_s={duration_s}")])
        // Only latency is used: the error statistics may start at once.
        .args(["--set", "metrics.settle_s=0.0"])
        .stdin(Stdio::null())
        .status()
        .context("cannot start furrow run");
    let st = match st {
        Ok(st) => st,
        Err(e) => {
            if let Some(Ok(c)) = client {
                let _ = live_client_result(c);
            }
            return Err(e);
        }
    };
    let wall_s = t0.elapsed().as_secs_f64();
    // The client's result, or why there is none; a client that is still there is stopped.
    let client = client.map(|c| c.and_then(live_client_result));
    if !st.success() {
        bail!("furrow run at {hz} Hz failed ({st})");
    }
    let summary = RunSummary::read(&dir.join("summary.json")).with_context(|| {
        format!(
            "furrow run wrote no readable {}/summary.json",
            dir.display()
        )
    })?;
    let (mut p2c, mut c2a, mut s2a, misses) = latencies(&dir.join("run.mcap"))?;
    let mut p2a: Vec<u64> = p2c.iter().zip(&c2a).map(|(a, b)| a + b).collect();
    let none = || crate::error::failed!("no period of the {hz} Hz run got its command in time");
    Ok(RunResult {
        hz,
        deployment,
        periods: p2a.len() as u64 + misses,
        wall_s,
        pose_to_applied: Stats::of_ns(&mut p2a).ok_or_else(none)?,
        pose_to_command: Stats::of_ns(&mut p2c).ok_or_else(none)?,
        command_to_applied: Stats::of_ns(&mut c2a).ok_or_else(none)?,
        sensed_to_applied: Stats::of_ns(&mut s2a).ok_or_else(none)?,
        misses,
        summary,
        client,
    })
}

/// The live view's client (`tests/support/live_client.py`), started before the run: it
/// connects once the server is up and reads every channel for `seconds`.
fn live_client(
    out: &Path,
    port: u16,
    seconds: f64,
) -> std::result::Result<std::process::Child, String> {
    let py = std::env::var("FURROW_BENCH_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = out.join("live_client.py");
    std::fs::write(&script, LIVE_CLIENT_PY)
        .map_err(|e| format!("cannot write {}: {e}", script.display()))?;
    Command::new(&py)
        .arg(&script)
        .arg(format!("ws://127.0.0.1:{port}"))
        .arg("read")
        .arg(seconds.to_string())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run {py}: {e}"))
}

/// Messages the client decoded, all channels, or why it decoded none (no Python with the
/// `websockets` package, say: the run's figures stand without it).
fn live_client_result(mut c: std::process::Child) -> std::result::Result<u64, String> {
    // It reads for as long as the run lasts; a client still there after it is stopped.
    let deadline = Instant::now() + std::time::Duration::from_secs(10);
    while matches!(c.try_wait(), Ok(None)) && Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let _ = c.kill();
    let o = c
        .wait_with_output()
        .map_err(|e| format!("cannot wait for the live client: {e}"))?;
    if !o.status.success() {
        return Err(format!(
            "the live client failed ({}); set FURROW_BENCH_PYTHON to an interpreter with the \
             websockets and protobuf packages (tests/support/requirements.txt)",
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ));
    }
    let v: Value = serde_json::from_slice(&o.stdout)
        .map_err(|e| format!("the live client's output is not JSON: {e}"))?;
    Ok(v["channels"].as_object().map_or(0, |c| {
        c.values().filter_map(|e| e["decoded"].as_u64()).sum()
    }))
}

impl RunResult {
    fn name(&self) -> String {
        format!("{} Hz{} ", self.hz, self.deployment.label())
    }
}

/// The runs, in table order.
const RUNS: [(u64, Deployment); 9] = [
    (1000, Deployment::Separate),
    (1000, Deployment::Live),
    (1000, Deployment::Unix),
    (1000, Deployment::SeparateSpin),
    (1000, Deployment::UnixSpin),
    (1000, Deployment::OneCpu),
    (1000, Deployment::Composed),
    (1000, Deployment::ComposedSpin),
    (100, Deployment::Separate),
];

/// `furrow bench e2e`.
pub fn run(samples: Option<u64>, out: &Path) -> Result<Report> {
    let n = samples.unwrap_or(DEFAULT_SAMPLES);
    let duration_s = n as f64 / 1000.0;
    let cfg = out.join("field-circle-7m.toml");
    std::fs::write(&cfg, CONFIG).with_context(|| format!("cannot write {}", cfg.display()))?;
    let mut runs = Vec::new();
    for run in RUNS {
        eprintln!(
            "e2e: furrow run at {} Hz{} for {duration_s} s (real-time clock)",
            run.0,
            run.1.label()
        );
        runs.push(run_stack(&cfg, out, run, duration_s)?);
    }
    let mut lat = Table::percentiles("latency (µs)");
    let mut heads = vec!["CPU".to_string()];
    for r in &runs {
        heads.push(format!("{}% of a core", r.name()));
        heads.push("µs/period".into());
    }
    let mut cpu = Table::new(&heads.iter().map(String::as_str).collect::<Vec<_>>());
    let mut json_runs = Vec::new();
    for r in &runs {
        for (what, s) in [
            ("pose valid → command applied", &r.pose_to_applied),
            ("  pose valid → command published", &r.pose_to_command),
            ("  command published → applied", &r.command_to_applied),
            ("sensors read → command applied", &r.sensed_to_applied),
        ] {
            let mut cells = vec![format!("{}{what}", r.name()), s.count.to_string()];
            cells.extend(s.row().iter().map(|&v| us(v)));
            cells.push(if what.starts_with("pose valid") {
                r.misses.to_string()
            } else {
                String::new()
            });
            lat.row(cells);
        }
        let cpu_wall = r.summary.cpu.as_ref().map_or(r.wall_s, |c| c.cpu_wall_s);
        let per: serde_json::Map<String, Value> = r
            .summary
            .cpu
            .iter()
            .flat_map(|c| &c.cpu_s)
            .map(|(p, &s)| {
                (
                    p.clone(),
                    json!({"cpu_s": s, "percent_of_core": 100.0 * s / cpu_wall,
                           "us_per_period": 1e6 * s / r.periods as f64}),
                )
            })
            .collect();
        json_runs.push(json!({
            "hz": r.hz,
            "deployment": r.deployment,
            "periods": r.periods,
            "wall_s": r.wall_s,
            "pose_to_applied": r.pose_to_applied,
            "pose_to_command": r.pose_to_command,
            "command_to_applied": r.command_to_applied,
            "sensed_to_applied": r.sensed_to_applied,
            "deadline_misses": r.misses,
            "messages_lost": r.summary.latency.map(|l| l.messages_lost),
            "summary_latency_us": r.summary.latency.map(|l| l.latency_us),
            "cpu": per,
            "cpu_wall_s": cpu_wall,
            "live_client_decoded": r.client.as_ref().and_then(|c| c.as_ref().ok()),
            "live_client_failed": r.client.as_ref().and_then(|c| c.as_ref().err()),
        }));
    }
    for p in cpu_names(&runs) {
        let mut cells = vec![p.clone()];
        for j in &json_runs {
            let of = |k: &str| {
                let v = j["cpu"][p.as_str()][k].as_f64();
                v.map_or("–".into(), |v| format!("{v:.1}"))
            };
            cells.push(of("percent_of_core"));
            cells.push(of("us_per_period"));
        }
        cpu.row(cells);
    }
    let of = |d: Deployment| {
        runs.iter()
            .find(|r| r.hz == 1000 && r.deployment == d)
            .expect("every deployment runs at 1 kHz")
    };
    // What shared memory saves on the real pipeline: the same stack over sockets, each p99
    // over iceoryx2's, blocking and polling.
    let over = |unix: Deployment, iox: Deployment| {
        let (u, i) = (of(unix), of(iox));
        json!({
            "sensed_to_applied_p99": u.sensed_to_applied.p99_us / i.sensed_to_applied.p99_us,
            "pose_to_applied_p99": u.pose_to_applied.p99_us / i.pose_to_applied.p99_us,
        })
    };
    // What the live view with a client reading everything costs the control path.
    let live_over_separate = over(Deployment::Live, Deployment::Separate);
    let unix_over_iceoryx2 = json!({
        "blocking": over(Deployment::Unix, Deployment::Separate),
        "spin": over(Deployment::UnixSpin, Deployment::SeparateSpin),
    });
    let ratio = |k: &str| {
        unix_over_iceoryx2[k]["sensed_to_applied_p99"]
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    let targets = vec![
        Target::at_most(
            "e2e pose → command applied p99 at 1 kHz, no real-time scheduling (µs)",
            100.0,
            of(Deployment::Separate).pose_to_applied.p99_us,
            "µs",
        ),
        Target::at_most(
            "e2e sensors read → command applied p99 at 1 kHz, composed (µs)",
            100.0,
            of(Deployment::Composed).sensed_to_applied.p99_us,
            "µs",
        ),
        Target::at_most(
            "e2e sensors read → command applied p99 at 1 kHz, composed, spinning on its own core (µs)",
            50.0,
            of(Deployment::ComposedSpin).sensed_to_applied.p99_us,
            "µs",
        ),
        Target::at_least(
            "e2e sensors read → command applied p99 at 1 kHz, separate processes, spin: Unix sockets over iceoryx2",
            3.0,
            ratio("spin"),
            "×",
        ),
    ];
    let text = format!(
        "furrow run configs/field-circle-7m.toml --clock realtime (normal scheduling), {duration_s} s \
         per run; \"Unix sockets\": the same processes with their channels over Unix sockets \
         instead of iceoryx2; \"1 CPU\": all five processes pinned to one CPU; \"composed\": \
         estimator, reference and controller in one process; \"live view + client, ROS 2 \
         bridge\": `--live` with a WebSocket client reading every channel, and `--ros2`; \"spin\": the process the pose \
         starts in (the estimator, or the composed one) pinned to the last CPU, polling; CPU % \
         over the launcher's wall time ({:.1} s, 3 s of it start-up)\n{}\nsensors read → \
         applied p99, Unix sockets over iceoryx2: {:.2}× blocking, {:.2}× with spin; with the \
         live view, a client reading every channel and the ROS 2 bridge over without: {:.2}× (deadline misses \
         {} against {})\n{}",
        json_runs[0]["cpu_wall_s"].as_f64().unwrap_or(f64::NAN),
        lat.render(),
        ratio("blocking"),
        ratio("spin"),
        live_over_separate["sensed_to_applied_p99"]
            .as_f64()
            .unwrap_or(f64::NAN),
        of(Deployment::Live).misses,
        of(Deployment::Separate).misses,
        cpu.render()
    );
    Ok(Report {
        name: "e2e",
        text,
        results: json!({"duration_s": duration_s, "config": "configs/field-circle-7m.toml",
                        "runs": json_runs, "unix_over_iceoryx2": unix_over_iceoryx2,
                        "live_over_separate": live_over_separate}),
        targets,
    })
}
