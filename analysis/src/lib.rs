//! Furrow offline analysis: MCAP logs to polars tables, tracking metrics, slip and error fits,
//! and reproducible reports.
//!
//! - [`read`]: MCAP → one `DataFrame` per channel, decoded from the schemas in the file;
//! - [`run`]: the config stored in the log, the path rebuilt from it, the clock;
//! - [`events`]: the scripted field events (`/events`) as time spans;
//! - [`export`]: a log as a rosbag2 bag of standard ROS 2 messages;
//! - [`metrics`]: pose against path: cross-track, along-track, heading, position error;
//! - [`fits`]: slip, kinematic calibration, error distribution (faer least squares);
//! - [`identify`]: the plant a log was driven on (slip, track, motor lag, GNSS noise), as a
//!   config fragment;
//! - [`replay`]: a log re-run on a simulator (`furrow_log::simulator`), on its own or the
//!   identified plant, compared with the log;
//! - [`tune`]: CMA-ES over gains on the simulator, checked on held-out seeds;
//! - [`report`]: one log analysed ([`report::analyze`]) and the report files; the run summary
//!   is recomputed from the log by `furrow_log::summary`, the code `furrow sim` uses, so the two
//!   agree to rounding.
//!
//! What it may not depend on: iceoryx2 or anything on the robot's side but the messages, the
//! scenario (`furrow-control`) and the log contract (`furrow-log`).

// `!(x > 0.0)` is used on purpose throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod error;
pub mod events;
pub mod export;
pub mod files;
pub mod fits;
pub mod frame;
pub mod identify;
pub mod metrics;
pub mod read;
pub mod replay;
pub mod report;
pub mod run;
pub mod tune;

pub use error::Error;
