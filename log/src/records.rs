//! Names of the log's metadata records and their keys: one place for the writer and the
//! reader.

/// The resolved config of the run, as TOML: a run can be reproduced from its log alone.
pub const CONFIG: &str = "furrow.config";
/// Key of the TOML text in [`CONFIG`].
pub const CONFIG_KEY: &str = "config.toml";

/// What wrote the log and how.
pub const RUN: &str = "furrow.run";
/// Keys of [`RUN`].
pub mod run {
    /// Version of the writing `furrow`.
    pub const VERSION: &str = "furrow_version";
    /// `robot.name`.
    pub const ROBOT: &str = "robot";
    /// `controller.kind`.
    pub const CONTROLLER: &str = "controller";
    /// `lockstep` or `realtime`.
    pub const CLOCK: &str = "clock";
}

/// Protobuf package of Furrow's own message schemas (`furrow.PoseMsg`).
pub const PACKAGE: &str = "furrow";
