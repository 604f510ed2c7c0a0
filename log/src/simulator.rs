//! A simulator as a trait: what the offline tools (replay, tuning) run scenarios on. The
//! simulation loop lives with the on-robot nodes (`furrow-runtime`, which implements this),
//! and the analysis may not depend on it; both depend on the log contract, which is where a
//! run's summary is defined.

use crate::summary::TrackingSummary;
use furrow_control::Scenario;
use std::path::Path;

/// Runs a scenario to its end.
pub trait Simulator: Sync {
    /// Runs `scenario`, writing the MCAP log to `log` when given, and returns the tracking
    /// summary (`furrow sim`'s). The error says what failed.
    fn simulate(&self, scenario: &Scenario, log: Option<&Path>) -> Result<TrackingSummary, String>;
}
