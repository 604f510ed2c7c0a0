//! The simulator's floor: the arithmetic of a step, as the sum of its stages — plant and
//! sensors, estimator, reference, controller — each timed alone on the inputs of a real run.
//!
//! A run of `sim::simulate_with` records every period's messages; each stage then runs again
//! by itself over the same sequence (the plant driven by the run's commands, the estimator fed
//! its sensor messages, the reference its poses, the controller its poses and references), so
//! it takes the same branches and does the same work as inside the simulation, without the
//! loop around it, the summary's samples or any other stage in the caches. Each stage's best
//! of three passes is kept; the floor is their sum per step.

use std::hint::black_box;
use std::time::Instant;

use furrow_control::geometry::Twist;
use furrow_control::node::{ControllerNode, EstimatorNode, ReferenceNode};
use furrow_control::Scenario;
use furrow_hw_io::sim_hardware::SimHardware;
use furrow_hw_io::Hardware;
use furrow_log::{LogWriter, Step};
use serde::Serialize;

use crate::error::{failed, Result};

const PASSES: usize = 3;

/// ns per step of each stage and their sum.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Floor {
    pub steps: u64,
    pub plant_ns: f64,
    pub estimator_ns: f64,
    pub reference_ns: f64,
    pub controller_ns: f64,
    pub total_ns: f64,
}

/// The best of [`PASSES`] runs of `pass` over `steps` steps, in ns per step; `pass` times its
/// loop alone (not the making of its node).
fn best(steps: usize, mut pass: impl FnMut() -> Result<std::time::Duration>) -> Result<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..PASSES {
        best = best.min(pass()?.as_secs_f64() * 1e9 / steps as f64);
    }
    Ok(best)
}

/// The floor of `scenario` over its steps.
pub fn measure(scenario: &Scenario) -> Result<Floor> {
    let cfg = &scenario.config;
    let origin = cfg.sim.origin_ns();
    let mut run: Vec<Step> = Vec::with_capacity(cfg.steps() as usize);
    furrow_runtime::sim::simulate_with(scenario, None::<LogWriter<std::fs::File>>, |s| {
        run.push(*s)
    })?;
    let n = run.len();
    if n == 0 {
        return Err(failed!("the scenario has no step"));
    }
    let plant_ns = best(n, || {
        let mut hw = SimHardware::new(scenario, origin)?;
        let t = Instant::now();
        for s in &run {
            black_box(hw.sense(hw.now_ns()));
            let c = &s.command;
            hw.actuate(
                Twist {
                    v: c.v,
                    omega: c.omega,
                },
                false,
            );
        }
        Ok(t.elapsed())
    })?;
    let estimator_ns = best(n, || {
        let mut est = EstimatorNode::new(cfg, origin)?;
        let t = Instant::now();
        for s in &run {
            if let Some(w) = &s.wheels {
                est.on_wheels(w);
            }
            if let Some(g) = &s.gps {
                est.on_gps(g);
            }
            if let Some(t) = &s.truth {
                black_box(est.pose(t));
            }
        }
        Ok(t.elapsed())
    })?;
    let reference_ns = best(n, || {
        let mut r = ReferenceNode::new(scenario, origin)?;
        let t = Instant::now();
        for s in &run {
            black_box(r.step(&s.pose));
        }
        Ok(t.elapsed())
    })?;
    let controller_ns = best(n, || {
        let mut c = ControllerNode::new(scenario, f64::INFINITY);
        let t = Instant::now();
        for s in &run {
            black_box(c.step(&s.pose, &s.reference, s.pose.publish_ns));
        }
        Ok(t.elapsed())
    })?;
    Ok(Floor {
        steps: n as u64,
        plant_ns,
        estimator_ns,
        reference_ns,
        controller_ns,
        total_ns: plant_ns + estimator_ns + reference_ns + controller_ns,
    })
}
