//! Reference paths and the reference generator (eq. 3).
//!
//! Every path is parametrised by arc length `s`, so the reference robot's heading is the
//! path tangent and `ω_r = κ(s)·v_r`: the reference always satisfies the nonholonomic model
//! of eq. (3),
//!
//! ```text
//! ẋ_r = v_r·cosθ_r,   ẏ_r = v_r·sinθ_r,   θ̇_r = ω_r,
//! ```
//!
//! unlike the references printed in the paper (docs/paper.md, defect 2).
//!
//! - [`Path`]: the interface every path implements; [`cross_track`] the signed lateral error;
//! - [`circle`](mod@circle), [`line`](mod@line): closed-form paths (the paper's circle, an agricultural A-B line);
//! - [`parametric`]: any smooth curve `p(u)` re-parametrised by arc length; [`sine`](mod@sine) and
//!   [`polyline`](mod@polyline) (a C² spline through CSV waypoints) are built on it;
//! - [`projection`]: the safeguarded Newton projection shared by the numeric paths;
//! - [`generator`]: the reference robot the control loop follows, on the clock or on the
//!   robot's projection; [`from_config`] builds it from a scenario's `[reference]`;
//! - [`speed_limit`]: the reference speed the wheel limits allow along the path;
//! - [`pivot`](mod@pivot): turning on the spot at a route's pivots.

pub mod circle;
pub mod from_config;
pub mod generator;
pub mod line;
pub mod parametric;
pub mod pivot;
pub mod polyline;
pub mod projection;
pub mod sine;
pub mod speed_limit;

use crate::geometry::PathPoint;

pub use circle::Circle;
pub use from_config::{build_generator, build_limited_generator, build_path, build_scenario_path};
pub use generator::{ReferenceGenerator, Timing};
pub use line::Line;
pub use parametric::{Curve, CurvePoint, ParametricPath};
pub use polyline::{parse_waypoints_csv, polyline, polyline_from_csv};
pub use projection::project_numeric;
pub use sine::sine;
pub use speed_limit::SpeedLimit;

/// A planar path parametrised by arc length `s` (m).
///
/// Object safe and `Send + Sync`, so a scenario builds one `Arc<dyn Path>` from its config and
/// every node shares it.
/// Implementations never panic; `at` and `project` do not allocate.
///
/// ```
/// use furrow_control::reference::{cross_track, Line, Path};
/// let row: Box<dyn Path> = Box::new(Line::new(0.0, 0.0, 100.0, 0.0).unwrap());
/// let s = row.project(30.0, 0.4, None);
/// assert!((s - 30.0).abs() < 1e-12);
/// assert!((cross_track(row.as_ref(), 30.0, 0.4, s) - 0.4).abs() < 1e-12);
/// ```
pub trait Path: Send + Sync {
    /// Arc length of the path (m); for a closed path its period.
    fn length(&self) -> f64;

    /// Whether the path is closed (`at(s + length) == at(s)`).
    fn is_closed(&self) -> bool;

    /// Position, tangent heading and signed curvature (positive turning left) at arc length
    /// `s`. Closed paths take `s` modulo the length; open paths extrapolate along the end
    /// tangents beyond `[0, length]` (a straight line, curvature 0).
    fn at(&self, s: f64) -> PathPoint;

    /// The signed curvature at `s`: `at(s).curvature`, which a path may compute without the
    /// rest of the point (the speed limit samples it along the braking distance every period).
    fn curvature(&self, s: f64) -> f64 {
        self.at(s).curvature
    }

    /// Arc length of the point of the path nearest to `(x, y)`.
    ///
    /// With `s_hint` (normally the previous projection of a continuously moving robot) the
    /// search is local: it follows the distance downhill from the hint, so it cannot jump to
    /// another branch of the path while the hint is good. For a closed path the result is
    /// then not wrapped (it stays near the hint, so laps can be counted). Without a hint the
    /// whole path is scanned and the result of a closed path is in `[0, length)`.
    ///
    /// For open paths the result may be `< 0` or `> length` (the extrapolated ends), so that a
    /// robot before the start or past the end still gets a sensible cross-track error.
    fn project(&self, x: f64, y: f64, s_hint: Option<f64>) -> f64;

    /// The speed the path itself allows at `s` (m/s): a route slows for its turns ahead of
    /// them. Unlimited by default.
    fn speed_cap(&self, _s: f64) -> f64 {
        f64::INFINITY
    }

    /// The first pivot after arc length `s` (strictly): where the robot stops and turns on
    /// the spot (a route's pivot turns and headland corners). None by default.
    fn next_pivot(&self, _s: f64) -> Option<Pivot> {
        None
    }

    /// What the stretch at `s` is, on a route (pass, turn, bypass, headland pass); None on a
    /// plain path.
    fn stretch(&self, _s: f64) -> Option<crate::route::SegmentKind> {
        None
    }
}

/// A turn on the spot at arc length `s` by `angle` (rad, positive left, |angle| < π) to
/// `heading`, at up to `rate` (rad/s) reached at `accel` (rad/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pivot {
    pub s: f64,
    pub angle: f64,
    pub heading: f64,
    pub rate: f64,
    pub accel: f64,
}

/// Signed lateral distance of `(x, y)` from the path point at `s`, positive to the LEFT of the
/// path direction: `(q − p(s))·n(s)` with `n = (−sin θ, cos θ)` the left normal.
///
/// At the projection `s = path.project(x, y, ..)` this is the cross-track error.
///
/// ```
/// use furrow_control::reference::{cross_track, Line};
/// let ab = Line::new(0.0, 0.0, 10.0, 0.0).unwrap();
/// assert!(cross_track(&ab, 5.0, 1.0, 5.0) > 0.0); // left of an eastbound line
/// assert!(cross_track(&ab, 5.0, -1.0, 5.0) < 0.0);
/// ```
pub fn cross_track(path: &dyn Path, x: f64, y: f64, s: f64) -> f64 {
    let p = path.at(s);
    let (sn, cs) = p.heading.sin_cos();
    -(x - p.x) * sn + (y - p.y) * cs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `cross_track` takes the left normal whatever the path's heading.
    #[test]
    fn cross_track_is_positive_on_the_left_for_any_heading() {
        for k in 0..16 {
            let h = -3.0 + 0.4 * k as f64;
            let (s, c) = h.sin_cos();
            let ab = Line::new(1.0, 2.0, 1.0 + 10.0 * c, 2.0 + 10.0 * s).unwrap();
            // 0.7 m along, 0.3 m to the left: left normal is (−sin h, cos h).
            let (x, y) = (1.0 + 0.7 * c - 0.3 * s, 2.0 + 0.7 * s + 0.3 * c);
            let e = cross_track(&ab, x, y, ab.project(x, y, None));
            assert!((e - 0.3).abs() < 1e-12, "heading {h}: {e}");
        }
    }
}
