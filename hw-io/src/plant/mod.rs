//! The simulated differential-drive plant.
//!
//! - [`params`]: the physical parameters and their validation;
//! - [`motor`]: one wheel's first-order, acceleration-limited response, solved exactly;
//! - [`diff_drive`]: wheel mapping, slip, side slip and exact pose integration.

pub mod diff_drive;
pub mod motor;
pub mod params;

pub use diff_drive::{DiffDrivePlant, WheelPair};
pub use params::PlantParams;
