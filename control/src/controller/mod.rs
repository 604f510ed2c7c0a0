//! Path-following controllers behind one interface.
//!
//! Each controller is pure and allocation-free: `step` maps the current tracking situation to
//! a velocity command, with no IPC, clock or I/O, so it is tested without any plumbing.
//! Actuator limits are applied afterwards ([`crate::kinematics::Limits`]); each law says which
//! part of its command the limits give up first ([`Controller::limit_priority`]).
//! [`AnyController::from_config`] builds the law a scenario's `[controller]` asks for.

mod from_config;
pub mod kanayama;
pub mod pivot;
pub mod pure_pursuit;
pub mod smc;
pub mod smc_adaptive;
pub mod stanley;
pub mod switching;
pub mod xue2018;

use crate::geometry::{Pose2, RefPoint, TrackingError, Twist};
use crate::kinematics::Priority;
use crate::reference::Path;

pub use from_config::default_gain;
pub use kanayama::Kanayama;
pub use pure_pursuit::PurePursuit;
pub use smc::Smc;
pub use smc_adaptive::SmcAdaptive;
pub use stanley::Stanley;
pub use switching::Switching;
pub use xue2018::Xue2018;

/// What a controller sees each control period.
#[derive(Clone, Copy)]
pub struct ControlInput<'a> {
    /// The robot's (estimated) pose.
    pub pose: Pose2,
    /// The reference robot (eq. 3).
    pub reference: RefPoint,
    /// Eq. (5) between `pose` and `reference.pose`.
    pub error: TrackingError,
    /// The path, for controllers that look ahead along it.
    pub path: &'a dyn Path,
    /// Arc length of the robot's projection on the path.
    pub path_s: f64,
    /// Signed distance from the path, positive when the robot is left of it (m).
    pub cross_track: f64,
    /// Control period (s).
    pub dt: f64,
    /// Track width `b` (m), for laws that map to wheel speeds themselves.
    pub track_width: f64,
    /// The estimator's slip; zero when it estimates none.
    pub slip: SlipEstimate,
}

/// Slip as the estimator reports it (`PoseMsg::slip_left`, …).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlipEstimate {
    /// Longitudinal slip of each wheel: `v_ground = (1 − s)·v_wheel`.
    pub left: f64,
    pub right: f64,
    /// Side-slip gain `k_β` (rad per m/s² of lateral acceleration): the velocity points
    /// `β = −k_β·|v|·ω` off the heading.
    pub side_slip_gain: f64,
}

/// A path-following control law.
pub trait Controller {
    /// One control period: the requested `(v, ω)` before actuator limits.
    fn step(&mut self, input: &ControlInput<'_>) -> Twist;

    /// What the wheel limits keep when the command does not fit. A law with an along-track
    /// term (`k·x_e` in `v`) answers [`Priority::YawRate`]: its `v` acts on `ẋ_e` alone, so
    /// the schedule is given up before the path — unless it saturates all the time, as the
    /// paper's law does, which would then never get going. A law that commands a curvature
    /// keeps the default, [`Priority::Curvature`].
    fn limit_priority(&self) -> Priority {
        Priority::Curvature
    }
}

/// The controllers of a config, dispatched without allocation or dynamic dispatch.
#[derive(Debug, Clone)]
pub enum AnyController {
    Xue2018(Xue2018),
    Smc(Smc),
    SmcAdaptive(SmcAdaptive),
    Kanayama(Kanayama),
    PurePursuit(PurePursuit),
    Stanley(Stanley),
}

impl Controller for AnyController {
    #[inline]
    fn step(&mut self, input: &ControlInput<'_>) -> Twist {
        match self {
            AnyController::Xue2018(c) => c.step(input),
            AnyController::Smc(c) => c.step(input),
            AnyController::SmcAdaptive(c) => c.step(input),
            AnyController::Kanayama(c) => c.step(input),
            AnyController::PurePursuit(c) => c.step(input),
            AnyController::Stanley(c) => c.step(input),
        }
    }

    #[inline]
    fn limit_priority(&self) -> Priority {
        match self {
            AnyController::Xue2018(c) => c.limit_priority(),
            AnyController::Smc(c) => c.limit_priority(),
            AnyController::SmcAdaptive(c) => c.limit_priority(),
            AnyController::Kanayama(c) => c.limit_priority(),
            AnyController::PurePursuit(c) => c.limit_priority(),
            AnyController::Stanley(c) => c.limit_priority(),
        }
    }
}

#[cfg(test)]
pub(crate) mod testutil {
    //! Closed-loop simulation of the ideal kinematic model for controller tests, independent of
    //! the plant crate: eq. (2) integrated exactly per step.
    use super::*;
    use crate::kinematics::tracking_error;
    use crate::reference::{cross_track, Path};

    /// A straight path along the x axis, written here so controller tests do not depend on the
    /// reference module's implementation.
    pub struct XAxis;
    impl Path for XAxis {
        fn length(&self) -> f64 {
            1e9
        }
        fn is_closed(&self) -> bool {
            false
        }
        fn at(&self, s: f64) -> crate::geometry::PathPoint {
            crate::geometry::PathPoint {
                x: s,
                y: 0.0,
                heading: 0.0,
                curvature: 0.0,
            }
        }
        fn project(&self, x: f64, _y: f64, _hint: Option<f64>) -> f64 {
            x
        }
    }

    /// Drives `ctrl` along the x axis with a reference moving at `speed` (time timing), from
    /// `start`, for `steps` of `dt`. Returns the final tracking error.
    pub fn run_on_x_axis(
        ctrl: &mut dyn Controller,
        start: Pose2,
        speed: f64,
        dt: f64,
        steps: usize,
    ) -> TrackingError {
        let path = XAxis;
        let mut pose = start;
        let mut e = TrackingError::default();
        for k in 0..steps {
            let t = k as f64 * dt;
            let reference = RefPoint {
                pose: Pose2 {
                    x: speed * t,
                    y: 0.0,
                    theta: 0.0,
                },
                v: speed,
                omega: 0.0,
                s: speed * t,
                curvature: 0.0,
            };
            e = tracking_error(pose, reference.pose);
            let s = path.project(pose.x, pose.y, None);
            let input = ControlInput {
                pose,
                reference,
                error: e,
                path: &path,
                path_s: s,
                cross_track: cross_track(&path, pose.x, pose.y, s),
                dt,
                track_width: 0.5,
                slip: SlipEstimate::default(),
            };
            let Twist { v, omega } = ctrl.step(&input);
            let th = pose.theta;
            if (omega * dt).abs() > 1e-12 {
                pose.x += v / omega * ((th + omega * dt).sin() - th.sin());
                pose.y -= v / omega * ((th + omega * dt).cos() - th.cos());
            } else {
                pose.x += v * dt * th.cos();
                pose.y += v * dt * th.sin();
            }
            pose.theta = th + omega * dt;
        }
        e
    }
}
