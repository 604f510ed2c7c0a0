//! The reference process's step: a pose in, the reference robot for that period out.

use super::seconds;
use std::sync::Arc;

use crate::error::Error;
use crate::geometry::Pose2;
use crate::msg::{PoseMsg, ReferenceMsg};
use crate::reference::{build_limited_generator, ReferenceGenerator};
use crate::scenario::Scenario;

/// Reference generator of one run.
pub struct ReferenceNode {
    gen: ReferenceGenerator,
    origin_ns: u64,
}

impl ReferenceNode {
    /// The scenario's reference on its path, slowed where the robot's wheel limits bind,
    /// with time counted from `origin_ns`.
    pub fn new(scenario: &Scenario, origin_ns: u64) -> Result<Self, Error> {
        Ok(ReferenceNode {
            gen: build_limited_generator(
                &scenario.config.reference,
                Arc::clone(&scenario.path),
                scenario.limits,
            )?,
            origin_ns,
        })
    }

    /// The generator (its path, for the log's path view).
    pub fn generator(&self) -> &ReferenceGenerator {
        &self.gen
    }

    /// The reference for the period of `pose`, stamped like it.
    pub fn step(&mut self, pose: &PoseMsg) -> ReferenceMsg {
        let t = seconds(pose.valid_ns, self.origin_ns);
        let r = self.gen.sample(
            t,
            Pose2 {
                x: pose.x,
                y: pose.y,
                theta: pose.theta,
            },
        );
        ReferenceMsg {
            seq: pose.seq,
            valid_ns: pose.valid_ns,
            publish_ns: pose.publish_ns,
            x: r.pose.x,
            y: r.pose.y,
            theta: r.pose.theta,
            v: r.v,
            omega: r.omega,
            s: r.s,
            curvature: r.curvature,
            robot_s: self.gen.robot_s(),
        }
    }
}
