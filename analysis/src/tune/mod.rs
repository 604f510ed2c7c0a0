//! `furrow tune`: derivative-free search for the gains that minimise an objective over
//! scenarios and seeds, checked on seeds it was not tuned on.
//!
//! The optimiser is CMA-ES (the `cmaes` crate): it needs no gradient (a run's p95 has none),
//! is invariant to the parameters' scales, copes with the noise a seed adds, and is what the
//! path-following literature tunes gains with. Its population is evaluated in parallel across
//! the machine's cores (rayon), and its sampling is seeded, so the same options give the same
//! result, bit for bit.
//!
//! The search works in the unit cube: each `--param key=lo..hi` maps `[0, 1]` onto its range,
//! on a log scale when the range spans a decade or more ([`param`]); the unbounded CMA-ES
//! samples are folded into the cube by reflection. It starts at the scenario's current values
//! (the config's, or the law's defaults) with a step of 0.3, a third of every range.
//!
//! An *evaluation* is one candidate run on every scenario and every tuning seed; its score is
//! the mean objective ([`objective`]). A candidate that loses the path or saturates more than
//! allowed on any run is infeasible, ranked above every feasible one ([`evaluate`]). The search
//! stops when the next generation would exceed the budget, or when CMA-ES has converged.
//!
//! The best feasible candidate and the starting values are then run on held-out seeds (those
//! after the tuning seeds); the verdict ([`Verdict`]) compares them there.

pub mod evaluate;
pub mod objective;
pub mod output;
pub mod param;
pub mod scenario;

use crate::error::Error;
use crate::identify::Identification;
use evaluate::{search_value, Constraints, Evaluation, Evaluator};
use furrow_log::simulator::Simulator;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use objective::Objective;
use param::{reflect, Param};
use scenario::Base;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Mutex;

/// Initial CMA-ES step in the unit cube.
pub const SIGMA0: f64 = 0.3;

/// Most tuning or held-out seeds per scenario.
pub const MAX_SEEDS: u64 = 1000;

/// Relative gain on the held-out seeds that counts as an improvement.
pub const IMPROVED: f64 = 0.15;
/// Relative gap to the best found within which the starting values are "already there".
pub const ALREADY_WITHIN: f64 = 0.05;

/// What `furrow tune` was asked for.
#[derive(Debug, Clone)]
pub struct TuneOptions {
    /// The scenario whose values are tuned: a config or a log.
    pub target: PathBuf,
    /// More scenarios every candidate is also run on.
    pub scenarios: Vec<PathBuf>,
    /// Overrides (`key=value`) of every scenario, before the tuned values.
    pub set: Vec<String>,
    pub params: Vec<String>,
    pub objective: String,
    /// Tuning seeds per scenario.
    pub seeds: u64,
    /// Held-out seeds per scenario.
    pub held_out: u64,
    /// Evaluations (candidates) at most.
    pub budget: usize,
    /// Seed of the search's sampling.
    pub search_seed: u64,
    pub constraints: Constraints,
    pub out: PathBuf,
    pub quiet: bool,
}

/// One generation of the search (`history.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Generation {
    pub generation: usize,
    /// Evaluations so far, this generation's included.
    pub evaluations: usize,
    /// Best and median search value of the generation's candidates.
    pub best: f64,
    pub median: f64,
    /// Best feasible objective so far (`null` while none is feasible).
    pub best_so_far: Option<f64>,
    pub sigma: f64,
    /// The generation's candidates, best first.
    pub candidates: Vec<Evaluation>,
}

/// How the tuned values compare with the starting ones on the held-out seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Verdict {
    /// The held-out objective improved by at least [`IMPROVED`].
    Improved { held_out_gain: f64 },
    /// The starting values are within [`ALREADY_WITHIN`] of the best found on the tuning
    /// seeds: nothing to gain.
    AlreadyWithin { gap: f64, held_out_gain: f64 },
    /// Neither: the best found is better on the tuning seeds but not by enough on held-out
    /// ones.
    NotImproved { gap: f64, held_out_gain: f64 },
    /// No candidate the search found beats the starting values, which are feasible.
    StartIsBest,
    /// No candidate met the constraints.
    NoFeasible,
}

