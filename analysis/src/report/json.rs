//! `summary.json` of a report: the keys and values of the summary `furrow sim` writes, plus
//! `tracking`, `fits` and `log` (what was read).

use super::analyze::RunReport;
use serde_json::{json, Value};

/// The summary of one run.
pub fn run_summary(r: &RunReport) -> Value {
    let mut v = serde_json::to_value(&r.summary).unwrap_or(Value::Null);
    if let Value::Object(m) = &mut v {
        m.insert(
            "tracking".into(),
            serde_json::to_value(&r.tracking).unwrap_or(Value::Null),
        );
        m.insert(
            "fits".into(),
            serde_json::to_value(&r.fits).unwrap_or(Value::Null),
        );
        let channels: serde_json::Map<String, Value> = r
            .log
            .channels
            .iter()
            .map(|(t, c)| {
                (
                    t.clone(),
                    json!({"schema": c.schema, "messages": c.messages}),
                )
            })
            .collect();
        m.insert(
            "log".into(),
            json!({
                "file": r.log.path.file_name().map(|f| f.to_string_lossy().into_owned()),
                "run_id": r.run_id,
                "messages": r.log.messages,
                "channels": channels,
                "truncated": r.log.truncation.as_ref().map(|t| json!({
                    "reason": t.reason,
                    "messages_recovered": t.messages,
                    "chunks_recovered": t.chunks,
                    "recovered_span_s": t.span_s(),
                })),
                "skipped_channels": r.log.skipped,
            }),
        );
    }
    v
}

/// `summary.json`: the run's summary for one log, `{"runs": [...]}` for several (in the order
/// given).
pub fn summary_json(runs: &[RunReport]) -> String {
    let v = if runs.len() == 1 {
        run_summary(&runs[0])
    } else {
        json!({ "runs": runs.iter().map(run_summary).collect::<Vec<_>>() })
    };
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}
