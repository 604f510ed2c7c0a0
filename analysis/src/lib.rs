//! Furrow offline analysis: statistics of tracking error and the run summary.
//!
//! The same code computes the summary that `furrow sim` writes and the one a report computes
//! from a log, so the two agree to rounding.

pub mod stats;
pub mod summary;
