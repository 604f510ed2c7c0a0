//! `furrow bench <ipc|loop|e2e|sim|analysis|tune|restart|all> [--out DIR] [--samples N]`, and the hidden
//! workers the benchmarks start.

use std::path::PathBuf;

use furrow_bench::{ipc, periodic, sim, Bench, Options};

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
    /// Evaluations per second of `furrow tune` on a 100 s, 100 Hz scenario, on one thread and
    /// on every core, next to the bare simulation. N = candidates [default: 64].
    Tune(Opts),
    /// A control process killed with SIGKILL (the controller, restarted on failure): from the
    /// kill to its replacement's first command. N = kills [default: 20].
    Restart(Opts),
    /// Every benchmark above, in that order (N, if given, applies to each).
    All(Opts),
    #[command(hide = true)]
    Peer(PeerArgs),
    #[command(hide = true)]
    LoopWorker(LoopWorkerArgs),
    #[command(hide = true)]
    SimWorker(SimWorkerArgs),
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

/// `furrow bench peer TRANSPORT --endpoint E [--local L]`.
#[derive(clap::Args)]
struct PeerArgs {
    transport: String,
    #[arg(long)]
    endpoint: String,
    #[arg(long)]
    local: Option<String>,
}

/// `furrow bench loop-worker --hz H --periods N [--rt] [--slack-ns NS]`.
#[derive(clap::Args)]
struct LoopWorkerArgs {
    #[arg(long)]
    hz: u64,
    #[arg(long)]
    periods: u64,
    #[arg(long)]
    rt: bool,
    #[arg(long)]
    slack_ns: Option<u64>,
}

/// `furrow bench sim-worker CONFIG --steps N [--log DIR]`.
#[derive(clap::Args)]
struct SimWorkerArgs {
    config: PathBuf,
    #[arg(long)]
    steps: u64,
    #[arg(long)]
    log: Option<PathBuf>,
}

/// Runs `furrow bench …`.
pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    let benches = |b: &[Bench], o: Opts| {
        furrow_bench::run(
            b,
            &Options {
                out: o.out,
                samples: o.samples,
            },
        )
    };
    match a.which {
        Which::Ipc(o) => benches(&[Bench::Ipc], o)?,
        Which::Loop(o) => benches(&[Bench::Loop], o)?,
        Which::E2e(o) => benches(&[Bench::E2e], o)?,
        Which::Sim(o) => benches(&[Bench::Sim], o)?,
        Which::Analysis(o) => benches(&[Bench::Analysis], o)?,
        Which::Tune(o) => benches(&[Bench::Tune], o)?,
        Which::Restart(o) => benches(&[Bench::Restart], o)?,
        Which::All(o) => benches(&Bench::ALL, o)?,
        Which::Peer(p) => {
            let transport = ipc::Transport::from_key(&p.transport)
                .ok_or_else(|| anyhow::anyhow!("unknown transport {:?}", p.transport))?;
            ipc::peer(ipc::PeerOptions {
                transport,
                endpoint: p.endpoint,
                local: p.local,
            })?
        }
        Which::LoopWorker(w) => periodic::worker(periodic::WorkerOptions {
            hz: w.hz,
            periods: w.periods,
            rt: w.rt,
            slack_ns: w.slack_ns,
        })?,
        Which::SimWorker(w) => sim::worker(sim::WorkerOptions {
            config: w.config,
            steps: w.steps,
            log: w.log,
        })?,
    }
    Ok(())
}
