//! The fixed-size messages of Furrow.
//!
//! Each is `#[repr(C)]` plain data. With the `iceoryx2` feature (the runtime's) each derives
//! iceoryx2's `ZeroCopySend`, so the processes send it through shared memory without
//! serialisation; with the `foxglove` feature (the log's) each derives `foxglove::Encode`, so
//! the same struct is written to MCAP as protobuf with its descriptor embedded and any MCAP
//! reader decodes the log without Furrow's code.
//!
//! Every message starts with the same three fields:
//! - `seq`: per-channel sequence number, from 0;
//! - `valid_ns`: the time the content is valid for (e.g. the GPS epoch of a fix), in ns since
//!   the Unix epoch on the run's clock (simulated clock: the config's epoch plus simulated time);
//! - `publish_ns`: the time it was published on the same clock, read when it is published.
//!
//! In real time the run's clock is the wall clock (CLOCK_REALTIME), and a period's `valid_ns`
//! is its nominal time, origin + k·dt, while the periods are scheduled on CLOCK_MONOTONIC;
//! the wall clock may be slewed or stepped against that (NTP; 0.5 % seen on a VM). So an age
//! or a latency is measured between stamps read from the wall clock — a `publish_ns` and a
//! later reading, or hw-io's tick mapped to the wall clock at the tick — never between a
//! nominal `valid_ns` and a wall-clock reading.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;

/// Implemented by every message: access to the common header fields.
pub trait Stamped {
    /// Per-channel sequence number.
    fn seq(&self) -> u64;
    /// Time the content is valid for (ns).
    fn valid_ns(&self) -> u64;
    /// Time the message was published (ns).
    fn publish_ns(&self) -> u64;
    /// Sets all three header fields.
    fn stamp(&mut self, seq: u64, valid_ns: u64, publish_ns: u64);
    /// False if any floating-point field is NaN or infinite: receivers reject such messages.
    fn is_finite(&self) -> bool;
}

macro_rules! stamped {
    ($t:ty, [$($f:ident),*]) => {
        impl Stamped for $t {
            #[inline] fn seq(&self) -> u64 { self.seq }
            #[inline] fn valid_ns(&self) -> u64 { self.valid_ns }
            #[inline] fn publish_ns(&self) -> u64 { self.publish_ns }
            #[inline] fn stamp(&mut self, seq: u64, valid_ns: u64, publish_ns: u64) {
                self.seq = seq;
                self.valid_ns = valid_ns;
                self.publish_ns = publish_ns;
            }
            #[inline] fn is_finite(&self) -> bool { true $(&& self.$f.is_finite())* }
        }
    };
}

/// Source of a pose estimate, in [`PoseMsg::source`].
pub mod pose_source {
    /// The simulator's ground truth.
    pub const TRUTH: u32 = 0;
    /// GPS fixes fused with wheel odometry.
    pub const GPS_ODOMETRY: u32 = 1;
    /// The extended Kalman filter.
    pub const EKF: u32 = 2;
}

/// The robot's pose estimate (`/pose`), or the simulator's truth (`/pose/truth`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct PoseMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// East (m) in the local frame.
    pub x: f64,
    /// North (m) in the local frame.
    pub y: f64,
    /// Heading, counter-clockwise from east (rad).
    pub theta: f64,
    /// Forward speed (m/s).
    pub v: f64,
    /// Yaw rate (rad/s).
    pub omega: f64,
    /// Position variance along x (m²); 0 for truth.
    pub var_x: f64,
    /// Position variance along y (m²).
    pub var_y: f64,
    /// Heading variance (rad²).
    pub var_theta: f64,
    /// Seconds since the estimator last accepted a GPS fix (dead reckoning since); 0 for truth.
    pub fix_age_s: f64,
    /// Estimated longitudinal slip of each wheel, `s` in `v_ground = (1 − s)·v_wheel`; 0 when
    /// the estimator does not estimate it (and for truth).
    pub slip_left: f64,
    pub slip_right: f64,
    /// Estimated side-slip gain `k_β` (rad per m/s² of lateral acceleration): in a turn the
    /// velocity points `β = −k_β·|v|·ω` off the heading. Sent as the gain, not the angle, so a
    /// controller can take `β` for the path's turn rather than for its own command.
    pub side_slip_gain: f64,
    /// One of [`pose_source`].
    pub source: u32,
}
stamped!(
    PoseMsg,
    [
        x,
        y,
        theta,
        v,
        omega,
        var_x,
        var_y,
        var_theta,
        fix_age_s,
        slip_left,
        slip_right,
        side_slip_gain
    ]
);

