//! The simulated differential-drive plant.
//!
//! - [`params`]: the physical parameters and their validation;
//! - [`diff_drive`]: wheel mapping, slip, side slip and exact pose integration.

pub mod diff_drive;
pub mod params;

pub use diff_drive::{DiffDrivePlant, WheelPair};
pub use params::PlantParams;
