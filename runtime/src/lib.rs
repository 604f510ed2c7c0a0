//! Furrow's on-robot stack: the processes that run a robot and how they talk.
//!
//! - [`ipc`]: typed iceoryx2 channels (`#[repr(C)]` messages in shared memory, an event
//!   service to wake the receiver); [`wakeup`]: block, or block then spin, for a periodic
//!   input;
//! - [`clock`]: the run's clocks (simulated in lockstep, CLOCK_MONOTONIC deadlines in real
//!   time); [`realtime`]: timer slack, CPU pinning, SCHED_FIFO and mlockall, each degrading with
//!   a warning where refused;
//! - [`recycling_alloc`]: the global allocator that keeps the loops off the system heap;
//! - [`process`]: one module per process loop (hw-io, estimator, reference, controller,
//!   logger), each wrapping a node of `furrow_control::node` (or the hardware) in receive →
//!   step → send;
//! - [`launcher`]: `furrow run`: spawn, supervise, restart, shut down; [`resume`]: the pose a
//!   restarted estimator takes over;
//! - [`sim`]: `furrow sim`: the same nodes chained in one thread, lockstep, at full speed.
//!
//! What it may not depend on: tables or analysis (no polars); it links `furrow-control` (with
//! the messages' iceoryx2 derive), `furrow-log` and `furrow-hw-io`.

pub mod clock;
pub mod error;
pub mod ipc;
pub mod launcher;
pub mod process;
pub mod realtime;
pub mod recycling_alloc;
pub mod resume;
pub mod sim;
pub mod uds;
pub mod wakeup;

pub use error::{Error, Result};