/// The reference robot's state (`/reference`), eq. (3).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct ReferenceMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// `v_r` (m/s).
    pub v: f64,
    /// `ω_r` (rad/s).
    pub omega: f64,
    /// Arc length along the path, counting laps (m).
    pub s: f64,
    /// Path curvature at `s` (1/m).
    pub curvature: f64,
    /// Arc length of the robot's projection on the path, tracked continuously (m).
    pub robot_s: f64,
    /// What the reference follows at `robot_s`: one of [`segment`]. At
    /// [`segment::PIVOT`] the controller turns the robot on the spot to `theta` instead of
    /// following the path.
    pub segment: u32,
}
stamped!(ReferenceMsg, [x, y, theta, v, omega, s, curvature, robot_s]);

/// Kinds of [`ReferenceMsg::segment`].
pub mod segment {
    /// A plain path, not a route.
    pub const PATH: u32 = 0;
    /// A route's working pass.
    pub const PASS: u32 = 1;
    /// A headland turn.
    pub const TURN: u32 = 2;
    /// The way around an obstacle.
    pub const BYPASS: u32 = 3;
    /// Turning on the spot at a pivot.
    pub const PIVOT: u32 = 4;
    /// A working pass around the headland.
    pub const HEADLAND: u32 = 5;
}

impl ReferenceMsg {
    /// Whether the reference runs below its `nominal` speed (m/s) while moving: slowed for
    /// the wheel limits (`reference::SpeedLimit`). A reference stopped at the end of an open
    /// path (`v = 0`) is not slowed.
    pub fn is_slowed(&self, nominal: f64) -> bool {
        self.v != 0.0 && self.v.abs() < nominal.abs()
    }
}

/// The velocity command after actuator limits (`/command`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct CommandMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// Commanded forward speed after limits (m/s).
    pub v: f64,
    /// Commanded yaw rate after limits (rad/s).
    pub omega: f64,
    /// Left wheel surface speed (m/s).
    pub v_left: f64,
    /// Right wheel surface speed (m/s).
    pub v_right: f64,
    /// What the control law asked for, before limits.
    pub v_requested: f64,
    pub omega_requested: f64,
    /// True when a limit changed the command.
    pub saturated: bool,
}
stamped!(
    CommandMsg,
    [v, omega, v_left, v_right, v_requested, omega_requested]
);

impl CommandMsg {
    /// Whether the limits kept the law's ω exactly and took speed from `v`: the along-track
    /// command given up to keep the path (`kinematics::Priority::YawRate`, or a straight
    /// command scaled).
    pub fn speed_given_up(&self) -> bool {
        self.saturated
            && self.omega == self.omega_requested
            && self.v.abs() < self.v_requested.abs()
    }
}

/// Wheel encoder reading (`/wheels`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct WheelsMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// Left wheel surface speed from encoder ticks (m/s).
    pub left_mps: f64,
    /// Right wheel surface speed from encoder ticks (m/s).
    pub right_mps: f64,
    /// Cumulative encoder ticks.
    pub left_ticks: i64,
    pub right_ticks: i64,
    /// Yaw rate from the gyro (rad/s, counter-clockwise), sampled with the encoders; meaningful
    /// only when `has_gyro`.
    pub gyro_radps: f64,
    pub has_gyro: bool,
}
stamped!(WheelsMsg, [left_mps, right_mps, gyro_radps]);

/// NMEA GGA fix quality codes, in [`GpsFixMsg::quality`].
pub mod fix_quality {
    pub const NONE: u32 = 0;
    pub const GPS: u32 = 1;
    pub const DGPS: u32 = 2;
    pub const RTK_FIXED: u32 = 4;
    pub const RTK_FLOAT: u32 = 5;
}

/// A GPS fix (`/gps`), in the local frame and as WGS84 coordinates.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct GpsFixMsg {
    pub seq: u64,
    /// The epoch of the fix (the receiver's measurement time).
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// East (m) in the local frame.
    pub east: f64,
    /// North (m).
    pub north: f64,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub altitude_m: f64,
    /// 1-σ horizontal error per axis (m).
    pub sigma_m: f64,
    /// Course over ground (rad, counter-clockwise from east); NaN-free: 0 when not moving.
    pub course_rad: f64,
    /// Ground speed (m/s).
    pub speed_mps: f64,
    /// One of [`fix_quality`].
    pub quality: u32,
    /// True heading (rad, counter-clockwise from east) of a dual-antenna receiver (NMEA HDT),
    /// valid when `has_heading`.
    pub heading_rad: f64,
    pub has_heading: bool,
}
stamped!(
    GpsFixMsg,
    [
        east,
        north,
        latitude_deg,
        longitude_deg,
        altitude_m,
        sigma_m,
        course_rad,
        speed_mps,
        heading_rad
    ]
);

