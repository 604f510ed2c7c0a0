//! The reference process's step: a pose in, the reference robot for that period out.

use super::seconds;
use std::sync::Arc;

use crate::error::Error;
use crate::geometry::Pose2;
use crate::msg::{segment, PoseMsg, ReferenceMsg};
use crate::reference::{build_limited_generator, ReferenceGenerator};
use crate::route::SegmentKind;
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
            segment: self.segment(),
        }
    }

    /// What the reference follows now ([`segment`]).
    fn segment(&self) -> u32 {
        if self.gen.pivoting() {
            return segment::PIVOT;
        }
        match self.gen.path().stretch(self.gen.robot_s()) {
            None => segment::PATH,
            Some(SegmentKind::Pass) => segment::PASS,
            Some(SegmentKind::Headland) => segment::HEADLAND,
            Some(SegmentKind::Turn(_)) => segment::TURN,
            Some(SegmentKind::Bypass) => segment::BYPASS,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Stamped;

    /// A non-finite pose (a corrupt message) never makes the reference non-finite: the
    /// projection keeps its last value, and time timing goes on by the clock.
    #[test]
    fn a_non_finite_pose_leaves_the_reference_finite() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../configs/field-circle-7m.toml"
        ))
        .unwrap();
        for timing in ["time", "path"] {
            let t = format!("reference.timing={timing}");
            let s = Scenario::from_str(&text, "field", std::path::Path::new("."), &[t]).unwrap();
            let mut node = ReferenceNode::new(&s, 0).unwrap();
            let mut last_s = None;
            for k in 0..300u64 {
                let ns = k * 10_000_000;
                let good = PoseMsg {
                    valid_ns: ns,
                    x: 7.1,
                    theta: 1.6,
                    ..Default::default()
                };
                let pose = match k % 3 {
                    1 => PoseMsg {
                        x: f64::NAN,
                        ..good
                    },
                    2 => PoseMsg {
                        y: f64::INFINITY,
                        theta: f64::NAN,
                        ..good
                    },
                    _ => good,
                };
                let r = node.step(&pose);
                assert!(r.is_finite(), "{timing} period {k}: {r:?}");
                if timing == "path" && k % 3 != 0 {
                    assert_eq!(Some(r.s), last_s, "path timing holds the projection");
                }
                last_s = Some(r.s);
            }
        }
    }
}
