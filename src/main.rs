//! `furrow`: the command line of the Furrow control stack. Argument definitions and dispatch
//! only; everything a command does lives in the crates (see `src/cli/`).

mod cli;

use clap::{Parser, Subcommand};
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
    Sim(cli::sim::SimArgs),
    /// Run the whole stack as separate processes over iceoryx2 (the launcher).
    Run(cli::run::RunArgs),
    /// The hardware process: plant/devices, watchdog (started by `furrow run`).
    #[command(name = "hw-io")]
    HwIo(cli::process::NodeArgs),
    /// The estimator process.
    Estimator(cli::process::NodeArgs),
    /// The reference process.
    Reference(cli::process::NodeArgs),
    /// The controller process.
    Controller(cli::process::NodeArgs),
    /// The control nodes of `[runtime] compose` in one process.
    Composed(cli::process::NodeArgs),
    /// The logger process.
    Logger(cli::process::LoggerArgs),
    /// The live view: a Foxglove WebSocket server fed from the bus (started by `furrow run --live`).
    Viz(cli::process::VizArgs),
    /// The ROS 2 bridge: the bus on DDS, and /cmd_vel for teleop (also `furrow run --ros2`).
    #[command(name = "ros2-bridge")]
    Ros2Bridge(cli::process::NodeArgs),
    /// Analyse MCAP logs: tracking metrics, slip and error fits, HTML/Markdown report, Parquet.
    Report(cli::report::ReportArgs),
    /// Convert a log for other tools: `--ros2` writes a rosbag2 bag of standard ROS 2 messages.
    Export(cli::export::ExportArgs),
    /// Identify the plant a log was driven on (slip, track, motor lag, GNSS noise and latency)
    /// and write it as DIR/plant.toml and DIR/identification.json.
    Identify(cli::identify::IdentifyArgs),
    /// Re-run a logged scenario on the simulator (its own or the identified plant, any
    /// override) and compare it with the log.
    Replay(cli::replay::ReplayArgs),
    /// Tune gains with CMA-ES over scenarios and seeds, checked on held-out seeds.
    Tune(cli::tune::TuneArgs),
    /// Plan a field job ([field]: passes and headland turns) and write DIR/route.geojson,
    /// DIR/route.svg and DIR/route.mcap (a Foxglove scene).
    Plan(cli::plan::PlanArgs),
    /// Run the simulated robot behind pseudo-terminals that speak NMEA and the motor protocol.
    Emulate(cli::emulate::EmulateArgs),
    /// Benchmarks: IPC round trips against sockets, loop jitter, the stack end to end, sim and
    /// report throughput; tables on stdout, `DIR/<name>.json`.
    Bench(cli::bench::BenchArgs),
}

fn main() -> ExitCode {
    use furrow_control::msg::Process;
    let result = match Cli::parse().command {
        Command::Sim(a) => cli::sim::run(a),
        Command::Run(a) => cli::run::run(a),
        Command::HwIo(a) => cli::process::hw_io(a),
        Command::Estimator(a) => cli::process::alone(Process::Estimator, a),
        Command::Reference(a) => cli::process::alone(Process::Reference, a),
        Command::Controller(a) => cli::process::alone(Process::Controller, a),
        Command::Composed(a) => cli::process::composed(a),
        Command::Logger(a) => cli::process::logger(a),
        Command::Viz(a) => cli::process::viz(a),
        Command::Ros2Bridge(a) => cli::process::ros2_bridge(a),
        Command::Report(a) => cli::report::run(a),
        Command::Export(a) => cli::export::run(a),
        Command::Emulate(a) => cli::emulate::run(a),
        Command::Plan(a) => cli::plan::run(a),
        Command::Identify(a) => cli::identify::run(a),
        Command::Replay(a) => cli::replay::run(a),
        Command::Tune(a) => cli::tune::run(a),
        Command::Bench(a) => cli::bench::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;
    use furrow_control::msg::Process;

    /// The launcher starts each process as `furrow <Process::name()>`: every one must be a
    /// subcommand of that name.
    #[test]
    fn every_process_is_a_subcommand_of_its_name() {
        let cli = super::Cli::command();
        for p in Process::ALL {
            assert!(
                cli.find_subcommand(p.name()).is_some(),
                "no `furrow {}` subcommand",
                p.name()
            );
        }
    }
}
