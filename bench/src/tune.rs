//! `furrow bench tune`: evaluations per second of `furrow tune` on a 100 s, 100 Hz scenario
//! (`field-circle-7m.toml` with smc), on one thread and on every core, next to the bare
//! simulation of the same scenario.
//!
//! Each evaluation is what the search does for one candidate on one seed: the config parsed
//! with the candidate's gains, the scenario built around the base's path, the lockstep
//! simulation without a log, the summary scored. The candidates are `N` points spread over
//! `k1 ∈ [0.1, 5]`, `k2 ∈ [0.5, 8]` (a fixed low-discrepancy sequence, so every run times the
//! same work). Ratios: every core against the ideal (one thread's rate × the cores), and one
//! thread against the bare `simulate` of a prebuilt scenario (the evaluation's overhead).

use crate::error::{Context, Result};
use furrow_analysis::tune::evaluate::{Constraints, Evaluator};
use furrow_analysis::tune::objective::Objective;
use furrow_analysis::tune::param::Param;
use furrow_analysis::tune::scenario::Base;
use furrow_log::LogWriter;
use furrow_runtime::sim::{simulate, InProcess};
use rayon::prelude::*;
use serde_json::json;
use std::path::Path;
use std::time::Instant;

use super::table::{rate, Table};
use super::{Report, Target};

/// Default candidates per measurement.
pub const DEFAULT_SAMPLES: u64 = 64;

/// `furrow bench tune`.
pub fn run(samples: Option<u64>, out: &Path) -> Result<Report> {
    let n = samples.unwrap_or(DEFAULT_SAMPLES).max(2) as usize;
    let cfg = out.join("field-circle-7m.toml");
    std::fs::write(&cfg, super::sim::CONFIG)
        .with_context(|| format!("cannot write {}", cfg.display()))?;
    let set = "controller.kind=\"smc\"".to_string();
    let base = Base::load_with(&cfg, std::slice::from_ref(&set))?.0;
    let params = [
        Param::parse("controller.k1=0.1..5")?,
        Param::parse("controller.k2=0.5..8")?,
    ];
    let objective = Objective::parse("cross_track_p95")?;
    let bases = [base];
    let ev = Evaluator {
        bases: &bases,
        params: &params,
        objective: &objective,
        constraints: Constraints {
            max_saturated_fraction: 1.0,
            lost_m: 1e9,
        },
        sim: &InProcess,
    };
    // Halton (2, 3) points: the same spread of candidates every run.
    let halton = |i: usize, b: usize| {
        let (mut f, mut r, mut i) = (1.0, 0.0, i + 1);
        while i > 0 {
            f /= b as f64;
            r += f * (i % b) as f64;
            i /= b;
        }
        r
    };
    let cands: Vec<Vec<f64>> = (0..n)
        .map(|i| vec![params[0].value(halton(i, 2)), params[1].value(halton(i, 3))])
        .collect();
    let one = |c: &Vec<f64>| ev.evaluate(c, &[0], false).map(|_| ());
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let pool = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| crate::error::Error::Failed(format!("cannot start the thread pool: {e}")))
    };
    super::progress("tune: bare simulation");
    let scenario = furrow_control::Scenario::load(&cfg, &[set])?;
    let t0 = Instant::now();
    for _ in 0..n {
        simulate(&scenario, None::<LogWriter<std::fs::File>>)?;
    }
    let bare = n as f64 / t0.elapsed().as_secs_f64();
    let mut rates = Vec::new();
    for threads in [1, cores] {
        super::progress(&format!("tune: {n} evaluations on {threads} thread(s)"));
        let p = pool(threads)?;
        let t0 = Instant::now();
        p.install(|| {
            cands
                .par_iter()
                .map(one)
                .collect::<std::result::Result<Vec<()>, String>>()
        })
        .map_err(crate::error::Error::Failed)?;
        rates.push((threads, n as f64 / t0.elapsed().as_secs_f64()));
    }
    super::progress_done();
    let (e1, en) = (rates[0].1, rates[rates.len() - 1].1);
    let steps = scenario.config.steps() as f64;
    let mut table = Table::new(&[
        "furrow tune",
        "threads",
        "evaluations/s",
        "steps/s",
        "ratio",
    ]);
    table.row(vec![
        "bare simulate (prebuilt scenario)".into(),
        "1".into(),
        format!("{bare:.1}"),
        rate(bare * steps),
        "1.00 (floor)".into(),
    ]);
    table.row(vec![
        "evaluation".into(),
        "1".into(),
        format!("{e1:.1}"),
        rate(e1 * steps),
        format!("{:.2} of bare", e1 / bare),
    ]);
    table.row(vec![
        "evaluation".into(),
        cores.to_string(),
        format!("{en:.1}"),
        rate(en * steps),
        format!("{:.2} of {cores} × one thread", en / (cores as f64 * e1)),
    ]);
    let text = format!(
        "configs/field-circle-7m.toml with smc (100 s at 100 Hz, {} steps per evaluation), {n} \
         candidates over k1 and k2\n{}",
        steps,
        table.render()
    );
    Ok(Report {
        name: "tune",
        text,
        results: json!({
            "config": "configs/field-circle-7m.toml", "controller": "smc", "candidates": n,
            "steps_per_evaluation": steps, "bare_simulations_per_s": bare,
            "evaluations_per_s_one_thread": e1, "evaluations_per_s_all_cores": en,
            "cores": cores, "parallel_efficiency": en / (cores as f64 * e1),
            "evaluation_over_bare": e1 / bare,
        }),
        targets: vec![Target::at_least(
            "furrow tune evaluations of a 100 s, 100 Hz scenario per second, every core",
            100.0,
            en,
            "evaluations/s",
        )],
    })
}
