//! What a log says about its run: the resolved config stored in the `furrow.config` metadata
//! record, the path rebuilt from it, and the clock (epoch and control period).

use std::sync::Arc;

use crate::error::Error;
use crate::frame::u64s;
use crate::read::columns::LOG_TIME;
use crate::read::Log;
use furrow_control::config::Config;
use furrow_control::msg::topic;
use furrow_control::reference::Path as RefPath;
use furrow_control::Scenario;
use furrow_log::records::{CONFIG as CONFIG_RECORD, CONFIG_KEY};

/// The run a log records.
pub struct Run {
    pub config: Config,
    /// The reference path, exactly as the run built it.
    pub path: Arc<dyn RefPath>,
    /// `sim.epoch_unix_s` of the config (ns).
    pub epoch_ns: u64,
    /// Time of t = 0 (ns): the config's epoch when the first pose sample is stamped there
    /// (`furrow sim`, lockstep `furrow run`), else the first pose sample's `valid_ns` (a
    /// real-time run starts on the wall clock).
    pub origin_ns: u64,
    /// Control period (ns).
    pub dt_ns: u64,
}

/// The resolved config `log` stores (TOML); the error names the file and the record.
pub fn config_text(log: &Log) -> Result<&str, Error> {
    let name = log.path.display();
    log.metadata
        .get(CONFIG_RECORD)
        .and_then(|m| m.get(CONFIG_KEY))
        .map(String::as_str)
        .ok_or_else(|| {
            Error::Log(format!(
                "{name}: no `{CONFIG_RECORD}` metadata record with key `{CONFIG_KEY}`: the log \
                 does not say which path was followed (logs of `furrow sim` and the logger \
                 have it; for another writer add the resolved config as that record)"
            ))
        })
}

impl Run {
    /// Reads the config from `log` and rebuilds the path. Errors name the file and say what
    /// is missing.
    pub fn from_log(log: &Log) -> Result<Run, Error> {
        let name = log.path.display().to_string();
        let text = config_text(log)?;
        let base = log
            .path
            .parent()
            .map(|p| p.to_path_buf())
            .unwrap_or_default();
        let scenario =
            Scenario::from_str(text, &format!("log:{name}"), &base, &[]).map_err(|e| {
                Error::Log(format!(
                    "{name}: the config stored in the log is invalid: {e}"
                ))
            })?;
        let (cfg, path) = (scenario.config, scenario.path);
        let epoch_ns = cfg.sim.origin_ns();
        let dt_ns = cfg.sim.period_ns().max(1);
        let first = [topic::POSE_TRUTH, topic::POSE]
            .iter()
            .find_map(|t| log.channel(t).map(|df| (*t, df)))
            .and_then(|(t, df)| {
                u64s(df, t, "valid_ns")
                    .or_else(|_| u64s(df, t, LOG_TIME))
                    .ok()
            })
            .and_then(|v| v.first().copied());
        let origin_ns = match first {
            Some(f) if f < epoch_ns || f - epoch_ns > dt_ns => f,
            _ => epoch_ns,
        };
        Ok(Run {
            config: cfg,
            path,
            epoch_ns,
            origin_ns,
            dt_ns,
        })
    }

    /// Time since t = 0 (s) of a stamp, computed as the simulation computed it: `k·dt` when
    /// the stamp falls on the control grid `origin + k·dt_ns`, so the settle-time cut selects
    /// the same samples; else `(ns − origin)·1e−9`.
    pub fn t(&self, ns: u64) -> f64 {
        let rel = ns.saturating_sub(self.origin_ns);
        if rel.is_multiple_of(self.dt_ns) {
            (rel / self.dt_ns) as f64 * self.config.sim.control_period_s
        } else if ns >= self.origin_ns {
            rel as f64 * 1e-9
        } else {
            -((self.origin_ns - ns) as f64 * 1e-9)
        }
    }
}