/// The field conditions in effect (`/events`, simulator logs with `[[events]]` only): written
/// by the recorder at the first period and whenever they change, from the same evaluation the
/// simulator applies ([`crate::field_events`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct FieldEventMsg {
    pub seq: u64,
    /// The period from which these conditions hold.
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// Bit `i` set: entry `i` of `[[events]]` is active.
    pub active_mask: u64,
    /// One of [`fix_quality`]: what the receiver reports.
    pub quality: u32,
    /// Position noise σ per axis (m).
    pub noise_sigma_m: f64,
    /// σ stated in GST (m); 0: no GST.
    pub gst_sigma_m: f64,
    /// The receiver is silent.
    pub outage: bool,
    /// Receiver latency (s).
    pub latency_s: f64,
    /// Longitudinal slip ratio of each wheel.
    pub slip_left: f64,
    pub slip_right: f64,
    /// Side-slip gain (rad per m/s² of lateral acceleration).
    pub side_slip_gain_rad_per_mps2: f64,
    /// Arc length of the true pose's projection on the path (m).
    pub path_s: f64,
}
stamped!(
    FieldEventMsg,
    [
        noise_sigma_m,
        gst_sigma_m,
        latency_s,
        slip_left,
        slip_right,
        side_slip_gain_rad_per_mps2,
        path_s
    ]
);

/// The tracking error (`/tracking_error`): eq. (5) against the reference robot, and the
/// signed cross-track distance to the path.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct TrackingErrorMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// Along the robot's heading (m), eq. (5).
    pub x_e: f64,
    /// To the robot's left (m), eq. (5).
    pub y_e: f64,
    /// `wrap(θ_r − θ)` (rad), eq. (5).
    pub theta_e: f64,
    /// Distance robot ↔ reference robot (m).
    pub position_error: f64,
    /// Signed distance from the path, positive when the robot is left of it (m).
    pub cross_track: f64,
    /// Arc length of the robot's projection on the path (m).
    pub path_s: f64,
}
stamped!(
    TrackingErrorMsg,
    [x_e, y_e, theta_e, position_error, cross_track, path_s]
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_fixed_size_plain_data() {
        // Three u64 header words plus payload, no hidden pointers: sizes are what the fields add
        // up to (with C alignment padding at the end for the u32/bool tails).
        assert_eq!(std::mem::size_of::<PoseMsg>(), 3 * 8 + 12 * 8 + 8);
        assert_eq!(std::mem::size_of::<CommandMsg>(), 3 * 8 + 6 * 8 + 8);
        assert_eq!(std::mem::size_of::<TrackingErrorMsg>(), 3 * 8 + 6 * 8);
        // FieldEventMsg: the mask, the u32 quality padded to 8, two f64, the bool padded to 8,
        // five f64.
        assert_eq!(
            std::mem::size_of::<FieldEventMsg>(),
            3 * 8 + 8 + 8 + 2 * 8 + 8 + 5 * 8
        );
    }

    #[test]
    fn non_finite_fields_are_detected() {
        let mut p = PoseMsg::default();
        assert!(p.is_finite());
        p.theta = f64::NAN;
        assert!(!p.is_finite());
        let c = CommandMsg {
            omega: f64::INFINITY,
            ..Default::default()
        };
        assert!(!c.is_finite());
    }
}

/// The processes of the on-robot stack: the one identity of a process, in status messages
/// (`StatusMsg::process`, its `u32` on the wire), the launcher, the config and the benches.
///
/// ```
/// use furrow_control::msg::Process;
/// assert_eq!(Process::from_wire(Process::Controller as u32), Some(Process::Controller));
/// assert_eq!(Process::HwIo.config_key(), "hw_io");
/// assert_eq!(Process::from_wire(9), None);
/// ```
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Process {
    HwIo = 0,
    Estimator = 1,
    Reference = 2,
    Controller = 3,
    Logger = 4,
}

