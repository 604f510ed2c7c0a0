//! `furrow sim`: controller, reference, estimator and plant in one thread, lockstep, at full
//! speed, writing the MCAP log and the summary. The nodes are those of the processes, chained
//! in the order the lockstep clock imposes, so the log is the multi-process run's, bit for bit.

use std::io::{Seek, Write};
use std::path::PathBuf;

use furrow_control::clock::ClockMode;
use furrow_control::geometry::Twist;
use furrow_control::node::{ControllerNode, EstimatorNode, ReferenceNode};
use furrow_control::Scenario;
use furrow_hw_io::sim_hardware::SimHardware;
use furrow_hw_io::Hardware;
use furrow_log::summary::RunSummary;
use furrow_log::{LogWriter, Recorder, Step};

use crate::error::{Error, Result};

/// What `furrow sim` runs.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// The scenario (TOML).
    pub config: PathBuf,
    /// Output directory (created if missing) for run.mcap and summary.json.
    pub out: PathBuf,
    /// Overrides of config fields (`key=value`).
    pub set: Vec<String>,
}

/// Runs `opts.config`, writes `out/run.mcap` and `out/summary.json`, returns the summary.
pub fn run(opts: &SimOptions) -> Result<RunSummary> {
    let scenario = Scenario::load(&opts.config, &opts.set)?;
    std::fs::create_dir_all(&opts.out).map_err(Error::os(format!(
        "cannot create the output directory {}",
        opts.out.display()
    )))?;
    let log = LogWriter::create(&opts.out.join("run.mcap"), scenario.config.log.compress)?;
    let summary = RunSummary::new(
        simulate(&scenario, Some(log)).map_err(|e| e.within(opts.config.display().to_string()))?,
    );
    summary.write(&opts.out.join("summary.json"))?;
    Ok(summary)
}

/// The in-process lockstep simulation as the simulator replay and tuning run on.
pub struct InProcess;

impl furrow_log::simulator::Simulator for InProcess {
    fn simulate(
        &self,
        scenario: &Scenario,
        log: Option<&std::path::Path>,
    ) -> std::result::Result<furrow_log::summary::TrackingSummary, String> {
        let writer = log
            .map(|p| LogWriter::create(p, scenario.config.log.compress))
            .transpose()
            .map_err(|e| e.to_string())?;
        simulate(scenario, writer).map_err(|e| e.to_string())
    }
}

/// Runs the scenario, logging every message when `log` is given, and returns the tracking
/// summary (true pose against the reference).
pub fn simulate<W: Write + Seek>(
    scenario: &Scenario,
    log: Option<LogWriter<W>>,
) -> Result<furrow_log::summary::TrackingSummary> {
    simulate_with(scenario, log, |_| {})
}

/// As [`simulate`], handing every period's messages to `observe` as they are logged (for
/// tests and tools that judge a run period by period).
pub fn simulate_with<W: Write + Seek>(
    scenario: &Scenario,
    log: Option<LogWriter<W>>,
    mut observe: impl FnMut(&Step),
) -> Result<furrow_log::summary::TrackingSummary> {
    let cfg = &scenario.config;
    let origin = cfg.sim.origin_ns();
    let mut hw = SimHardware::new(scenario, origin)?;
    let mut estimator = EstimatorNode::new(cfg, origin)?;
    let mut reference = ReferenceNode::new(scenario, origin)?;
    let mut controller = ControllerNode::new(scenario, f64::INFINITY);
    let mut rec = Recorder::start(scenario, log, origin, ClockMode::Lockstep)?;
    let result = (|| -> Result<()> {
        for _ in 0..cfg.steps() {
            let s = hw.sense(hw.now_ns());
            if let Some(w) = &s.wheels {
                estimator.on_wheels(w);
            }
            if let Some(g) = &s.gps {
                estimator.on_gps(g);
            }
            let Some(truth) = s.truth else {
                return Err(Error::Run(
                    "the simulated hardware reported no true pose".into(),
                ));
            };
            let pose = estimator.pose(&truth);
            let r = reference.step(&pose);
            let (error, command) = controller.step(&pose, &r, pose.publish_ns);
            let step = Step {
                wheels: s.wheels,
                gps: s.gps,
                truth: s.truth,
                pose,
                reference: r,
                error,
                command,
            };
            rec.step(&step)?;
            for m in controller.take_applied() {
                rec.params(&m)?;
            }
            observe(&step);
            hw.actuate(
                Twist {
                    v: command.v,
                    omega: command.omega,
                },
                false,
            );
        }
        Ok(())
    })();
    // Finish the log whatever happened, so what was written stays readable.
    let summary = rec.finish();
    result?;
    Ok(summary?)
}