/// The result of a tuning (`tune.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Tuning {
    pub target: String,
    pub scenarios: Vec<String>,
    pub params: Vec<Param>,
    pub objective: Objective,
    pub constraints: Constraints,
    pub search_seed: u64,
    pub budget: usize,
    pub population: usize,
    pub evaluations: usize,
    /// Why the search stopped.
    pub stopped: String,
    pub tuning_seeds: Vec<u64>,
    pub held_out_seeds: Vec<u64>,
    /// Starting values on the tuning and the held-out seeds.
    pub start: Evaluation,
    pub start_held_out: Evaluation,
    /// Starting values outside their `--param` range (the search starts at the range's end).
    pub start_outside: Vec<String>,
    /// Best feasible candidate on the tuning and the held-out seeds.
    pub best: Option<Evaluation>,
    pub best_held_out: Option<Evaluation>,
    pub verdict: Verdict,
    #[serde(skip)]
    pub history: Vec<Generation>,
    #[serde(skip)]
    pub identification: Option<Identification>,
}

/// Checks everything, then searches. Every error that can be found before the first
/// simulation (a file, a parameter, a range, the objective, the budget) is.
pub fn tune(opts: &TuneOptions, sim: &dyn Simulator) -> Result<Tuning, Error> {
    if opts.budget == 0 {
        return Err(Error::Usage(
            "--budget 0: the search needs at least one generation of evaluations".into(),
        ));
    }
    for (flag, n) in [("--seeds", opts.seeds), ("--held-out", opts.held_out)] {
        if !(1..=MAX_SEEDS).contains(&n) {
            return Err(Error::Usage(format!(
                "{flag} {n}: give 1 to {MAX_SEEDS} seeds (each is one more run per candidate)"
            )));
        }
    }
    if opts.params.is_empty() {
        return Err(Error::Usage(
            "no --param: name at least one parameter to tune, e.g. --param controller.k1=0.1..10"
                .into(),
        ));
    }
    let c = opts.constraints;
    if !(c.max_saturated_fraction >= 0.0 && c.max_saturated_fraction <= 1.0) {
        return Err(Error::Usage(format!(
            "--max-saturation must be a fraction in [0, 1], got {}",
            c.max_saturated_fraction
        )));
    }
    if !(c.lost_m > 0.0 && c.lost_m.is_finite()) {
        return Err(Error::Usage(format!(
            "--lost must be a distance > 0 m, got {}",
            c.lost_m
        )));
    }
    let objective = Objective::parse(&opts.objective)?;
    let params: Vec<Param> = opts
        .params
        .iter()
        .map(|p| Param::parse(p))
        .collect::<Result<_, _>>()?;
    for (i, p) in params.iter().enumerate() {
        if params[..i].iter().any(|q| q.key == p.key) {
            return Err(Error::Usage(format!("--param {}: given twice", p.key)));
        }
    }
    let (target, identification) = Base::load_with(&opts.target, &opts.set)?;
    let mut bases = vec![target];
    for s in &opts.scenarios {
        bases.push(Base::load_with(s, &opts.set)?.0);
    }
    check_params(&bases, &params)?;
    // The start is the scenario as it is; only the search's first mean is clamped into the
    // ranges (`check_params` made sure every scenario has a value).
    let start_values: Vec<f64> = params
        .iter()
        .map(|p| bases[0].current(&p.key).unwrap_or(p.value(0.5)))
        .collect();
    let start_outside: Vec<String> = params
        .iter()
        .zip(&start_values)
        .filter(|(p, v)| !(p.lo..=p.hi).contains(*v))
        .map(|(p, v)| format!("{} = {v} lies outside {}..{}", p.key, p.lo, p.hi))
        .collect();
    let dim = params.len();
    let population = 4 + (3.0 * (dim as f64).ln()).floor() as usize;
    if opts.budget < population {
        return Err(Error::Usage(format!(
            "--budget {}: smaller than one generation of CMA-ES for {dim} parameter(s) ({population} \
             evaluations)",
            opts.budget
        )));
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| {
        Error::Output(format!(
            "cannot create the output directory {}: {e}",
            opts.out.display()
        ))
    })?;
    let tuning_seeds: Vec<u64> = (0..opts.seeds).collect();
    let held_out_seeds: Vec<u64> = (opts.seeds..opts.seeds + opts.held_out).collect();
    let ev = Evaluator {
        bases: &bases,
        params: &params,
        objective: &objective,
        constraints: c,
        sim,
    };
    let bar = if opts.quiet {
        ProgressBar::hidden()
    } else {
        let b =
            ProgressBar::with_draw_target(Some(opts.budget as u64), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("tune [{bar:30}] {pos}/{len} evaluations ({eta}) {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b
    };
    let failure: Mutex<Option<String>> = Mutex::new(None);
    let done: Mutex<Vec<Evaluation>> = Mutex::new(Vec::new());
    let value_of = |y: &[f64]| -> Vec<f64> {
        params
            .iter()
            .zip(y)
            .map(|(p, &u)| p.value(reflect(u)))
            .collect()
    };
    let f = |y: &cmaes::DVector<f64>| -> f64 {
        let values = value_of(y.as_slice());
        let r = ev.evaluate(&values, &tuning_seeds, false);
        bar.inc(1);
        match r {
            Ok(e) => {
                let v = search_value(&e);
                lock(&done).push(e);
                v
            }
            Err(msg) => {
                lock(&failure).get_or_insert(msg);
                f64::MAX
            }
        }
    };
    let start_unit: Vec<f64> = params
        .iter()
        .zip(&start_values)
        .map(|(p, &v)| p.unit(v))
        .collect();
    let mut cma = cmaes::CMAESOptions::new(start_unit, SIGMA0)
        .population_size(population)
        .seed(opts.search_seed)
        .max_function_evals(usize::MAX)
        .max_generations(usize::MAX)
        .build(&f)
        .map_err(|e| {
            Error::Usage(format!(
                "CMA-ES refused its options ({e:?}): {dim} parameters, population {population}, \
                 step {SIGMA0}"
            ))
        })?;
    let mut history: Vec<Generation> = Vec::new();
    let mut best: Option<Evaluation> = None;
    let mut evaluations = 0usize;
    let stopped = loop {
        if evaluations + population > opts.budget {
            break format!(
                "budget: another generation would exceed {} evaluations",
                opts.budget
            );
        }
        let end = cma.next_parallel();
        if let Some(msg) = lock(&failure).take() {
            bar.finish_and_clear();
            return Err(Error::Usage(format!("a candidate could not be run: {msg}")));
        }
        let mut gen: Vec<Evaluation> = std::mem::take(&mut *lock(&done));
        // Parallel evaluation finishes in any order: sort for a deterministic history.
        gen.sort_by(|a, b| {
            search_value(a)
                .total_cmp(&search_value(b))
                .then_with(|| cmp_values(&a.values, &b.values))
        });
        evaluations += gen.len();
        for e in gen.iter().filter(|e| e.feasible) {
            if best.as_ref().is_none_or(|b| e.objective < b.objective) {
                best = Some(e.clone());
            }
        }
        let vals: Vec<f64> = gen.iter().map(search_value).collect();
        history.push(Generation {
            generation: history.len() + 1,
            evaluations,
            best: vals.first().copied().unwrap_or(f64::NAN),
            median: vals.get(vals.len() / 2).copied().unwrap_or(f64::NAN),
            best_so_far: best.as_ref().map(|b| b.objective),
            sigma: cma.sigma(),
            candidates: gen,
        });
        if let Some(b) = &best {
            bar.set_message(format!("best {:.5}", b.objective));
        }
        if let Some(t) = end {
            break format!("converged: {:?}", t.reasons);
        }
    };
    bar.finish_and_clear();
    let run = |v: &[f64], seeds: &[u64]| {
        ev.evaluate(v, seeds, true)
            .map_err(|e| Error::Usage(format!("a candidate could not be run: {e}")))
    };
    let start = run(&start_values, &tuning_seeds)?;
    let start_held_out = run(&start_values, &held_out_seeds)?;
    // The start is a candidate too: when nothing the search found beats it, it is the best.
    let start_is_best =
        start.feasible && best.as_ref().is_none_or(|b| start.objective <= b.objective);
    if start_is_best {
        best = Some(start.clone());
    }
    let best_held_out = best
        .as_ref()
        .map(|b| run(&b.values, &held_out_seeds))
        .transpose()?;
    let verdict = if start_is_best {
        Verdict::StartIsBest
    } else {
        verdict(
            &start,
            &start_held_out,
            best.as_ref(),
            best_held_out.as_ref(),
        )
    };
    let t = Tuning {
        target: bases[0].name.clone(),
        scenarios: bases.iter().map(|b| b.name.clone()).collect(),
        params,
        objective,
        constraints: c,
        search_seed: opts.search_seed,
        budget: opts.budget,
        population,
        evaluations,
        stopped,
        tuning_seeds: tuning_seeds
            .iter()
            .map(|o| bases[0].seed.wrapping_add(*o))
            .collect(),
        held_out_seeds: held_out_seeds
            .iter()
            .map(|o| bases[0].seed.wrapping_add(*o))
            .collect(),
        start,
        start_held_out,
        start_outside,
        best,
        best_held_out,
        verdict,
        history,
        identification,
    };
    output::write(&opts.out, &t)?;
    Ok(t)
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A poisoned lock means an evaluation panicked; its data are still the evaluations made.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn cmp_values(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

/// Every parameter must be one each scenario reads, and both ends of its range a valid
/// config: found before any simulation.
fn check_params(bases: &[Base], params: &[Param]) -> Result<(), Error> {
    for b in bases {
        for p in params {
            if let Some(field) = p.key.strip_prefix("controller.") {
                if !b.law_reads(field) {
                    return Err(Error::Usage(format!(
                        "--param {}: {}'s law, {}, does not read {field}",
                        p.key, b.name, b.controller
                    )));
                }
            }
            for end in [p.lo, p.hi] {
                let o = format!("{}={}", p.key, crate::identify::toml_float(end));
                b.scenario(&[o], b.seed).map_err(|e| {
                    Error::Usage(format!(
                        "--param {}={}..{}: the scenario {} does not take {end}: {e}",
                        p.key, p.lo, p.hi, b.name
                    ))
                })?;
            }
            if b.current(&p.key).is_none() {
                return Err(Error::Usage(format!(
                    "--param {}: the scenario {} has no such value (set it in the config, or \
                     check the name)",
                    p.key, b.name
                )));
            }
        }
    }
    Ok(())
}

fn verdict(
    start: &Evaluation,
    start_held_out: &Evaluation,
    best: Option<&Evaluation>,
    best_held_out: Option<&Evaluation>,
) -> Verdict {
    let (Some(b), Some(bh)) = (best, best_held_out) else {
        return Verdict::NoFeasible;
    };
    // Relative to the magnitude: an objective may be negative (a weighted difference) or
    // zero (nothing saturated); a change from or to zero is unbounded, no change is none.
    let rel = |from: f64, to: f64, of: f64| {
        if of.abs() > 0.0 {
            (from - to) / of.abs()
        } else if from == to {
            0.0
        } else {
            f64::INFINITY.copysign(from - to)
        }
    };
    let held_out_gain = rel(
        start_held_out.objective,
        bh.objective,
        start_held_out.objective,
    );
    let gap = rel(start.objective, b.objective, b.objective);
    if held_out_gain >= IMPROVED && bh.feasible {
        Verdict::Improved { held_out_gain }
    } else if gap <= ALREADY_WITHIN && start.feasible && start_held_out.feasible {
        Verdict::AlreadyWithin { gap, held_out_gain }
    } else {
        Verdict::NotImproved { gap, held_out_gain }
    }
}
