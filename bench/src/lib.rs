//! `furrow bench`: latency, jitter and throughput of Furrow next to the alternatives, measured
//! in one run on one machine.
//!
//! Every benchmark prints a table and writes `DIR/<name>.json`: every percentile, the machine
//! it ran on, and its targets with whether they were met. The workers (`peer`, `loop-worker`,
//! `sim-worker`) are the child processes the benchmarks start: this same executable with the
//! hidden `furrow bench` subcommands of those names.
//!
//! Percentiles are those of `furrow_log::stats` (linear interpolation), as in every summary
//! and report. What it may not depend on: nothing on the robot's side depends on it.

mod analysis;
mod e2e;
pub mod error;
mod floor;
pub mod ipc;
mod machine;
pub mod periodic;
mod restart;
pub mod sim;
mod stats;
mod table;
mod tune;

use serde::Serialize;
use std::path::{Path, PathBuf};

pub use error::{Error, Result};
pub use machine::Machine;

use error::Context;

/// A benchmark of `furrow bench`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bench {
    /// Round trip of the pose message between two processes: iceoryx2 against sockets.
    Ipc,
    /// Wake-up lateness of a periodic loop.
    Loop,
    /// The real stack end to end.
    E2e,
    /// `furrow sim` throughput.
    Sim,
    /// `furrow report` throughput.
    Analysis,
    /// `furrow tune` evaluations per second.
    Tune,
    /// A killed control process's replacement.
    Restart,
}

impl Bench {
    /// Every benchmark, in the order `furrow bench all` runs them.
    pub const ALL: [Bench; 7] = [
        Bench::Ipc,
        Bench::Loop,
        Bench::E2e,
        Bench::Sim,
        Bench::Analysis,
        Bench::Tune,
        Bench::Restart,
    ];

    /// Its name (the subcommand and the JSON file's stem).
    pub fn name(self) -> &'static str {
        match self {
            Bench::Ipc => "ipc",
            Bench::Loop => "loop",
            Bench::E2e => "e2e",
            Bench::Sim => "sim",
            Bench::Analysis => "analysis",
            Bench::Tune => "tune",
            Bench::Restart => "restart",
        }
    }
}

/// Options of every benchmark.
#[derive(Debug, Clone)]
pub struct Options {
    /// Output directory for the JSON results (created if missing).
    pub out: PathBuf,
    /// Size of the benchmark (see each benchmark's N).
    pub samples: Option<u64>,
}

/// One target, and what was measured against it.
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

/// Runs `benches` in order, each writing `opts.out/<name>.json`.
pub fn run(benches: &[Bench], opts: &Options) -> Result<()> {
    prepare_out(&opts.out)?;
    let machine = Machine::detect();
    println!("machine: {}\n", machine.line());
    for &b in benches {
        let mark = machine::CpuMark::now();
        let n = opts.samples;
        let r = match b {
            Bench::Ipc => ipc::run(n),
            Bench::Loop => periodic::run(n),
            Bench::E2e => e2e::run(n, &opts.out),
            Bench::Sim => sim::run(n, &opts.out),
            Bench::Analysis => analysis::run(n, &opts.out),
            Bench::Tune => tune::run(n, &opts.out),
            Bench::Restart => restart::run(n, &opts.out),
        }
        .with_context(|| format!("bench {}", b.name()))?;
        let other = mark.other_load();
        write(&opts.out, &machine, &other, &r)?;
        eprintln!(
            "{}: {:.1} s; other processes used {:.1} CPU-s meanwhile, steal {:.1} s",
            b.name(),
            other.wall_s,
            other.other_processes_cpu_s,
            other.steal_s
        );
    }
    Ok(())
}
