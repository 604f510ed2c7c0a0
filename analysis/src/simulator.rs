//! The simulator replay and tuning run their scenarios on, as a trait: the simulation loop
//! lives with the on-robot nodes (`furrow-runtime`), which this crate may not depend on, so the
//! `furrow` binary hands its in-process lockstep simulation in.

use furrow_control::Scenario;
use furrow_log::summary::TrackingSummary;
use std::path::Path;

/// Runs a scenario to its end.
pub trait Simulator: Sync {
    /// Runs `scenario`, writing the MCAP log to `log` when given, and returns the tracking
    /// summary (`furrow sim`'s). The error says what failed.
    fn simulate(&self, scenario: &Scenario, log: Option<&Path>) -> Result<TrackingSummary, String>;
}
