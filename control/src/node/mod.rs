//! The computation of each on-robot process, as pure message-in/message-out steps.
//!
//! `furrow sim` chains these nodes in one thread; the multi-process runtime runs each behind
//! iceoryx2 channels. Both call the same code on the same messages, so a lockstep multi-process
//! run reproduces the simulation bit for bit. Times come from the messages' nanosecond stamps,
//! as seconds since the run's origin: `t = (ns − origin_ns)·1e-9`.

pub mod controller;
pub mod estimator;
pub mod reference;

pub use controller::ControllerNode;
pub use estimator::EstimatorNode;
pub use reference::ReferenceNode;

/// Seconds since the run's origin of a stamp.
#[inline]
pub fn seconds(ns: u64, origin_ns: u64) -> f64 {
    ns.saturating_sub(origin_ns) as f64 * 1e-9
}
