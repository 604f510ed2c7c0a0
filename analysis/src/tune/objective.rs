//! `--objective`: what a candidate's run is scored by, a weighted sum of summary metrics.

use crate::error::Error;
use furrow_log::summary::TrackingSummary;
use serde::Serialize;

/// The metrics an objective can name, each from `furrow sim`'s summary (after the settle
/// time; `saturated_fraction` over the whole run).
pub const METRICS: [&str; 8] = [
    "cross_track_p95",
    "cross_track_max",
    "cross_track_rms",
    "cross_track_mean",
    "heading_rms",
    "position_p95",
    "position_max",
    "saturated_fraction",
];

/// The value of metric `name` in `s` (`name` one of [`METRICS`]).
pub fn metric(s: &TrackingSummary, name: &str) -> f64 {
    let (c, p) = (&s.cross_track_error_m, &s.position_error_m);
    match name {
        "cross_track_p95" => c.p95,
        "cross_track_max" => c.max,
        "cross_track_rms" => c.rms,
        "cross_track_mean" => c.mean,
        "heading_rms" => s.heading_error_rad.rms,
        "position_p95" => p.p95,
        "position_max" => p.max,
        "saturated_fraction" => s.command.saturated_fraction,
        _ => f64::NAN,
    }
}

/// `text` split at the `+` and `-` between terms (not those of an exponent, `1e-3`), each
/// term with its sign.
fn signed_terms(text: &str) -> Vec<(f64, &str)> {
    let mut out = Vec::new();
    let (mut sign, mut start) = (1.0, 0);
    let b = text.as_bytes();
    for (i, &c) in b.iter().enumerate() {
        let exponent = i >= 2 && matches!(b[i - 1], b'e' | b'E') && b[i - 2].is_ascii_digit();
        if (c == b'+' || c == b'-') && !exponent {
            // A leading sign opens the first term instead of closing an empty one.
            if start > 0 || !text[..i].trim().is_empty() {
                out.push((sign, &text[start..i]));
            }
            sign = if c == b'-' { -1.0 } else { 1.0 };
            start = i + 1;
        }
    }
    out.push((sign, &text[start..]));
    out
}

/// A weighted sum of metrics: `cross_track_p95`, or `cross_track_p95 + 0.1*saturated_fraction`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Objective {
    pub text: String,
    pub terms: Vec<(f64, String)>,
}

impl Objective {
    /// Parses `[w*]metric (+|- [w*]metric)*`.
    ///
    /// ```
    /// use furrow_analysis::tune::objective::Objective;
    /// let o = Objective::parse("cross_track_p95 - 0.5*heading_rms").unwrap();
    /// assert_eq!(o.terms, vec![(1.0, "cross_track_p95".into()), (-0.5, "heading_rms".into())]);
    /// assert!(Objective::parse("speed").unwrap_err().to_string().contains("cross_track_p95"));
    /// let e = Objective::parse("1e-3*cross_track_max").unwrap();
    /// assert_eq!(e.terms, vec![(1e-3, "cross_track_max".into())]);
    /// ```
    pub fn parse(text: &str) -> Result<Objective, Error> {
        let bad = |why: String| {
            Error::Usage(format!(
                "--objective {text:?}: {why}; an objective is a metric or a weighted sum such as \
                 cross_track_p95 + 0.1*saturated_fraction, with metrics {}",
                METRICS.join(", ")
            ))
        };
        let mut terms = Vec::new();
        for (sign, t) in signed_terms(text) {
            let t = t.trim();
            if t.is_empty() {
                return Err(bad("a sign without a term".into()));
            }
            let (w, name) = match t.split_once('*') {
                Some((w, n)) => (
                    w.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| bad(format!("{:?} is not a weight", w.trim())))?,
                    n.trim(),
                ),
                None => (1.0, t),
            };
            if !METRICS.contains(&name) {
                return Err(bad(format!("unknown metric {name:?}")));
            }
            terms.push((sign * w, name.to_string()));
        }
        if terms.is_empty() {
            return Err(bad("no metric".into()));
        }
        Ok(Objective {
            text: text.to_string(),
            terms,
        })
    }

    /// The objective of one run.
    pub fn of(&self, s: &TrackingSummary) -> f64 {
        self.terms.iter().map(|(w, m)| w * metric(s, m)).sum()
    }
}
