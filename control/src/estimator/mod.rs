//! Pose estimators that run at the control rate: wheel odometry predicts, GPS fixes correct.
//!
//! - [`gps_odometry`]: a complementary filter with fixed gains;
//! - [`ekf`]: an extended Kalman filter with gated updates at the fix's epoch.

pub mod ekf;
pub mod gps_odometry;

pub use ekf::{Ekf, EkfParams};
pub use gps_odometry::GpsOdometry;
