//! The scripted field events of a run as time spans, from the log's `/events` channel: each
//! record holds the mask of the events active from its time on, so an event's span runs from
//! the record that sets its bit to the one that clears it (or to the end of the run).

use crate::error::Error;
use crate::frame::u64s;
use crate::read::Log;
use crate::run::Run;
use furrow_control::msg::topic;

/// One event's time span.
#[derive(Debug, Clone, PartialEq)]
pub struct EventSpan {
    /// Entry of `[[events]]`.
    pub index: usize,
    /// Its `name`, else `event N`.
    pub label: String,
    /// Start and end (s since t = 0).
    pub start_s: f64,
    pub end_s: f64,
}

/// The spans of every event, ordered by start; empty when the log has no `/events` channel.
pub fn event_spans(log: &Log, run: &Run) -> Result<Vec<EventSpan>, Error> {
    let Some(df) = log.channel(topic::EVENTS) else {
        return Ok(Vec::new());
    };
    let t = u64s(df, topic::EVENTS, "valid_ns")?;
    let masks = u64s(df, topic::EVENTS, "active_mask")?;
    let end = run.config.sim.duration_s;
    let mut open: [Option<f64>; 64] = [None; 64];
    let mut spans = Vec::new();
    let close = |i: usize, from: f64, to: f64, spans: &mut Vec<EventSpan>| {
        spans.push(EventSpan {
            index: i,
            label: run
                .config
                .events
                .get(i)
                .map_or_else(|| format!("event {i}"), |e| e.label(i)),
            start_s: from,
            end_s: to,
        });
    };
    for (&ns, &mask) in t.iter().zip(&masks) {
        let now = run.t(ns);
        for (i, o) in open.iter_mut().enumerate() {
            let on = mask >> i & 1 == 1;
            match (*o, on) {
                (None, true) => *o = Some(now),
                (Some(from), false) => {
                    close(i, from, now, &mut spans);
                    *o = None;
                }
                _ => {}
            }
        }
    }
    for (i, o) in open.iter().enumerate() {
        if let Some(from) = o {
            close(i, *from, end.max(*from), &mut spans);
        }
    }
    spans.sort_by(|a, b| a.start_s.total_cmp(&b.start_s).then(a.index.cmp(&b.index)));
    Ok(spans)
}
