//! The on-robot processes: `furrow hw-io`, `estimator`, `reference`, `controller`, `logger`.
//!
//! Each process is one iceoryx2 node of the robot, wrapping one node of
//! `furrow_control::node` (or the hardware) in receive → step → send. Receivers block on the
//! channel's event service, never sleep-poll. Two clocks:
//! - lockstep: hw-io owns a simulated clock and advances the plant only when the command of the
//!   current period has arrived; the messages are then those of `furrow sim`, bit for bit;
//! - realtime: hw-io ticks on CLOCK_MONOTONIC absolute deadlines; the others react to each new
//!   message as soon as it is published.

pub mod controller;
pub mod estimator;
pub mod hw_io;
pub mod logger;
pub mod node;
pub mod reference;

pub use node::NodeOptions;
