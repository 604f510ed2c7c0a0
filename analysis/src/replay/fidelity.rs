//! How close a replay came to its log: the cross-track statistics side by side, and whether
//! every message is the same.

use crate::frame::{f64s, u64s};
use crate::report::analyze::RunReport;
use polars::prelude::DataType;
use serde::Serialize;

/// Largest relative difference of the cross-track p95 a replay on the identified plant is
/// held to: the noise of one run's p95 between seeds is a few percent, and a plant identified
/// within its uncertainty should not add more than that again.
pub const P95_BOUND: f64 = 0.10;

/// One run's statistics in the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct RunStats {
    pub duration_s: f64,
    pub cross_track_p95_m: f64,
    pub cross_track_max_m: f64,
    pub cross_track_rms_m: f64,
    pub heading_rms_rad: f64,
    pub saturated_fraction: f64,
    /// Which pose the errors are of (`truth` or `estimate`).
    pub error_source: String,
}

impl RunStats {
    fn of(r: &RunReport) -> Self {
        let e = &r.tracking.all;
        RunStats {
            duration_s: r.summary.duration_s,
            cross_track_p95_m: e.cross_track_m.p95_abs,
            cross_track_max_m: e.cross_track_m.max_abs,
            cross_track_rms_m: e.cross_track_m.rms,
            heading_rms_rad: e.heading_rad.rms,
            saturated_fraction: r.summary.command.saturated_fraction,
            error_source: r.summary.error_source.clone(),
        }
    }
}

/// Whether the replay's messages are the log's, channel by channel.
#[derive(Debug, Clone, Serialize)]
pub struct Identity {
    /// Both logs have the same channels, and every field of every message is bit for bit the
    /// same.
    pub identical: bool,
    /// Channels in both logs, compared.
    pub compared: Vec<String>,
    /// Channels in only one of the logs (not compared).
    pub only_in_log: Vec<String>,
    pub only_in_replay: Vec<String>,
    /// The first difference found (`topic.field[i]`), if any.
    pub first_difference: Option<String>,
}

/// `fidelity` of `replay.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Fidelity {
    pub logged: RunStats,
    pub replay: RunStats,
    /// `(replay − logged)/logged` of the cross-track p95.
    pub p95_relative_difference: f64,
    /// [`P95_BOUND`].
    pub p95_bound: f64,
    /// Whether the bound holds for the figure it is judged on (`judged_on`): this replay's
    /// p95, or with several seeds their mean.
    pub within_bound: bool,
    /// `first_seed` or `mean_over_seeds`.
    pub judged_on: &'static str,
    pub messages: Identity,
    /// True when the replay ran a simulator's whole log on its own config and plant: the
    /// messages should then be identical.
    pub own_config: bool,
    /// With several replay seeds: the replays' p95 spread, and the bound judged on its mean.
    pub seeds: Option<SeedSpread>,
}

/// The cross-track p95 of replays on consecutive seeds.
#[derive(Debug, Clone, Serialize)]
pub struct SeedSpread {
    /// The first seed (the logged one); the others follow it.
    pub first_seed: u64,
    pub p95_m: Vec<f64>,
    pub mean_m: f64,
    /// Sample standard deviation.
    pub std_m: f64,
    /// `(mean − logged)/logged`.
    pub mean_relative_difference: f64,
}

impl Fidelity {
    /// Compares `logged` and `replayed`.
    pub fn of(logged: &RunReport, replayed: &RunReport, own_config: bool) -> Self {
        let (a, b) = (RunStats::of(logged), RunStats::of(replayed));
        let rel = relative(b.cross_track_p95_m, a.cross_track_p95_m);
        Fidelity {
            p95_relative_difference: rel,
            p95_bound: P95_BOUND,
            within_bound: rel.abs() <= P95_BOUND,
            judged_on: "first_seed",
            messages: identity(logged, replayed),
            own_config,
            logged: a,
            replay: b,
            seeds: None,
        }
    }

