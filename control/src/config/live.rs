//! `[live]`: the live view of `furrow run --live` (a Foxglove WebSocket server in a process of
//! its own, fed from the bus).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::msg::topic;

/// `[live]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveConfig {
    /// Per channel, one message in N is streamed (`"/wheels" = 10`); channels not named are
    /// streamed whole.
    #[serde(default)]
    pub every: BTreeMap<String, u32>,
    /// Messages queued for each client; a client that reads slower loses the oldest.
    #[serde(default = "default_backlog")]
    pub backlog: usize,
}

fn default_backlog() -> usize {
    1024
}

impl Default for LiveConfig {
    fn default() -> Self {
        LiveConfig {
            every: BTreeMap::new(),
            backlog: default_backlog(),
        }
    }
}

impl LiveConfig {
    /// Each decimated channel is one the live view streams, each N at least 1; the backlog
    /// holds at least one message and at most 1 << 20 (a bound on a slow client's memory).
    pub fn validate(&self) -> Result<(), Error> {
        for (t, &n) in &self.every {
            if !topic::LIVE.contains(&t.as_str()) {
                return Err(Error::Invalid(format!(
                    "live.every: {t:?} is not a channel of the live view; choose from {}",
                    topic::LIVE.join(", ")
                )));
            }
            if n == 0 {
                return Err(Error::Invalid(format!(
                    "live.every.\"{t}\" must be at least 1 (one message in N), got 0"
                )));
            }
        }
        if !(1..=1 << 20).contains(&self.backlog) {
            return Err(Error::Range {
                field: "live.backlog".into(),
                rule: "between 1 and 1048576 messages".into(),
                got: self.backlog as f64,
            });
        }
        Ok(())
    }

    /// One message in how many of `topic` is streamed.
    pub fn every(&self, topic: &str) -> u32 {
        self.every.get(topic).copied().unwrap_or(1)
    }

    /// Whether it is all defaults (then the resolved config leaves the section out, so logs
    /// of runs without a live view keep their bytes).
    pub fn is_default(&self) -> bool {
        *self == LiveConfig::default()
    }
}