impl Process {
    /// Every process, in wire order.
    pub const ALL: [Process; 5] = [
        Process::HwIo,
        Process::Estimator,
        Process::Reference,
        Process::Controller,
        Process::Logger,
    ];

    /// The control nodes in the order a period passes through them.
    pub const CHAIN: [Process; 3] = [Process::Estimator, Process::Reference, Process::Controller];

    /// Its command name (`furrow hw-io`, …), also its iceoryx2 node role.
    pub fn name(self) -> &'static str {
        match self {
            Process::HwIo => "hw-io",
            Process::Estimator => "estimator",
            Process::Reference => "reference",
            Process::Controller => "controller",
            Process::Logger => "logger",
        }
    }

    /// Its key in config tables (`[runtime.rt.hw_io]`, `[runtime.restart]`).
    pub fn config_key(self) -> &'static str {
        match self {
            Process::HwIo => "hw_io",
            p => p.name(),
        }
    }

    /// The process of a `StatusMsg::process` value.
    pub fn from_wire(v: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|p| *p as u32 == v)
    }
}

/// States of a process, in [`StatusMsg::state`].
pub mod state {
    pub const STARTING: u32 = 0;
    /// Ports connected; ready for the first period.
    pub const RUNNING: u32 = 1;
    /// Running with a fault (stale input, watchdog fired, lost GPS).
    pub const DEGRADED: u32 = 2;
    /// Shutting down; for hw-io in lockstep: the last period is done.
    pub const STOPPING: u32 = 3;
}

/// A process's state and counters (`/status`), published on every change and once a second.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct StatusMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// A [`Process`], as its `u32`.
    pub process: u32,
    /// One of [`state`].
    pub state: u32,
    /// Control periods done.
    pub periods: u64,
    /// Times a watchdog fired (hw-io: command timeout; controller: stale pose).
    pub watchdog_fired: u64,
    /// Messages rejected for non-finite fields.
    pub rejected: u64,
    /// Messages lost (sequence gaps seen by the receiver).
    pub dropped: u64,
    /// Faults now active, bits of [`status_flags`].
    pub flags: u32,
    /// The channel the process is blocked on now ([`topic::code`]; 0: none), so a stalled stack
    /// names where it stopped.
    pub waiting_on: u32,
    /// Heap allocations since the loop's first period: served by the process's recycling
    /// allocator, and (the figure that must stay 0) reaching the system allocator.
    pub heap_recycled: u64,
    pub heap_system: u64,
}
stamped!(StatusMsg, []);

/// Bits of [`StatusMsg::flags`].
pub mod status_flags {
    /// Estimator: no GPS fix accepted for longer than the EKF's timeout.
    pub const GPS_LOST: u32 = 1;
    /// Estimator: position uncertainty above the EKF's alarm level and growing.
    pub const COVARIANCE_GROWING: u32 = 2;
    /// Controller: the pose is stale; commanding a stop.
    pub const POSE_STALE: u32 = 4;
    /// hw-io: the command watchdog has stopped the wheels.
    pub const COMMAND_WATCHDOG: u32 = 8;
    /// Controller: the pose has been dead-reckoned too long (`runtime.max_dead_reckoning_s`);
    /// commanding a stop.
    pub const DEAD_RECKONING: u32 = 16;
    /// hw-io: the GPS device is not open (unplugged, refused); reopening with backoff.
    pub const GPS_PORT_DOWN: u32 = 32;
    /// hw-io: the motor controller is not open or not answering.
    pub const MOTOR_PORT_DOWN: u32 = 64;
    /// hw-io: no NMEA fix for longer than 1 s although the port is open.
    pub const GPS_SILENT: u32 = 128;
    /// Estimator: a run of fixes failed the gate and the filter re-anchored on the fixes
    /// (covariance inflated); set for `gps_timeout_s` after the re-anchoring.
    pub const REANCHORED: u32 = 256;
    /// Controller: the wheel limits bind and the speed along the path is reduced (path
    /// timing) or the schedule is given up before the path (time timing).
    pub const SPEED_LIMITED: u32 = 512;
    /// hw-io: the wheels follow teleop (ROS 2's `/cmd_vel`), not the controller.
    pub const TELEOP: u32 = 1024;
}

/// The period marker of real hardware (`/tick`): hw-io publishes it after the period's sensor
/// messages, as the simulator publishes the true pose; the estimator answers it with a pose.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct TickMsg {
    /// The control period.
    pub seq: u64,
    /// Start of the period.
    pub valid_ns: u64,
    pub publish_ns: u64,
}
stamped!(TickMsg, []);

