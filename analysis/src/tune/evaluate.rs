//! One candidate run on every scenario and seed, scored and checked against the constraints.

use super::objective::Objective;
use super::param::Param;
use super::scenario::Base;
use furrow_log::simulator::Simulator;
use rayon::prelude::*;
use serde::Serialize;

/// What a candidate must not do.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Constraints {
    /// Largest fraction of periods with a saturated command.
    pub max_saturated_fraction: f64,
    /// A run whose cross-track error exceeds this (m) after the settle time has lost the path.
    pub lost_m: f64,
}

/// One run of a candidate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunScore {
    /// Index of the scenario in the tuning's list.
    pub scenario: usize,
    pub seed: u64,
    pub objective: f64,
    pub cross_track_p95_m: f64,
    pub cross_track_max_m: f64,
    pub saturated_fraction: f64,
    /// Why the run breaks a constraint, if it does.
    pub violation: Option<String>,
}

/// A candidate scored on its runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// The parameters' values, in `--param` order.
    pub values: Vec<f64>,
    /// Mean objective over the runs.
    pub objective: f64,
    pub feasible: bool,
    pub runs: Vec<RunScore>,
}

/// Everything a candidate is run with.
pub struct Evaluator<'a> {
    pub bases: &'a [Base],
    pub params: &'a [Param],
    pub objective: &'a Objective,
    pub constraints: Constraints,
    pub sim: &'a dyn Simulator,
}

impl Evaluator<'_> {
    /// The `key=value` overrides of `values`.
    pub fn overrides(&self, values: &[f64]) -> Vec<String> {
        self.params
            .iter()
            .zip(values)
            .map(|(p, v)| format!("{}={}", p.key, crate::identify::toml_float(*v)))
            .collect()
    }

    /// Runs `values` on every scenario with the seed offsets `seeds` (each scenario's
    /// `sim.seed` plus the offset); the runs in parallel when `parallel`. An error (a config
    /// the values make invalid, a failed simulation) is returned as such, not scored.
    pub fn evaluate(
        &self,
        values: &[f64],
        seeds: &[u64],
        parallel: bool,
    ) -> Result<Evaluation, String> {
        let o = self.overrides(values);
        let jobs: Vec<(usize, u64)> = (0..self.bases.len())
            .flat_map(|b| seeds.iter().map(move |&s| (b, s)))
            .collect();
        let one = |&(b, off): &(usize, u64)| -> Result<RunScore, String> {
            let base = &self.bases[b];
            let seed = base.seed.wrapping_add(off);
            let what = || format!("{} with {} on seed {seed}", base.name, o.join(", "));
            let sc = base
                .scenario(&o, seed)
                .map_err(|e| format!("{}: {e}", what()))?;
            let s = self
                .sim
                .simulate(&sc, None)
                .map_err(|e| format!("{}: {e}", what()))?;
            let objective = self.objective.of(&s);
            let c = &s.cross_track_error_m;
            let sat = s.command.saturated_fraction;
            let violation = if !(objective.is_finite() && c.max.is_finite()) {
                Some("a metric is not finite".to_string())
            } else if c.max > self.constraints.lost_m {
                Some(format!(
                    "lost the path: cross-track max {:.3} m > {} m",
                    c.max, self.constraints.lost_m
                ))
            } else if sat > self.constraints.max_saturated_fraction {
                Some(format!(
                    "saturated {:.1} % of the time > {:.1} %",
                    100.0 * sat,
                    100.0 * self.constraints.max_saturated_fraction
                ))
            } else {
                None
            };
            Ok(RunScore {
                scenario: b,
                seed,
                objective,
                cross_track_p95_m: c.p95,
                cross_track_max_m: c.max,
                saturated_fraction: sat,
                violation,
            })
        };
        let runs: Vec<RunScore> = if parallel {
            jobs.par_iter().map(one).collect::<Result<_, _>>()?
        } else {
            jobs.iter().map(one).collect::<Result<_, _>>()?
        };
        let objective = runs.iter().map(|r| r.objective).sum::<f64>() / runs.len().max(1) as f64;
        Ok(Evaluation {
            values: values.to_vec(),
            feasible: runs.iter().all(|r| r.violation.is_none()),
            objective,
            runs,
        })
    }
}

/// What the search minimises: the objective of a feasible candidate; above every feasible one,
/// ordered by how many runs break a constraint, an infeasible one. Always finite (CMA-ES stops
/// on a non-finite value).
pub fn search_value(e: &Evaluation) -> f64 {
    let broken = e.runs.iter().filter(|r| r.violation.is_some()).count() as f64;
    let base = if e.objective.is_finite() {
        e.objective.clamp(-1e6, 1e6)
    } else {
        1e6
    };
    if e.feasible {
        base
    } else {
        1e9 * (1.0 + broken) + base
    }
}
