//! `furrow replay`: a logged run re-run on the simulator, from its logged start, with the
//! logged config or any override, and compared with the log.
//!
//! The plant it runs on is the log's own `[plant]`/`[gps]` (a simulator's log: the true plant,
//! so a lockstep log replayed with its own config is reproduced message for message) or the one
//! [`identify`](crate::identify) finds in the log (a robot's log, or `--plant identified`). A
//! robot's log is replayed on the simulated hardware (`hw.kind = "sim"`) from the first logged
//! pose; a truncated log up to the period it ends at, and the result says so.
//!
//! Written to the output directory: the replay's `run.mcap` and `summary.json`; with the
//! identified plant `identification.json` and `plant.toml`; `replay.json` and `replay.md`
//! (fidelity: the logged and replayed cross-track statistics and how far apart, whether the
//! messages are identical); and `report/`, the report of both runs side by side (the table and
//! the overlaid plots of `furrow report`).

pub mod fidelity;

use crate::error::Error;
use crate::files::{write_json, write_text};
use crate::identify::{identify, Identification};
use crate::read::Log;
use crate::report::analyze::{analyze, AnalysisOptions};
use crate::report::write_report;
use fidelity::Fidelity;
use furrow_control::config::HwKind;
use furrow_control::msg::topic;
use furrow_control::Scenario;
use furrow_log::simulator::Simulator;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Which plant a replay runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantSource {
    /// The `[plant]` and `[gps]` of the logged config.
    Logged,
    /// The plant identified from the log.
    Identified,
}

impl PlantSource {
    /// `--plant` names.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "logged" => Some(PlantSource::Logged),
            "identified" => Some(PlantSource::Identified),
            _ => None,
        }
    }
}

/// What `furrow replay` was asked for.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    pub log: PathBuf,
    /// Overrides of the logged config (`key=value`), applied last.
    pub set: Vec<String>,
    pub out: PathBuf,
    /// `None`: the logged plant for a simulator's log, the identified one for a robot's.
    pub plant: Option<PlantSource>,
    /// Replays, each on the next seed from the logged one (1 to [`MAX_SEEDS`]): a robot's
    /// noise is not the simulator's, so its p95 is judged against the replays' mean.
    pub seeds: u64,
}

/// Most replays of one log.
pub const MAX_SEEDS: u64 = 100;

/// What a replay did (`replay.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Replay {
    pub log: String,
    pub plant: PlantSource,
    /// Every override applied to the logged config, in order.
    pub overrides: Vec<String>,
    /// Set when the log ends early: the replay stops where it does (s of the run).
    pub truncated_at_s: Option<f64>,
    pub fidelity: Fidelity,
    #[serde(skip)]
    pub identification: Option<Identification>,
}

