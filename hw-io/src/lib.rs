//! Furrow's hardware side: what hw-io drives, simulated or real.
//!
//! - [`hardware`]: the [`Hardware`] trait the hw-io loop runs on; [`sim_hardware`] and
//!   [`serial_hardware`] implement it;
//! - [`plant`]: a differential-drive robot (eq. 2 of Xue, Dong & Yan 2018) with what the paper
//!   leaves out and a field has: wheel speed and acceleration limits, first-order motor lag,
//!   longitudinal wheel slip and side slip in turns, all integrated exactly per substep;
//! - [`sensors`]: an RTK GPS receiver (rate, noise, latency, outages) and quantised wheel
//!   encoders, sampling the plant's true state;
//! - [`nmea`]: NMEA 0183 parsing and writing; [`motor`]: the ODrive ASCII protocol;
//!   [`serial`]: serial, TCP and UDP links that reopen with backoff;
//! - [`emulator`]: the simulated robot behind pseudo-terminals that speak NMEA and the motor
//!   protocol (`furrow emulate`).
//!
//! What it may not depend on: of Furrow's crates only `furrow-control`; no IPC (iceoryx2), no
//! log format. The simulated side is deterministic: no wall clock, and the only randomness is a
//! [`furrow_control::rng::Rng`] passed in by the caller, drawn from in a fixed order, so a seed
//! reproduces a run bit for bit. The per-step functions do not allocate and never panic; all
//! parameters are validated by the constructors, which return an [`Error`] naming the field
//! and the fix.
//!
//! ```
//! use furrow_hw_io::plant::{DiffDrivePlant, PlantParams};
//! use furrow_hw_io::sensors::gps::{GpsParams, GpsSensor};
//! use furrow_control::geometry::{Pose2, Twist};
//! use furrow_control::rng::Rng;
//!
//! let mut plant = DiffDrivePlant::new(PlantParams::ideal(0.5, 0.1), Pose2::default()).unwrap();
//! let mut gps = GpsSensor::new(GpsParams::ideal(5.0)).unwrap();
//! let mut rng = Rng::new(1);
//! let mut fixes = 0;
//! for k in 1..=100 {
//!     plant.step(Twist { v: 1.0, omega: 0.0 }, 0.01);
//!     if gps.tick(k as f64 * 0.01, plant.pose(), &mut rng).is_some() {
//!         fixes += 1;
//!     }
//! }
//! assert!((plant.pose().x - 1.0).abs() < 1e-12);
//! assert_eq!(fixes, 5); // epochs 0.2, 0.4, …, 1.0 s
//! ```

// `!(x > 0.0)` and `x.max(a).min(b)` are used on purpose: unlike `x <= 0.0` and `clamp` they
// treat NaN as out of range (or pass it through) instead of panicking.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::manual_clamp)]

pub mod emulator;
pub mod error;
pub mod field;
pub mod from_config;
pub mod hardware;
pub mod motor;
pub mod nmea;
pub mod plant;
pub mod sensors;
pub mod seqlock;
pub mod serial;
pub mod serial_hardware;
pub mod sim_hardware;

pub use error::Error;
pub use hardware::{Hardware, Sensed};
