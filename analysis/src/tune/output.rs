//! What `furrow tune` writes: `best.toml` (the tuned values as a config fragment),
//! `tune.json` (everything, the runs of the start and the best on every seed),
//! `history.json` and `convergence.svg` (the search), and `report.md` (start against tuned on
//! every scenario, tuning and held-out seeds).

use super::evaluate::Evaluation;
use super::{Tuning, Verdict, ALREADY_WITHIN, IMPROVED};
use crate::error::Error;
use crate::files::{write_json, write_text};
use crate::report::plots::{chart, series, PALETTE};
use std::fmt::Write;
use std::path::Path;

/// Writes every file into `out` (which exists).
pub fn write(out: &Path, t: &Tuning) -> Result<(), Error> {
    write_json(out, "tune.json", t)?;
    write_json(out, "history.json", &t.history)?;
    write_text(out, "best.toml", &best_toml(t))?;
    write_text(out, "convergence.svg", &convergence(t))?;
    write_text(out, "report.md", &report(t))?;
    if let Some(id) = &t.identification {
        id.write(out)?;
    }
    Ok(())
}

/// The best values as TOML sections, or a comment saying there are none.
pub fn best_toml(t: &Tuning) -> String {
    let mut s = format!(
        "# furrow tune: {} on {} ({} evaluations, objective {}).\n",
        t.params
            .iter()
            .map(|p| p.key.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        t.scenarios.join(", "),
        t.evaluations,
        t.objective.text
    );
    let Some(b) = &t.best else {
        s += "# No candidate met the constraints: nothing to set.\n";
        return s;
    };
    let _ = writeln!(s, "# {}", verdict_line(&t.verdict));
    if let Some(h) = t.best_held_out.as_ref().filter(|h| !h.feasible) {
        let broken: Vec<&str> = h
            .runs
            .iter()
            .filter_map(|r| r.violation.as_deref())
            .collect();
        let _ = writeln!(
            s,
            "# Warning: these values break a constraint on {} of {} held-out runs ({}).",
            broken.len(),
            h.runs.len(),
            broken.join("; ")
        );
    }
    // One table per section, however the parameters were ordered (TOML refuses a table twice).
    let mut sections: std::collections::BTreeMap<&str, Vec<(&str, f64)>> = Default::default();
    for (p, v) in t.params.iter().zip(&b.values) {
        let (sec, field) = p.key.rsplit_once('.').unwrap_or(("", &p.key));
        sections.entry(sec).or_default().push((field, *v));
    }
    for (sec, fields) in sections {
        let _ = writeln!(s, "\n[{sec}]");
        for (field, v) in fields {
            let _ = writeln!(s, "{field} = {}", crate::identify::toml_float(v));
        }
    }
    s
}

/// One line on the verdict.
pub fn verdict_line(v: &Verdict) -> String {
    match v {
        Verdict::Improved { held_out_gain } => format!(
            "Improved: {:.1} % lower objective than the starting values on the held-out seeds \
             (≥ {:.0} % asked).",
            100.0 * held_out_gain,
            100.0 * IMPROVED
        ),
        Verdict::AlreadyWithin { gap, held_out_gain } => format!(
            "The starting values are already within {:.1} % of the best found on the tuning \
             seeds (≤ {:.0} %); on the held-out seeds the best is {:.1} % lower.",
            100.0 * gap,
            100.0 * ALREADY_WITHIN,
            100.0 * held_out_gain
        ),
        Verdict::NotImproved { gap, held_out_gain } => format!(
            "Not improved enough: the best found is {:.1} % better on the tuning seeds but {:.1} % \
             on the held-out seeds (≥ {:.0} % asked).",
            100.0 * gap,
            100.0 * held_out_gain,
            100.0 * IMPROVED
        ),
        Verdict::StartIsBest => {
            "The starting values are the best found: no candidate beat them on the tuning seeds."
                .into()
        }
        Verdict::NoFeasible => "No candidate met the constraints.".into(),
    }
}

/// Best so far and each generation's median against evaluations.
pub fn convergence(t: &Tuning) -> String {
    let x: Vec<f64> = t.history.iter().map(|g| g.evaluations as f64).collect();
    let best: Vec<f64> = t
        .history
        .iter()
        .map(|g| g.best_so_far.unwrap_or(f64::NAN))
        .collect();
    let feasible_median: Vec<f64> = t
        .history
        .iter()
        .map(|g| {
            let mut v: Vec<f64> = g
                .candidates
                .iter()
                .filter(|c| c.feasible)
                .map(|c| c.objective)
                .collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
        })
        .collect();
    chart(
        &format!("Convergence: {}", t.objective.text),
        "evaluations",
        "objective",
        &[
            series("best so far", &x, &best, PALETTE[0], false),
            series(
                "generation median (feasible)",
                &x,
                &feasible_median,
                PALETTE[1],
                true,
            ),
        ],
        false,
    )
}

/// `report.md`: the verdict, the values, and start against tuned per scenario.
pub fn report(t: &Tuning) -> String {
    let mut s = format!(
        "# Tuning of {}\n\n{}\n\n",
        t.target,
        verdict_line(&t.verdict)
    );
    let _ = writeln!(
        s,
        "Objective `{}`, mean over {} scenario(s) × {} tuning seeds ({}); held out: seeds {}. \
         Constraints: saturated ≤ {:.0} % of the time, cross-track ≤ {} m. CMA-ES, population \
         {}, seed {}: {} evaluations ({}).\n",
        t.objective.text,
        t.scenarios.len(),
        t.tuning_seeds.len(),
        seeds(&t.tuning_seeds),
        seeds(&t.held_out_seeds),
        100.0 * t.constraints.max_saturated_fraction,
        t.constraints.lost_m,
        t.population,
        t.search_seed,
        t.evaluations,
        t.stopped
    );
    for o in &t.start_outside {
        let _ = writeln!(
            s,
            "Note: the start {o}; the search began at the range's end.\n"
        );
    }
    s += "| parameter | range | start | tuned |\n|---|---|---:|---:|\n";
    for (i, p) in t.params.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {} | {}..{}{} | {:.6} | {} |",
            p.key,
            p.lo,
            p.hi,
            if p.log { " (log)" } else { "" },
            t.start.values[i],
            t.best
                .as_ref()
                .map(|b| format!("{:.6}", b.values[i]))
                .unwrap_or_else(|| "—".into())
        );
    }
    s += "\n| scenario | seeds | start objective | tuned objective | start p95 (m) | tuned p95 (m) | tuned saturated % |\n|---|---|---:|---:|---:|---:|---:|\n";
    for (k, name) in t.scenarios.iter().enumerate() {
        for (which, a, b) in [
            ("tuning", &t.start, t.best.as_ref()),
            ("held out", &t.start_held_out, t.best_held_out.as_ref()),
        ] {
            let (sa, sb) = (
                mean(a, k, |r| r.objective),
                b.map(|b| mean(b, k, |r| r.objective)),
            );
            let (pa, pb) = (
                mean(a, k, |r| r.cross_track_p95_m),
                b.map(|b| mean(b, k, |r| r.cross_track_p95_m)),
            );
            let f = |v: Option<f64>| v.map(|v| format!("{v:.5}")).unwrap_or_else(|| "—".into());
            let _ = writeln!(
                s,
                "| {name} | {which} | {sa:.5} | {} | {pa:.5} | {} | {} |",
                f(sb),
                f(pb),
                f(b.map(|b| 100.0 * mean(b, k, |r| r.saturated_fraction)))
            );
        }
    }
    s += "\nThe search: `history.json` (every candidate of every generation), `convergence.svg`.\n";
    s
}

fn mean(e: &Evaluation, scenario: usize, f: impl Fn(&super::evaluate::RunScore) -> f64) -> f64 {
    let v: Vec<f64> = e
        .runs
        .iter()
        .filter(|r| r.scenario == scenario)
        .map(f)
        .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn seeds(s: &[u64]) -> String {
    s.iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
