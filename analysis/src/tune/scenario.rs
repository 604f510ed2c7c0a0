//! The scenarios a tuning runs: a config file as it is, or a log's config on the plant
//! identified from it.

use crate::error::Error;
use crate::identify::{identify, Identification};
use crate::read::{read_log, ReadOptions};
use crate::run::Run;
use furrow_control::config::{ControllerConfig, HwKind, SwitchingKind};
use furrow_control::controller::default_gain;
use furrow_control::Scenario;
use std::path::{Path, PathBuf};

/// The first bytes of every MCAP file.
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// One scenario of a tuning.
#[derive(Debug, Clone)]
pub struct Base {
    /// The file it came from.
    pub name: String,
    /// The resolved config (waypoints inlined), as TOML.
    text: String,
    base_dir: PathBuf,
    /// Applied before the candidate's values (a log's identified plant).
    overrides: Vec<String>,
    /// `sim.seed` of the scenario: the tuning seeds are `seed, seed + 1, …`.
    pub seed: u64,
    /// The law `[controller]` selects.
    pub controller: String,
    /// The scenario built once: candidates reuse its path.
    built: Scenario,
}

impl Base {
    /// A config file, or an MCAP log (told apart by the file's first bytes): a log's config
    /// runs on the plant identified from it, on the simulated hardware.
    pub fn load(path: &Path) -> Result<(Base, Option<Identification>), Error> {
        Self::load_with(path, &[])
    }

    /// As [`Base::load`], with `set` (`key=value`) applied to the config (after a log's
    /// identified plant).
    pub fn load_with(path: &Path, set: &[String]) -> Result<(Base, Option<Identification>), Error> {
        let name = path.display().to_string();
        let mut head = [0u8; 8];
        let is_log = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .map_err(|e| Error::Usage(format!("{name}: cannot read: {e}")))?
            == MCAP_MAGIC.len()
            && head == MCAP_MAGIC;
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        if !is_log {
            let s = Scenario::load(path, set).map_err(|e| Error::Usage(e.to_string()))?;
            return Ok((
                Base::new(name, s.config.to_toml(), base_dir, Vec::new())?,
                None,
            ));
        }
        let log = read_log(path, &ReadOptions::default())?;
        let run = Run::from_log(&log)?;
        let id = identify(&log, &run)?;
        let mut overrides = id.overrides();
        if run.config.hw.kind != HwKind::Sim {
            overrides.extend(crate::replay::robot_overrides(&log)?);
        }
        overrides.extend(set.iter().cloned());
        let text = crate::run::config_text(&log)?.to_string();
        Ok((Base::new(name, text, base_dir, overrides)?, Some(id)))
    }

    fn new(
        name: String,
        text: String,
        base_dir: PathBuf,
        overrides: Vec<String>,
    ) -> Result<Base, Error> {
        let s = Scenario::from_str(&text, &name, &base_dir, &overrides)
            .map_err(|e| Error::Usage(e.to_string()))?;
        Ok(Base {
            seed: s.config.sim.seed,
            controller: s.config.controller.kind.name().to_string(),
            built: s,
            name,
            text,
            base_dir,
            overrides,
        })
    }

    /// The scenario with `values` set (`key=value` overrides) and `sim.seed = seed`.
    pub fn scenario(&self, values: &[String], seed: u64) -> Result<Scenario, Error> {
        let mut o = self.overrides.clone();
        o.extend(values.iter().cloned());
        o.push(format!("sim.seed={seed}"));
        let err = |e: furrow_control::error::Error| Error::Usage(e.to_string());
        let config = furrow_control::config::from_str(&self.text, &self.name, &self.base_dir, &o)
            .map_err(err)?;
        self.built.with_config(config, &self.name).map_err(err)
    }

    /// The value the scenario runs `key` with: the config's, else the law's default gain;
    /// `None` when the scenario has neither (the key names nothing it reads).
    pub fn current(&self, key: &str) -> Option<f64> {
        let tree = toml::Value::try_from(&self.built.config).ok()?;
        let mut v = &tree;
        for part in key.split('.') {
            match v.get(part) {
                Some(n) => v = n,
                None => {
                    let field = key.strip_prefix("controller.")?;
                    return default_gain(self.built.config.controller.kind, field);
                }
            }
        }
        v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
    }

    /// Whether the scenario's law reads the controller gain `field` (`phi` only with the
    /// boundary layer).
    pub fn law_reads(&self, field: &str) -> bool {
        let c = &self.built.config.controller;
        if field == "phi"
            && c.switching.or(ControllerConfig::default_switching(c.kind))
                != Some(SwitchingKind::Sat)
        {
            return false;
        }
        default_gain(c.kind, field).is_some()
    }
}
