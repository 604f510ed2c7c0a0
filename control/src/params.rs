//! Parameters that change while the robot drives: the law's gains and the controller's safety
//! timeouts. A change comes from the live view (`furrow run --live`, a Foxglove Parameters
//! panel) or from the config (`[[params]]`, with `at_s` and `set`), is validated as the
//! config is, applied by the controller at a period boundary, and logged on `/params`
//! ([`crate::msg::ParamMsg`]) with the period it took effect in.
//!
//! What is not live, and why: the reference speed (a time-timed reference would jump along
//! the path), the command watchdog's timeout (hw-io's, the last line of safety: changed only
//! by a restart), the estimator's noise (its covariance would be inconsistent with its past).

use crate::config::{Config, ControllerConfig};
use crate::controller::default_gain;
use crate::error::Error;

/// Every live parameter, by config key; a [`crate::msg::ParamMsg`] names one by its index.
pub const NAMES: [&str; 15] = [
    "controller.k1",
    "controller.k2",
    "controller.k3",
    "controller.phi",
    "controller.c",
    "controller.kx",
    "controller.ky",
    "controller.ktheta",
    "controller.lookahead_min_m",
    "controller.lookahead_time_s",
    "controller.k",
    "controller.k_soft",
    "controller.k_yaw",
    "runtime.pose_timeout_s",
    "runtime.max_dead_reckoning_s",
];

/// The index of `name` in [`NAMES`].
pub fn id(name: &str) -> Option<u32> {
    NAMES.iter().position(|n| *n == name).map(|i| i as u32)
}

/// The name of parameter `id`.
pub fn name(id: u32) -> Option<&'static str> {
    NAMES.get(id as usize).copied()
}

/// The parameters of `cfg` and their values: its law's gains (the config's, else the law's
/// defaults) and the controller's timeouts.
pub fn of(cfg: &Config) -> Vec<(&'static str, f64)> {
    let c = &cfg.controller;
    let mut out: Vec<(&'static str, f64)> = c
        .gains()
        .into_iter()
        .filter_map(|(field, v)| {
            let key = NAMES
                .iter()
                .find(|n| n.strip_prefix("controller.") == Some(field))?;
            Some((*key, v.or_else(|| default_gain(c.kind, field))?))
        })
        .collect();
    out.push(("runtime.pose_timeout_s", cfg.runtime.pose_timeout_s));
    out.push((
        "runtime.max_dead_reckoning_s",
        cfg.runtime.max_dead_reckoning_s,
    ));
    out
}

/// Refuses `name` unless it is a parameter of `cfg` ([`of`]), naming the ones that are.
pub fn check_name(cfg: &Config, name: &str) -> Result<(), Error> {
    let live = of(cfg);
    if live.iter().any(|(n, _)| *n == name) {
        return Ok(());
    }
    let names: Vec<&str> = live.iter().map(|(n, _)| *n).collect();
    Err(Error::invalid(format!(
        "{name} cannot be changed while {} drives; the live parameters are {}",
        cfg.controller.kind.name(),
        names.join(", ")
    )))
}

/// `controller` with gain `name` (`controller.k1`) set to `value`; `None` if `name` is no gain.
pub fn with_gain(
    controller: &ControllerConfig,
    name: &str,
    value: f64,
) -> Option<ControllerConfig> {
    let mut c = controller.clone();
    *c.gain_mut(name.strip_prefix("controller.")?)? = Some(value);
    Some(c)
}

/// Sets parameter `name` of `cfg` to `value` and checks what it changes as the config's own
/// validation does (the law is built again), with the config's messages.
pub fn apply(cfg: &mut Config, name: &str, value: f64) -> Result<(), Error> {
    check_name(cfg, name)?;
    if let Some(c) = with_gain(&cfg.controller, name, value) {
        crate::controller::AnyController::from_config(&c)?;
        cfg.controller = c;
        return Ok(());
    }
    match name {
        "runtime.pose_timeout_s" => cfg.runtime.pose_timeout_s = value,
        _ => cfg.runtime.max_dead_reckoning_s = value,
    }
    cfg.runtime.validate(cfg.sim.control_period_s)
}

/// `[[params]]`: parameter changes scripted in the config, so that a change seen in the field
/// can be reproduced in lockstep.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamChange {
    /// When (s since the start): applied from the first period at or after it.
    pub at_s: f64,
    /// Parameter → new value (`"controller.k1" = 2.0`).
    pub set: std::collections::BTreeMap<String, f64>,
}

/// Checks every `[[params]]` entry of `cfg`: a time within the run, and each change one
/// [`apply`] accepts, in order (a later entry applies to the config the earlier ones left).
pub fn validate(cfg: &Config) -> Result<(), Error> {
    let mut c = cfg.clone();
    for (i, p) in cfg.params.iter().enumerate() {
        crate::error::non_negative(&format!("params[{i}].at_s"), p.at_s)?;
        crate::error::check(
            p.at_s < cfg.sim.duration_s,
            &format!("params[{i}].at_s"),
            &format!("< sim.duration_s = {}", cfg.sim.duration_s),
            p.at_s,
        )?;
        if p.set.is_empty() {
            return Err(Error::invalid(format!(
                "params[{i}].set is empty: name a parameter and its value (\"controller.k1\" = 2.0)"
            )));
        }
        for (name, &v) in &p.set {
            apply(&mut c, name, v).map_err(|e| Error::invalid(format!("params[{i}].set: {e}")))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_gain_of_the_table_is_a_parameter() {
        let mut c: ControllerConfig = toml::from_str("kind = \"smc\"").unwrap();
        for n in NAMES.iter().filter(|n| n.starts_with("controller.")) {
            assert!(with_gain(&c, n, 1.5).is_some(), "{n}");
        }
        assert!(with_gain(&c, "runtime.pose_timeout_s", 1.0).is_none());
        assert_eq!(name(id("controller.kx").unwrap()), Some("controller.kx"));
        c.k1 = Some(0.7);
        assert_eq!(with_gain(&c, "controller.k1", 2.0).unwrap().k1, Some(2.0));
    }
}
