//! Furrow's control code: everything a path-following robot computes, and nothing else.
//!
//! - [`msg`]: the fixed-size `#[repr(C)]` messages every process exchanges and logs, and the
//!   [`msg::Process`] identity;
//! - [`angle`], [`geometry`], [`kinematics`]: eq. (2) and (5) of Xue, Dong & Yan (2018), the
//!   differential-drive wheel mapping and actuator limits; [`motor`]: a wheel's lagged,
//!   acceleration-limited response; [`geodesy`]: WGS84 ↔ local ENU;
//! - [`reference`](mod@reference): paths and the reference robot, consistent with eq. (3);
//! - [`controller`]: the paper's law as printed and better ones behind one interface;
//! - [`estimator`]: the complementary GPS/odometry filter and the EKF;
//! - [`watchdog`]: the command watchdog's logic (stale or non-finite commands stop the wheels);
//! - [`node`]: each on-robot process's computation, message in, message out;
//! - [`config`]: the TOML scenario as plain data that validates itself; [`scenario`]: a
//!   validated config with its path, law and limits built once;
//! - [`field_events`]: the scripted field conditions (`[[events]]`) in effect at a time and
//!   place, for the simulator and its log;
//! - [`rng`]: the seeded generator every simulated noise draws from; [`clock`]: which clock a
//!   run is on.
//!
//! What it may not depend on: no other crate of Furrow's, and no I/O (no IPC, no serial port,
//! no log format) beyond reading a scenario file. The control code is pure and allocation-free
//! in its per-period steps, so it is tested without any plumbing. The `iceoryx2` feature adds
//! the shared-memory derive to the messages (only the runtime turns it on); `foxglove` adds
//! their protobuf encoding (the log turns it on).

// `!(x > 0.0)` is used on purpose throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod angle;
pub mod clock;
pub mod config;
pub mod controller;
pub mod error;
pub mod estimator;
pub mod field_events;
#[cfg(any(test, feature = "fuzz"))]
pub mod fuzz;
pub mod geodesy;
pub mod geometry;
pub mod kinematics;
pub mod motor;
pub mod msg;
pub mod node;
pub mod params;
pub mod reference;
pub mod rng;
pub mod route;
pub mod scenario;
pub mod teleop;
pub mod watchdog;

pub use error::Error;
pub use scenario::Scenario;
