//! The on-robot processes (`furrow hw-io`, `estimator`, `reference`, `controller`, `logger`)
//! and the launcher (`furrow run`).
//!
//! Each process is one iceoryx2 node of the robot, wrapping one node of
//! `furrow_runtime::node` (or the simulated hardware) in receive → step → send. Receivers block
//! on the channel's event service, never sleep-poll. Two clocks:
//! - lockstep: hw-io owns a simulated clock and advances the plant only when the command of the
//!   current period has arrived; the messages are then those of `furrow sim`, bit for bit;
//! - realtime: hw-io ticks on CLOCK_MONOTONIC absolute deadlines; the others react to each new
//!   message as soon as it is published.

pub mod clock;
pub mod common;
pub mod controller;
pub mod estimator;
pub mod hw_io;
pub mod launcher;
pub mod logger;
pub mod reference;
