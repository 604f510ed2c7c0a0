//! `furrow`: the command-line entry point of the Furrow control stack.

mod bench;
mod emulate_cmd;
mod mcap_log;
mod procs;
mod record;
mod report_cmd;
mod sim;
mod views;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Every process's loop allocates and frees the same small blocks each period (iceoryx2's
/// per-sample state): recycled per thread, they never reach the system heap.
#[global_allocator]
static ALLOC: furrow_runtime::recycling_alloc::Recycling =
    furrow_runtime::recycling_alloc::Recycling;

#[derive(Parser)]
#[command(
    name = "furrow",
    version,
    about = "Path-following control for differential-drive agricultural robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario in one process on the built-in simulator (lockstep, full speed) and write
    /// DIR/run.mcap and DIR/summary.json.
    Sim {
        /// The scenario (TOML), e.g. configs/paper-circle.toml.
        config: PathBuf,
        /// Output directory (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override a config field, e.g. --set controller.k1=20 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Do not print the human summary.
        #[arg(long)]
        quiet: bool,
    },
    /// Run the whole stack as separate processes over iceoryx2 (the launcher).
    Run(procs::launcher::RunArgs),
    /// The hardware process: plant/devices, watchdog (started by `furrow run`).
    #[command(name = "hw-io")]
    HwIo(procs::common::NodeArgs),
    /// The estimator process.
    Estimator(procs::common::NodeArgs),
    /// The reference process.
    Reference(procs::common::NodeArgs),
    /// The controller process.
    Controller(procs::common::NodeArgs),
    /// The logger process.
    Logger(procs::logger::LoggerArgs),
    /// Analyse MCAP logs: tracking metrics, slip and error fits, HTML/Markdown report, Parquet.
    Report(report_cmd::ReportArgs),
    /// Run the simulated robot behind pseudo-terminals that speak NMEA and the motor protocol.
    Emulate(emulate_cmd::EmulateArgs),
    /// Benchmarks: IPC round trips against sockets, loop jitter, the stack end to end, sim and
    /// report throughput; tables on stdout, DIR/<name>.json.
    Bench(bench::BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sim {
            config,
            out,
            set,
            quiet,
        } => sim::run_command(&config, &out, &set, quiet),
        Command::Run(a) => procs::launcher::run(a),
        Command::HwIo(a) => procs::hw_io::run(a),
        Command::Estimator(a) => procs::estimator::run(a),
        Command::Reference(a) => procs::reference::run(a),
        Command::Controller(a) => procs::controller::run(a),
        Command::Logger(a) => procs::logger::run(a),
        Command::Report(a) => report_cmd::run(a),
        Command::Emulate(a) => emulate_cmd::run(a),
        Command::Bench(a) => bench::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