/// Replays `opts.log` on `sim`. Everything that can be checked (the log, its config, the
/// overrides) is checked before the simulation starts.
pub fn replay(opts: &ReplayOptions, sim: &dyn Simulator) -> Result<Replay, Error> {
    if !(1..=MAX_SEEDS).contains(&opts.seeds) {
        return Err(Error::Usage(format!(
            "--seeds {}: replay on 1 to {MAX_SEEDS} seeds",
            opts.seeds
        )));
    }
    let logged = analyze(&opts.log, &AnalysisOptions::default(), None)?;
    let name = opts.log.display().to_string();
    let cfg = &logged.run.config;
    let from_sim = cfg.hw.kind == HwKind::Sim;
    let plant = opts.plant.unwrap_or(if from_sim {
        PlantSource::Logged
    } else {
        PlantSource::Identified
    });
    let mut overrides = Vec::new();
    let identification = match plant {
        PlantSource::Logged => None,
        PlantSource::Identified => {
            let id = identify(&logged.log, &logged.run)?;
            overrides.extend(id.overrides());
            Some(id)
        }
    };
    if !from_sim {
        overrides.extend(robot_overrides(&logged.log)?);
    }
    let truncated_at_s = logged.log.truncation.as_ref().map(|_| {
        let periods = logged.aligned.len() as f64;
        periods * cfg.sim.control_period_s
    });
    if let Some(d) = truncated_at_s {
        overrides.push(format!("sim.duration_s={d:?}"));
    }
    overrides.extend(opts.set.iter().cloned());
    let text = crate::run::config_text(&logged.log)?;
    let base = opts.log.parent().map(Path::to_path_buf).unwrap_or_default();
    let scenario = Scenario::from_str(text, &format!("the config of {name}"), &base, &overrides)
        .map_err(|e| Error::Usage(format!("cannot replay {name}: {e}")))?;
    std::fs::create_dir_all(&opts.out).map_err(|e| {
        Error::Output(format!(
            "cannot create the output directory {}: {e}",
            opts.out.display()
        ))
    })?;
    if let Some(id) = &identification {
        id.write(&opts.out)?;
    }
    let replay_log = opts.out.join("run.mcap");
    let summary = sim
        .simulate(&scenario, Some(&replay_log))
        .map_err(|e| Error::Output(format!("the replay of {name} failed: {e}")))?;
    write_json(&opts.out, "summary.json", &summary)?;
    // Like with like: a robot's log has only its estimate, so the replay is measured on its
    // estimate too.
    let measure = |log: &Path| {
        let on = AnalysisOptions {
            source: Some(logged.source),
            ..AnalysisOptions::default()
        };
        analyze(log, &on, None)
    };
    let replayed = measure(&replay_log)?;
    // Only a simulator's whole log, on its own plant and config, can be reproduced exactly.
    let own_config =
        plant == PlantSource::Logged && opts.set.is_empty() && from_sim && truncated_at_s.is_none();
    let mut fidelity = Fidelity::of(&logged, &replayed, own_config);
    if opts.seeds > 1 {
        let dir = opts.out.join("seeds");
        std::fs::create_dir_all(&dir)
            .map_err(|e| Error::Output(format!("cannot create {}: {e}", dir.display())))?;
        let mut p95 = vec![fidelity.replay.cross_track_p95_m];
        for k in 1..opts.seeds {
            let seed = scenario.config.sim.seed.wrapping_add(k);
            // The seed is read only when the simulation starts: the built scenario serves.
            let mut sc = scenario.clone();
            sc.config.sim.seed = seed;
            let log = dir.join(format!("run-{seed}.mcap"));
            sim.simulate(&sc, Some(&log)).map_err(|e| {
                Error::Output(format!("the replay of {name} on seed {seed} failed: {e}"))
            })?;
            let r = measure(&log)?;
            p95.push(r.tracking.all.cross_track_m.p95_abs);
        }
        fidelity.over_seeds(scenario.config.sim.seed, &p95);
    }
    let out = Replay {
        log: name,
        plant,
        overrides,
        truncated_at_s,
        fidelity,
        identification,
    };
    write_json(&opts.out, "replay.json", &out)?;
    write_text(&opts.out, "replay.md", &out.markdown())?;
    write_report(&opts.out.join("report"), &[logged, replayed])?;
    Ok(out)
}

/// What a robot's log needs to run on the simulator: the simulated hardware, and `[start]`
/// from the first logged pose (a robot's run starts wherever the robot stood).
pub fn robot_overrides(log: &Log) -> Result<Vec<String>, Error> {
    let t = topic::POSE;
    let name = log.path.display();
    let df = log.channel(t).ok_or_else(|| {
        Error::Log(format!(
            "{name}: no {t} channel to take the start pose from"
        ))
    })?;
    let first = |f: &str| -> Result<f64, Error> {
        crate::frame::f64s(df, t, f)?
            .first()
            .copied()
            .ok_or_else(|| Error::Log(format!("{name}: {t} is empty")))
    };
    Ok(vec![
        "hw.kind=\"sim\"".into(),
        format!("start.x_m={:?}", first("x")?),
        format!("start.y_m={:?}", first("y")?),
        format!("start.theta_deg={:?}", first("theta")?.to_degrees()),
    ])
}

impl Replay {
    /// `replay.md`: what was replayed and how close it came.
    pub fn markdown(&self) -> String {
        let f = &self.fidelity;
        let mut s = format!(
            "# Replay of {}\n\nPlant: {}. Overrides: {}.\n\n",
            self.log,
            match self.plant {
                PlantSource::Logged => "the logged config's",
                PlantSource::Identified => "identified from the log (plant.toml)",
            },
            if self.overrides.is_empty() {
                "none".to_string()
            } else {
                format!("`{}`", self.overrides.join("`, `"))
            }
        );
        if let Some(t) = self.truncated_at_s {
            s += &format!(
                "The log ends early (truncated); the replay stops where it does, at {t:.3} s.\n\n"
            );
        }
        s += &f.markdown();
        s
    }
}
