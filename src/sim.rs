//! `furrow sim`: controller, reference, estimator and plant in one thread, lockstep, at full
//! speed, writing the MCAP log and the summary.

use anyhow::{Context, Result};
use std::io::{Seek, Write};
use std::path::Path;

use furrow_analysis::summary::Summary;
use furrow_hw_io::sim_hardware::SimHardware;
use furrow_runtime::config::{self, Config};
use furrow_runtime::geometry::Twist;
use furrow_runtime::node::{ControllerNode, EstimatorNode, ReferenceNode};

use crate::mcap_log::LogWriter;
use crate::record::{Recorder, Step};

/// `furrow sim CONFIG --out DIR [--set k=v]...`.
pub fn run_command(
    config_path: &Path,
    out: &Path,
    overrides: &[String],
    quiet: bool,
) -> Result<()> {
    let cfg = config::load(config_path, overrides)?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    let log_path = out.join("run.mcap");
    let log = LogWriter::create(&log_path, cfg.log.compress)?;
    let summary =
        simulate(&cfg, Some(log)).with_context(|| format!("{}", config_path.display()))?;
    let json = serde_json::to_string_pretty(&summary)? + "\n";
    let summary_path = out.join("summary.json");
    std::fs::write(&summary_path, json)
        .with_context(|| format!("cannot write {}", summary_path.display()))?;
    if !quiet {
        print_summary(&summary, out);
    }
    Ok(())
}

fn print_summary(s: &Summary, out: &Path) {
    println!(
        "{} on {} ({} timing): {:.1} s, {} steps",
        s.controller, s.reference, s.timing, s.duration_s, s.steps
    );
    println!(
        "  after {:.1} s: cross-track |e| p95 {:.4} m, max {:.4} m; position error max {:.4} m; heading p95 {:.4} rad",
        s.settle_s, s.cross_track_error_m.p95, s.cross_track_error_m.max, s.position_error_m.max, s.heading_error_rad.p95
    );
    println!(
        "  final x_e {:+.4} m, y_e {:+.4} m, theta_e {:+.4} rad; commands saturated {:.1} % of the time",
        s.final_error.x_e,
        s.final_error.y_e,
        s.final_error.theta_e,
        100.0 * s.command.saturated_fraction
    );
    println!(
        "  wrote {}/run.mcap and {}/summary.json",
        out.display(),
        out.display()
    );
}

/// The origin of simulated time: the config's epoch, in ns since the Unix epoch.
pub fn origin_ns(cfg: &Config) -> u64 {
    cfg.sim.epoch_unix_s.saturating_mul(1_000_000_000)
}

/// Runs the scenario, logging every message when `log` is given, and returns the summary
/// (true pose against the reference). The nodes are those of the multi-process runtime, chained
/// in one thread in the order the runtime's lockstep clock imposes.
pub fn simulate<W: Write + Seek>(cfg: &Config, log: Option<LogWriter<W>>) -> Result<Summary> {
    let origin = origin_ns(cfg);
    let mut hw = SimHardware::new(cfg, origin).map_err(anyhow::Error::msg)?;
    let mut estimator = EstimatorNode::new(cfg, origin).map_err(anyhow::Error::msg)?;
    let mut reference = ReferenceNode::new(cfg, origin).map_err(anyhow::Error::msg)?;
    let mut controller = ControllerNode::new(cfg, f64::INFINITY).map_err(anyhow::Error::msg)?;
    let mut rec = Recorder::start(cfg, log, origin, "lockstep")?;
    let result = (|| -> Result<()> {
        for _ in 0..cfg.steps() {
            let s = hw.sense();
            if let Some(w) = &s.wheels {
                estimator.on_wheels(w);
            }
            if let Some(g) = &s.gps {
                estimator.on_gps(g);
            }
            let pose = estimator.pose(&s.truth);
            let r = reference.step(&pose);
            let (error, command) = controller.step(&pose, &r, pose.publish_ns);
            rec.step(&Step {
                wheels: s.wheels,
                gps: s.gps,
                truth: Some(s.truth),
                pose,
                reference: r,
                error,
                command,
            })?;
            hw.actuate(Twist {
                v: command.v,
                omega: command.omega,
            });
        }
        Ok(())
    })();
    // Finish the log whatever happened, so what was written stays readable.
    let summary = rec.finish();
    result?;
    summary
}