/// hw-io's devices and what they went through (`/status/devices`, once a second and on
/// every change of a port's state). Counters are totals since start.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct DeviceStatusMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// The GPS port is open.
    pub gps_up: bool,
    /// Successful reopens after the GPS device was lost.
    pub gps_reopens: u64,
    /// Open attempts that failed.
    pub gps_open_failures: u64,
    /// Sentences that parsed (any type, valid checksum).
    pub nmea_sentences: u64,
    /// Lines with a wrong checksum.
    pub nmea_bad_checksum: u64,
    /// Lines over 128 characters (NMEA's limit is 82; high-precision sentences reach 103).
    pub nmea_too_long: u64,
    /// Lines that did not parse (bad fields, unknown talker syntax).
    pub nmea_malformed: u64,
    /// Bytes outside any sentence (noise, partial lines at start-up).
    pub nmea_garbage_bytes: u64,
    /// Fixes published on `/gps`.
    pub fixes: u64,
    /// Epochs without a position (GGA quality 0: the receiver has no fix); not published.
    pub epochs_no_fix: u64,
    /// Epochs not published: superseded by a newer one in the same control period (a receiver
    /// faster than the control rate), or more than 64 queued.
    pub fixes_overflow: u64,
    /// Fixes whose UTC time disagreed with the system clock by more than 2 s (stamped with
    /// the receive time instead).
    pub fix_time_mismatch: u64,
    /// GGA quality of the last fix ([`fix_quality`]).
    pub last_quality: u32,
    /// The motor port is open.
    pub motor_up: bool,
    pub motor_reopens: u64,
    pub motor_open_failures: u64,
    /// Speed commands sent.
    pub motor_commands: u64,
    /// Feedback readings that succeeded.
    pub motor_feedback_ok: u64,
    /// Requests without a reply in time.
    pub motor_timeouts: u64,
    /// Replies that did not parse or reported a device error.
    pub motor_bad_replies: u64,
    /// Emergency stops sent to the device (command watchdog, shutdown).
    pub motor_stops: u64,
    /// Times the axes were (re)armed: start and after every reopen.
    pub motor_enables: u64,
}
stamped!(DeviceStatusMsg, []);

/// What hw-io applied in a real-time period and how late (`/latency`).
///
/// `seq` is the period; the command is the one applied for it (the newest received).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct LatencyMsg {
    pub seq: u64,
    /// Start of the period (the pose of this period is valid then).
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// Pose valid → command published (ns), for this period's command; −1 if none arrived.
    pub pose_to_command_ns: i64,
    /// Command published → taken by hw-io (ns); −1 if none arrived.
    pub command_to_applied_ns: i64,
    /// True when this period's command did not arrive before the next period began.
    pub deadline_miss: bool,
    /// The twist applied to the wheels for the period.
    pub applied_v: f64,
    pub applied_omega: f64,
    /// Watchdog state: 0 waiting, 1 running, 2 stopped (fired).
    pub watchdog: u32,
    /// Sensors read (the moment hw-io sampled them, after the tick woke it) → this period's
    /// command taken (ns); −1 if none arrived. Pose valid → applied less this is the tick's
    /// lateness: the timer's part and the pipeline's part are two figures.
    pub sensed_to_applied_ns: i64,
    /// Where the applied command came from ([`command_source`]). A teleop period has no
    /// command of its own to wait for or time: its latencies are −1, `deadline_miss` false.
    pub source: u32,
}
stamped!(LatencyMsg, [applied_v, applied_omega]);

/// Where a parameter change came from, in [`ParamMsg::source`].
pub mod param_source {
    /// `[[params]]` in the config.
    pub const SCRIPTED: u32 = 0;
    /// The live view.
    pub const LIVE: u32 = 1;
}

/// A parameter change ([`crate::params`]): asked for on `/params/set` (the live view → the
/// controller), applied on `/params` (the controller → the log), stamped with the period it
/// took effect in.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct ParamMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// The new value.
    pub value: f64,
    /// When the change was asked for: the live view's time when a client set it, the
    /// period's own time for a scripted change; `valid_ns − asked_ns` is how long it took.
    pub asked_ns: u64,
    /// Index of the parameter in [`crate::params::NAMES`].
    pub param: u32,
    /// One of [`param_source`].
    pub source: u32,
}
stamped!(ParamMsg, [value]);

