//! The in-process lockstep simulation (`furrow sim`'s) as the simulator replay and tuning run
//! on.

use furrow_analysis::simulator::Simulator;
use furrow_control::Scenario;
use furrow_log::summary::TrackingSummary;
use furrow_log::LogWriter;
use std::path::Path;

/// `furrow_runtime::sim::simulate`.
pub struct Builtin;

impl Simulator for Builtin {
    fn simulate(&self, scenario: &Scenario, log: Option<&Path>) -> Result<TrackingSummary, String> {
        let writer = log
            .map(|p| LogWriter::create(p, scenario.config.log.compress))
            .transpose()
            .map_err(|e| e.to_string())?;
        furrow_runtime::sim::simulate(scenario, writer).map_err(|e| e.to_string())
    }
}
