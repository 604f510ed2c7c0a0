//! Furrow offline analysis: MCAP logs to polars tables, tracking metrics, slip and error fits,
//! and reproducible reports.
//!
//! - [`read`]: MCAP → one `DataFrame` per channel, decoded from the schemas in the file;
//! - [`run`]: the config stored in the log, the path rebuilt from it, the clock;
//! - [`metrics`]: pose against path: cross-track, along-track, heading, position error;
//! - [`fits`]: slip, kinematic calibration, error distribution (faer least squares);
//! - [`stats`], [`summary`]: statistics and the run summary `furrow sim` also writes: the same
//!   code computes the summary of the simulation and of its log, so the two agree to rounding.

// `!(x > 0.0)` is used on purpose throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod fits;
pub mod frame;
pub mod metrics;
pub mod read;
pub mod report;
pub mod run;
pub mod stats;
pub mod summary;

/// Re-exported for the `furrow report` progress bar, so the binary needs no direct dependency.
pub use indicatif;
