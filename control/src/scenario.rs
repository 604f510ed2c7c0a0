//! A scenario ready to run: the validated config with its path, control law and limits built
//! once, so every node and the log share the same ones.

use std::path::Path as FsPath;
use std::sync::Arc;

use crate::config::{self, Config};
use crate::controller::AnyController;
use crate::error::Error;
use crate::kinematics::Limits;
use crate::reference::{build_scenario_path, Path};

/// A validated scenario and what it describes.
///
/// ```
/// use furrow_control::Scenario;
/// let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
/// let s = Scenario::load(&root.join("configs/paper-circle.toml"), &[]).unwrap();
/// assert_eq!(s.config.controller.kind.name(), "xue2018");
/// // The paper's circle as Furrow reads it: radius v_r/ω_r = 0.5 m.
/// assert!((s.path.length() - std::f64::consts::PI).abs() < 1e-12);
/// let e = Scenario::load(&root.join("configs/paper-circle.toml"), &["reference.radius_m=-1".into()])
///     .unwrap_err();
/// assert!(e.to_string().contains("circle radius must be"), "{e}");
/// ```
#[derive(Clone)]
pub struct Scenario {
    /// The resolved, validated config (waypoint files inlined).
    pub config: Config,
    /// The reference path of `[reference]`.
    pub path: Arc<dyn Path>,
    /// The control law of `[controller]`, with its defaults filled in.
    pub law: AnyController,
    /// The robot's actuator limits.
    pub limits: Limits,
}

impl std::fmt::Debug for Scenario {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scenario")
            .field("config", &self.config)
            .field("path_length", &self.path.length())
            .field("law", &self.law)
            .field("limits", &self.limits)
            .finish()
    }
}

impl Scenario {
    /// Loads, validates and builds the scenario in `path` with `overrides` (`key=value`).
    pub fn load(path: &FsPath, overrides: &[String]) -> Result<Self, Error> {
        let origin = path.display().to_string();
        Self::build(config::load(path, overrides)?, &origin)
    }

    /// As [`Scenario::load`], from text; `origin` names it in errors, `base_dir` resolves
    /// relative files.
    pub fn from_str(
        text: &str,
        origin: &str,
        base_dir: &FsPath,
        overrides: &[String],
    ) -> Result<Self, Error> {
        Self::build(config::from_str(text, origin, base_dir, overrides)?, origin)
    }

    /// As [`Scenario::build`], reusing this scenario's path when `config` describes the same
    /// one (the same `[reference]`, `[field]` and `[robot]`, all the path is built from): a
    /// tuning runs thousands of gains on one path, and building a spline or a field plan costs
    /// more than simulating it.
    pub fn with_config(&self, config: Config, origin: &str) -> Result<Self, Error> {
        let c = &self.config;
        if config.reference != c.reference || config.field != c.field || config.robot != c.robot {
            return Self::build(config, origin);
        }
        let err = |e: Error| e.within(origin);
        Ok(Scenario {
            law: AnyController::from_config(&config.controller).map_err(err)?,
            limits: Limits::of(&config.robot),
            path: Arc::clone(&self.path),
            config,
        })
    }

    /// Builds the path and the law of a validated config; errors are reported as from
    /// `origin`.
    pub fn build(config: Config, origin: &str) -> Result<Self, Error> {
        let err = |e: Error| e.within(origin);
        let law = AnyController::from_config(&config.controller).map_err(err)?;
        let path = build_scenario_path(&config).map_err(err)?;
        let limits = Limits::of(&config.robot);
        Ok(Scenario {
            config,
            path,
            law,
            limits,
        })
    }
}
