//! The on-robot processes: `furrow hw-io`, `estimator`, `reference`, `controller`, `logger`,
//! the live view's `viz` and the ROS 2 bridge's `ros2-bridge`.
//!
//! Each process runs one iceoryx2 node of the robot per node of `furrow_control::node` it hosts
//! (or the hardware), in receive → step → send; the control nodes alone or composed
//! ([`chain`]). Receivers block on the
//! channel's event service, never sleep-poll. Two clocks:
//! - lockstep: hw-io owns a simulated clock and advances the plant only when the command of the
//!   current period has arrived; the messages are then those of `furrow sim`, bit for bit;
//! - realtime: hw-io ticks on CLOCK_MONOTONIC absolute deadlines; the others react to each new
//!   message as soon as it is published.

pub mod chain;
pub mod hw_io;
pub mod logger;
pub mod node;
pub mod ros2_bridge;
pub mod viz;

pub use node::NodeOptions;
