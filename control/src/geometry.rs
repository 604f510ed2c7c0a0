//! Plain geometric value types shared by references, controllers and the plant.

/// A planar pose `P = [x, y, θ]ᵀ` (eq. 2): metres in the local ENU frame, heading in radians
/// counter-clockwise from east.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// The control input `q = [v, ω]ᵀ` of eq. (2): forward speed (m/s) and yaw rate (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    pub v: f64,
    pub omega: f64,
}

/// A point of a reference robot that satisfies eq. (3): pose, `v_r`, `ω_r`, plus the path
/// quantities a path follower needs (arc length `s` and curvature `κ = ω_r / v_r`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefPoint {
    pub pose: Pose2,
    pub v: f64,
    pub omega: f64,
    /// Arc length along the path (m).
    pub s: f64,
    /// Signed curvature of the path at `s` (1/m, positive turning left).
    pub curvature: f64,
}

/// A point on a path, parametrised by arc length: position, tangent heading, curvature.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathPoint {
    pub x: f64,
    pub y: f64,
    /// Tangent direction (rad).
    pub heading: f64,
    /// Signed curvature dθ/ds (1/m).
    pub curvature: f64,
}

/// The tracking error in the robot frame, eq. (5).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackingError {
    /// Along the robot's heading (m).
    pub x_e: f64,
    /// To the robot's left (m).
    pub y_e: f64,
    /// `wrap(θ_r − θ)` (rad).
    pub theta_e: f64,
}