/// Where hw-io takes the wheels' commands from, in [`CommandSourceMsg::source`]
/// (`crate::config::CommandSource`).
pub mod command_source {
    /// The controller's `/command`.
    pub const CONTROLLER: u32 = 0;
    /// ROS 2's `/cmd_vel` through the bridge (`/command/teleop`).
    pub const TELEOP: u32 = 1;
}

/// A change of hw-io's command source (`/command/source`), asked for by the ROS 2 bridge.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend))]
#[cfg_attr(feature = "foxglove", derive(foxglove::Encode))]
pub struct CommandSourceMsg {
    pub seq: u64,
    pub valid_ns: u64,
    pub publish_ns: u64,
    /// One of [`command_source`].
    pub source: u32,
}
stamped!(CommandSourceMsg, []);

/// The first sequence number of the controller's stop commands, which answer no period (its
/// input went stale): far above any period, so they are never taken for one.
pub const STOP_SEQ: u64 = 1 << 63;

/// Log channel (MCAP topic) names. The multi-process runtime prefixes service names with the
/// robot's name; the log keeps these names so logs of different robots compare directly.
pub mod topic {
    pub const POSE: &str = "/pose";
    pub const POSE_TRUTH: &str = "/pose/truth";
    pub const REFERENCE: &str = "/reference";
    pub const COMMAND: &str = "/command";
    pub const WHEELS: &str = "/wheels";
    pub const GPS: &str = "/gps";
    pub const TRACKING_ERROR: &str = "/tracking_error";
    pub const STATUS: &str = "/status";
    pub const LATENCY: &str = "/latency";
    /// Simulator with `[[events]]` only: the field conditions ([`FieldEventMsg`](super::FieldEventMsg)).
    pub const EVENTS: &str = "/events";
    /// Real hardware only: the period marker ([`TickMsg`](super::TickMsg)).
    pub const TICK: &str = "/tick";
    /// Real hardware only: device counters ([`DeviceStatusMsg`](super::DeviceStatusMsg)).
    pub const DEVICES: &str = "/status/devices";
    /// Lockstep only: the logger's progress (`StatusMsg::periods`), which paces hw-io.
    pub const LOGGED: &str = "/logged";
    /// Parameter changes applied by the controller ([`ParamMsg`](super::ParamMsg)).
    pub const PARAMS: &str = "/params";
    /// Parameter changes asked for by the live view.
    pub const PARAMS_SET: &str = "/params/set";
    /// ROS 2's `/cmd_vel` as commands, from the bridge ([`CommandMsg`](super::CommandMsg)).
    pub const TELEOP: &str = "/command/teleop";
    /// hw-io's command source, switched from the bridge ([`CommandSourceMsg`](super::CommandSourceMsg)).
    pub const COMMAND_SOURCE: &str = "/command/source";
    /// Foxglove views (well-known schemas, for the 3D and Map panels).
    pub const VIEW_ROBOT: &str = "/foxglove/robot";
    pub const VIEW_ROBOT_TRUTH: &str = "/foxglove/robot_truth";
    pub const VIEW_REFERENCE: &str = "/foxglove/reference";
    pub const VIEW_GPS: &str = "/foxglove/gps";
    pub const VIEW_PATH: &str = "/foxglove/path";

    /// The channels the live view streams (`furrow run --live`): the bus's and the views.
    pub const LIVE: [&str; 16] = [
        POSE,
        POSE_TRUTH,
        REFERENCE,
        COMMAND,
        WHEELS,
        GPS,
        TRACKING_ERROR,
        STATUS,
        LATENCY,
        DEVICES,
        VIEW_ROBOT,
        VIEW_ROBOT_TRUTH,
        VIEW_REFERENCE,
        VIEW_GPS,
        VIEW_PATH,
        PARAMS,
    ];

    /// The channels a process can wait on, numbered from 1 for [`StatusMsg::waiting_on`](super::StatusMsg::waiting_on).
    const WAITABLE: [&str; 8] = [
        POSE, POSE_TRUTH, REFERENCE, COMMAND, WHEELS, GPS, TICK, LOGGED,
    ];

    /// The wire code of a channel a process waits on (0 for any other).
    pub fn code(topic: &str) -> u32 {
        WAITABLE
            .iter()
            .position(|t| *t == topic)
            .map_or(0, |i| i as u32 + 1)
    }

    /// The channel of a wire code from [`code`].
    pub fn from_code(code: u32) -> Option<&'static str> {
        WAITABLE.get((code as usize).checked_sub(1)?).copied()
    }
}
