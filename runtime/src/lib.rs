//! Furrow runtime: the pieces every Furrow process links.
//!
//! - [`msg`]: the fixed-size `#[repr(C)]` messages exchanged over iceoryx2 and logged to MCAP;
//! - [`angle`], [`geometry`], [`kinematics`]: eq. (2) and (5) of Xue, Dong & Yan (2018), the
//!   differential-drive wheel mapping and actuator limits;
//! - [`reference`]: paths and reference generators consistent with eq. (3);
//! - [`controller`]: the paper's law and better ones behind one interface;
//! - [`config`]: the TOML scenario, validated with errors that name file, field and fix.

pub mod angle;
pub mod config;
pub mod controller;
pub mod ekf;
pub mod estimator;
pub mod geodesy;
pub mod geometry;
pub mod hw_config;
pub mod ipc;
pub mod kinematics;
pub mod msg;
pub mod node;
pub mod recycling_alloc;
pub mod reference;
pub mod rng;
pub mod wakeup;
pub mod watchdog;
