//! Sensor models sampling the plant's true state at their own epochs.
//!
//! - [`gps`]: RTK GPS fixes with noise, latency and outages;
//! - [`encoder`]: quantised wheel encoders and the speeds odometry derives from them;
//! - [`gyro`]: a yaw-rate gyro with bias, bias walk and white noise.
//!
//! GPS and encoders are driven by `tick(t, …)` once per control step with the true state at `t`; they find
//! the epochs (multiples of their period) that fell in `(t_prev, t]` and interpolate the true
//! state linearly between the two ticks, so a sensor whose rate does not divide the control
//! rate still samples at its own epochs. The gyro is read with each encoder sample.

pub mod encoder;
mod epoch;
pub mod gps;
pub mod gyro;
