//! `furrow bench`: latency, jitter and throughput of Furrow next to the alternatives, measured
//! in one run on one machine (issue 6).
//!
//! Every benchmark prints a table and writes `DIR/<name>.json`: every percentile, the machine
//! it ran on, and the targets with whether they were met. Hidden subcommands are the
//! child processes the benchmarks start (`peer`, `loop-worker`, `sim-worker`).

mod analysis;
mod e2e;
mod ipc;
mod machine;
mod periodic;
mod sim;
mod stats;
mod table;

use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

pub use machine::Machine;

/// Arguments of `furrow bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    which: Which,
}

#[derive(clap::Subcommand)]
enum Which {
    /// Round trip of the pose message between two processes: iceoryx2 (busy-poll and the
    /// controller's event wake-up), Unix sockets, UDP, TCP. N = round trips per contender
    /// [default: 100000].
    Ipc(Opts),
    /// Wake-up lateness of a periodic loop at 100 Hz and 1 kHz, with and without SCHED_FIFO +
    /// mlockall. N = periods at 1 kHz [default: 15000, 15 s]; 100 Hz runs as long.
    Loop(Opts),
    /// The real stack (`furrow run`, real-time clock, simulated hw-io) at 1 kHz and 100 Hz:
    /// pose → applied command latency, deadline misses, CPU per process. N = periods at
    /// 1 kHz [default: 20000, 20 s]; 100 Hz runs as long.
    E2e(Opts),
    /// Control steps per second of `furrow sim` with and without logging, over 1 min, 10 min
    /// and 1 h of robot time, with peak memory. N = steps of the longest [default: 360000].
    Sim(Opts),
    /// Messages per second through `furrow report` on logs of 1 min, 10 min and 1 h at
    /// 100 Hz, with peak memory. N = steps of the longest [default: 360000].
    Analysis(Opts),
    /// Every benchmark above, in that order (N, if given, applies to each).
    All(Opts),
    #[command(hide = true)]
    Peer(ipc::PeerArgs),
    #[command(hide = true)]
    LoopWorker(periodic::WorkerArgs),
    #[command(hide = true)]
    SimWorker(sim::WorkerArgs),
}

#[derive(clap::Args, Clone)]
struct Opts {
    /// Output directory for the JSON results (created if missing).
    #[arg(long, default_value = "bench")]
    out: PathBuf,
    /// Size of the benchmark (see each benchmark's N), 1 to 10 million.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    samples: Option<u64>,
}

/// One issue target, and what was measured against it.
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    pub what: String,
    pub target: String,
    pub measured: f64,
    pub unit: String,
    pub met: bool,
}

impl Target {
    fn new(what: &str, target: String, measured: f64, met: bool, unit: &str) -> Target {
        Target {
            what: what.into(),
            target,
            measured,
            unit: unit.into(),
            met,
        }
    }
    fn at_least(what: &str, min: f64, measured: f64, unit: &str) -> Target {
        Target::new(what, format!(">= {min}"), measured, measured >= min, unit)
    }
    fn at_most(what: &str, max: f64, measured: f64, unit: &str) -> Target {
        Target::new(what, format!("< {max}"), measured, measured < max, unit)
    }
}

/// What a benchmark produced: the table, the JSON body and the targets.
pub struct Report {
    name: &'static str,
    text: String,
    results: serde_json::Value,
    targets: Vec<Target>,
}

/// A progress line, redrawn in place on a terminal and left out of redirected output.
fn progress(msg: &str) {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        eprint!("\r\x1b[K{msg}");
    }
}

/// Ends a series of [`progress`] lines.
fn progress_done() {
    progress("");
}

/// Creates `dir` and proves it writable before any benchmark runs (minutes may go by).
fn prepare_out(dir: &Path) -> Result<()> {
    let hint = "choose a writable directory with --out DIR";
    std::fs::create_dir_all(dir).with_context(|| {
        format!(
            "cannot create the output directory {}; {hint}",
            dir.display()
        )
    })?;
    let probe = dir.join(".furrow-bench-probe");
    std::fs::write(&probe, b"").with_context(|| {
        format!(
            "cannot write into the output directory {}; {hint}",
            dir.display()
        )
    })?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

fn write(dir: &Path, machine: &Machine, other: &machine::OtherLoad, r: &Report) -> Result<()> {
    let json = serde_json::json!({
        "bench": r.name,
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "unix_time_s": std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
        "machine": machine,
        "other_load": other,
        "results": r.results,
        "targets": r.targets,
    });
    let path = dir.join(format!("{}.json", r.name));
    std::fs::write(&path, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("== {} ==\n{}", r.name, r.text);
    for t in &r.targets {
        println!(
            "target: {}: {} {}, measured {:.3} {} — {}",
            t.what,
            t.target,
            t.unit,
            t.measured,
            t.unit,
            if t.met { "met" } else { "MISSED" }
        );
    }
    println!("wrote {}\n", path.display());
    Ok(())
}

type Bench = fn(Option<u64>, &Path) -> Result<Report>;

const BENCHES: [(&str, Bench); 5] = [
    ("ipc", |n, _| ipc::run(n)),
    ("loop", |n, _| periodic::run(n)),
    ("e2e", e2e::run),
    ("sim", sim::run),
    ("analysis", analysis::run),
];

fn run_benches(names: &[&str], o: &Opts) -> Result<()> {
    prepare_out(&o.out)?;
    let machine = Machine::detect();
    println!("machine: {}\n", machine.line());
    for name in names {
        let Some((_, f)) = BENCHES.iter().find(|(n, _)| n == name) else {
            bail!("unknown benchmark {name}");
        };
        let mark = machine::CpuMark::now();
        let r = f(o.samples, &o.out).with_context(|| format!("bench {name}"))?;
        let other = mark.other_load();
        write(&o.out, &machine, &other, &r)?;
        eprintln!(
            "{name}: {:.1} s; other processes used {:.1} CPU-s meanwhile, steal {:.1} s",
            other.wall_s, other.other_processes_cpu_s, other.steal_s
        );
    }
    Ok(())
}

/// Runs `furrow bench ...`.
pub fn run(a: BenchArgs) -> Result<()> {
    match a.which {
        Which::Ipc(o) => run_benches(&["ipc"], &o),
        Which::Loop(o) => run_benches(&["loop"], &o),
        Which::E2e(o) => run_benches(&["e2e"], &o),
        Which::Sim(o) => run_benches(&["sim"], &o),
        Which::Analysis(o) => run_benches(&["analysis"], &o),
        Which::All(o) => run_benches(&["ipc", "loop", "e2e", "sim", "analysis"], &o),
        Which::Peer(p) => ipc::peer(p),
        Which::LoopWorker(w) => periodic::worker(w),
        Which::SimWorker(w) => sim::worker(w),
    }
}
