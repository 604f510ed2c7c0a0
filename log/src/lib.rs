//! Furrow's log contract, shared by the writer on the robot and the reader offline.
//!
//! - [`writer`]: the MCAP writer: every channel protobuf with its `FileDescriptorSet`
//!   embedded, so Foxglove, the `mcap` CLI and the MCAP libraries decode a log without
//!   Furrow's code; [`schema`] moves the derived schemas into the `furrow` package;
//! - [`views`]: Foxglove's well-known schemas for the 3D and Map panels;
//! - [`records`]: the names of the metadata records and their keys;
//! - [`ros2`]: the messages as ROS 2 types, their definitions and their CDR encoding;
//! - [`recorder`]: what one control period writes, the same for `furrow sim` and the logger;
//! - [`summary`]: the typed run summary (`summary.json`: tracking, latency, CPU), written by
//!   one function; [`stats`]: its statistics and the one percentile definition (linear
//!   interpolation, numpy's default) that the sim, the logger, the report and the benches use;
//! - [`simulator`]: a scenario run to its summary (and log), the interface replay and tuning
//!   use and the runtime's in-process simulation implements.
//!
//! What it may not depend on: of Furrow's crates only `furrow-control` (the messages and the
//! scenario); no IPC, no tables (polars), nothing of the analysis.

pub mod error;
pub mod recorder;
pub mod records;
pub mod ros2;
pub mod schema;
pub mod simulator;
pub mod stats;
pub mod summary;
pub mod views;
pub mod writer;

pub use error::Error;
pub use recorder::{Recorder, Step};
pub use summary::RunSummary;
pub use writer::LogWriter;
