//! `furrow tune CONFIG|LOG --param K=LO..HI... [--set K=V]... [--objective E] [--scenarios A,B] [--seeds N]
//! [--held-out N] [--budget N] [--seed S] [--max-saturation F] [--lost M] [--out DIR]`.

use std::path::PathBuf;

use furrow_analysis::tune::evaluate::Constraints;
use furrow_analysis::tune::output::verdict_line;
use furrow_analysis::tune::{tune, TuneOptions};

/// Arguments of `furrow tune`.
#[derive(clap::Args)]
pub struct TuneArgs {
    /// The scenario to tune (TOML), or a log: then on the plant identified from it.
    target: PathBuf,
    /// A parameter and its range, e.g. controller.k1=0.1..10 (repeatable; log scale where the
    /// range spans a decade).
    #[arg(long = "param", value_name = "KEY=LO..HI", required = true)]
    params: Vec<String>,
    /// A metric or a weighted sum, e.g. cross_track_p95 + 0.1*saturated_fraction.
    #[arg(long, default_value = "cross_track_p95")]
    objective: String,
    /// Override a field of every scenario before tuning, e.g. --set controller.kind=smc
    /// (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// More scenarios every candidate also runs on, comma-separated.
    #[arg(long, value_delimiter = ',')]
    scenarios: Vec<PathBuf>,
    /// Tuning seeds per scenario (the scenario's sim.seed, +1, …).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Held-out seeds per scenario, after the tuning seeds.
    #[arg(long, default_value_t = 4)]
    held_out: u64,
    /// Evaluations at most (one evaluation: a candidate on every scenario and tuning seed).
    #[arg(long, default_value_t = 200)]
    budget: usize,
    /// Seed of the search.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Largest fraction of the time a candidate's commands may saturate.
    #[arg(long, default_value_t = 0.5)]
    max_saturation: f64,
    /// Cross-track error (m) beyond which a candidate has lost the path.
    #[arg(long, default_value_t = 1.0)]
    lost: f64,
    /// Output directory.
    #[arg(long, default_value = "tune")]
    out: PathBuf,
    /// No progress bar and no summary.
    #[arg(long)]
    quiet: bool,
}

/// Runs `furrow tune`.
pub fn run(a: TuneArgs) -> anyhow::Result<()> {
    let t = tune(
        &TuneOptions {
            target: a.target,
            scenarios: a.scenarios,
            set: a.set,
            params: a.params,
            objective: a.objective,
            seeds: a.seeds,
            held_out: a.held_out,
            budget: a.budget,
            search_seed: a.seed,
            constraints: Constraints {
                max_saturated_fraction: a.max_saturation,
                lost_m: a.lost,
            },
            out: a.out.clone(),
            quiet: a.quiet,
        },
        &furrow_runtime::sim::InProcess,
    )?;
    if !a.quiet {
        println!("{}", verdict_line(&t.verdict));
        if let Some(b) = &t.best {
            for (p, v) in t.params.iter().zip(&b.values) {
                println!("  {} = {v:.6}", p.key);
            }
        }
        println!(
            "wrote {}/best.toml, tune.json, history.json, convergence.svg, report.md",
            a.out.display()
        );
    }
    Ok(())
}
