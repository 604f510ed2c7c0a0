//! `[log]`: what the MCAP log holds.

use serde::{Deserialize, Serialize};

/// `[log]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogConfig {
    /// Also write the Foxglove views (`/foxglove/...`).
    #[serde(default = "super::yes")]
    pub views: bool,
    /// zstd-compress MCAP chunks.
    #[serde(default = "super::yes")]
    pub compress: bool,
}

impl Default for LogConfig {
    fn default() -> Self {
        LogConfig {
            views: true,
            compress: true,
        }
    }
}