    /// Judges the bound on the mean p95 of replays on `p95.len()` seeds from `first_seed`
    /// (the first being this replay's).
    pub fn over_seeds(&mut self, first_seed: u64, p95: &[f64]) {
        let n = p95.len() as f64;
        let mean = p95.iter().sum::<f64>() / n;
        let std = (p95.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        let logged = self.logged.cross_track_p95_m;
        let rel = relative(mean, logged);
        self.within_bound = rel.abs() <= self.p95_bound;
        self.judged_on = "mean_over_seeds";
        self.seeds = Some(SeedSpread {
            first_seed,
            p95_m: p95.to_vec(),
            mean_m: mean,
            std_m: std,
            mean_relative_difference: rel,
        });
    }

    /// The fidelity section of `replay.md`.
    pub fn markdown(&self) -> String {
        let (a, b) = (&self.logged, &self.replay);
        let row = |name: &str, x: f64, y: f64| format!("| {name} | {x:.6} | {y:.6} |\n");
        let mut s = String::from("| | log | replay |\n|---|---:|---:|\n");
        s += &row("duration (s)", a.duration_s, b.duration_s);
        s += &row(
            "cross-track p95 (m)",
            a.cross_track_p95_m,
            b.cross_track_p95_m,
        );
        s += &row(
            "cross-track max (m)",
            a.cross_track_max_m,
            b.cross_track_max_m,
        );
        s += &row(
            "cross-track RMS (m)",
            a.cross_track_rms_m,
            b.cross_track_rms_m,
        );
        s += &row("heading RMS (rad)", a.heading_rms_rad, b.heading_rms_rad);
        s += &row(
            "saturated fraction",
            a.saturated_fraction,
            b.saturated_fraction,
        );
        let verdict = if self.within_bound {
            "within"
        } else {
            "outside"
        };
        s += &match &self.seeds {
            None => format!(
                "\nCross-track p95 differs by {:+.2} % ({verdict} the ±{:.0} % fidelity bound).\n",
                100.0 * self.p95_relative_difference,
                100.0 * self.p95_bound
            ),
            Some(k) => format!(
                "\nOver {} replay seeds from {} the cross-track p95 is {:.6} ± {:.6} m (mean ± \
                 sd); the mean differs from the log's by {:+.2} % ({verdict} the ±{:.0} % \
                 fidelity bound); the first seed's by {:+.2} %.\n",
                k.p95_m.len(),
                k.first_seed,
                k.mean_m,
                k.std_m,
                100.0 * k.mean_relative_difference,
                100.0 * self.p95_bound,
                100.0 * self.p95_relative_difference
            ),
        };
        s += &format!(
            "Both runs' errors are of their {} pose.\n",
            if a.error_source == b.error_source {
                a.error_source.clone()
            } else {
                format!("{} and {}", a.error_source, b.error_source)
            }
        );
        let m = &self.messages;
        s += &if m.identical {
            format!(
                "Every message of {} channels is identical, bit for bit.\n",
                m.compared.len()
            )
        } else {
            format!(
                "The messages differ{}.\n",
                m.first_difference
                    .as_ref()
                    .map(|d| format!(", first at {d}"))
                    .unwrap_or_default()
            )
        };
        s
    }
}

/// `(x − of)/of`; 0 when both are 0 (a path tracked exactly), unbounded when only `of` is.
fn relative(x: f64, of: f64) -> f64 {
    if of != 0.0 {
        (x - of) / of
    } else if x == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// Compares every channel the two logs share, field by field, bit for bit.
fn identity(a: &RunReport, b: &RunReport) -> Identity {
    let (ca, cb) = (&a.log.channels, &b.log.channels);
    let compared: Vec<String> = ca.keys().filter(|k| cb.contains_key(*k)).cloned().collect();
    let only = |x: &std::collections::BTreeMap<String, _>,
                y: &std::collections::BTreeMap<String, _>| {
        x.keys()
            .filter(|k| !y.contains_key(*k))
            .cloned()
            .collect::<Vec<String>>()
    };
    let mut first_difference = None;
    'topics: for t in &compared {
        let (fa, fb) = (&ca[t].frame, &cb[t].frame);
        if fa.height() != fb.height() {
            first_difference = Some(format!(
                "{t}: {} messages against {}",
                fa.height(),
                fb.height()
            ));
            break;
        }
        let names: Vec<String> = fa
            .get_column_names()
            .iter()
            .map(|n| n.to_string())
            .collect();
        for f in &names {
            let Ok(cb_col) = fb.column(f) else {
                first_difference = Some(format!("{t}.{f}: not in the replay"));
                break 'topics;
            };
            let Ok(ca_col) = fa.column(f) else {
                continue;
            };
            let same = if ca_col.dtype() != cb_col.dtype() {
                Some(0)
            } else if cb_col.dtype() == &DataType::UInt64 {
                match (u64s(fa, t, f), u64s(fb, t, f)) {
                    (Ok(x), Ok(y)) => x.iter().zip(&y).position(|(p, q)| p != q),
                    _ => Some(0),
                }
            } else if cb_col.dtype() == &DataType::Float64 {
                match (f64s(fa, t, f), f64s(fb, t, f)) {
                    (Ok(x), Ok(y)) => x
                        .iter()
                        .zip(&y)
                        .position(|(p, q)| p.to_bits() != q.to_bits()),
                    _ => Some(0),
                }
            } else {
                // Booleans and narrower integers: exact as stored.
                (!ca_col
                    .as_materialized_series()
                    .equals_missing(cb_col.as_materialized_series()))
                .then_some(0)
            };
            if let Some(i) = same {
                first_difference = Some(format!("{t}.{f}[{i}]"));
                break 'topics;
            }
        }
    }
    let (only_in_log, only_in_replay) = (only(ca, cb), only(cb, ca));
    Identity {
        identical: first_difference.is_none()
            && !compared.is_empty()
            && only_in_log.is_empty()
            && only_in_replay.is_empty(),
        only_in_log,
        only_in_replay,
        compared,
        first_difference,
    }
}
