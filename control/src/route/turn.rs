//! Headland turns between two parallel passes driven in opposite directions, spaced `d`
//! apart, with a turn radius `r` the wheels can drive (written here, not taken from a library:
//! two shapes of arcs and lines whose geometry is closed-form, checked against it in tests).
//!
//! - `u` (`d ≥ 2r`): a quarter arc towards the next pass, a line of `d − 2r`, a quarter arc;
//!   length `πr + d − 2r`, reaching `r` beyond the pass end.
//! - `omega` (`d < 2r`, the bulb of AgOpenGPS): an arc away from the next pass by `α`, an arc
//!   towards it by `π + 2α`, an arc away by `α`, all of radius `r`, with
//!   `cos α = (d/2 + r)/(2r)` (the middle arc's centre, 2r from the first's, lies halfway
//!   between the passes); length `r(π + 4α)`, reaching `r(1 + 2 sin α)` beyond the pass end.
//! - `pivot` (any `d`, the differential drive's own move): a quarter turn on the spot, a line
//!   of `d`, a quarter turn on the spot; length `d`, reaching nothing beyond the pass end. The
//!   pivots turn at [`pivot_rate`].
//!
//! The radius comes from the wheel limits at the turn speed `v`: the outer wheel runs
//! `v·(1 + b/(2r))`, which must stay within `w_max·(1 − m)` (the reference's correction
//! margin `m`), so `r ≥ (b/2)·v/(w_max·(1 − m) − v)`; and never below `b/2`, where the inner
//! wheel would reverse.

use super::piece::Turtle;
use std::f64::consts::PI;

/// The shape of a headland turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TurnShape {
    U,
    Omega,
    Pivot,
}

impl TurnShape {
    /// The name in `field.turn`.
    pub fn name(self) -> &'static str {
        match self {
            TurnShape::U => "u",
            TurnShape::Omega => "omega",
            TurnShape::Pivot => "pivot",
        }
    }

    /// The shape that fits a spacing `d` at radius `r`.
    pub fn for_spacing(d: f64, r: f64) -> TurnShape {
        if d >= 2.0 * r {
            TurnShape::U
        } else {
            TurnShape::Omega
        }
    }

    /// `α` of the omega turn (module doc).
    fn omega_alpha(d: f64, r: f64) -> f64 {
        ((0.5 * d + r) / (2.0 * r)).clamp(-1.0, 1.0).acos()
    }

    /// How far beyond the pass end the robot's centre goes (m).
    pub fn reach(self, d: f64, r: f64) -> f64 {
        match self {
            TurnShape::U => r,
            TurnShape::Omega => r * (1.0 + 2.0 * Self::omega_alpha(d, r).sin()),
            TurnShape::Pivot => 0.0,
        }
    }

    /// Length of the turn (m).
    pub fn length(self, d: f64, r: f64) -> f64 {
        match self {
            TurnShape::U => PI * r + (d - 2.0 * r),
            TurnShape::Omega => r * (PI + 4.0 * Self::omega_alpha(d, r)),
            TurnShape::Pivot => d,
        }
    }

    /// Appends the turn to `t` (at a pass end): towards the next pass on the left (`left`) or
    /// the right, `d` away.
    pub fn append(self, t: &mut Turtle, d: f64, r: f64, left: bool) {
        let sg = if left { 1.0 } else { -1.0 };
        match self {
            TurnShape::U => {
                t.arc(r, sg * PI / 2.0)
                    .line(d - 2.0 * r)
                    .arc(r, sg * PI / 2.0);
            }
            TurnShape::Omega => {
                let a = Self::omega_alpha(d, r);
                t.arc(r, -sg * a)
                    .arc(r, sg * (PI + 2.0 * a))
                    .arc(r, -sg * a);
            }
            TurnShape::Pivot => {
                t.pivot(sg * PI / 2.0).line(d).pivot(sg * PI / 2.0);
            }
        }
    }
}

/// The yaw rate (rad/s) and acceleration (rad/s²) of a turn on the spot: each wheel at the
/// turn speed `v` (`ω = v/(b/2)`), reached at half the deceleration `a` the route brakes
/// with (`ω̇ = a/(2·b/2)`), leaving the other half to the controller's heading feedback.
pub fn pivot_rate(track: f64, speed: f64, decel: f64) -> (f64, f64) {
    let half = 0.5 * track;
    (speed / half, 0.5 * decel / half)
}

/// The smallest turn radius the wheels allow at `speed` (module doc); `None` when the speed
/// leaves no margin (`speed ≥ w_max·(1 − m)`). Without a wheel speed limit: `b/2`.
pub fn min_radius(
    track: f64,
    max_wheel_speed: Option<f64>,
    margin: f64,
    speed: f64,
) -> Option<f64> {
    let half = 0.5 * track;
    match max_wheel_speed {
        None => Some(half),
        Some(w) => {
            let room = w * (1.0 - margin) - speed;
            (room > 0.0).then(|| (half * speed / room).max(half))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::wrap;
    use proptest::prelude::*;

    proptest! {
        /// Both shapes end on the next pass (d to the side, heading reversed), with the
        /// closed-form length and reach, for any spacing and radius.
        #[test]
        fn turns_end_on_the_next_pass_with_their_closed_form(
            d in 0.05f64..20.0, r in 0.3f64..8.0, left: bool, h in -3.0f64..3.0, pivot: bool,
        ) {
            let shape = if pivot { TurnShape::Pivot } else { TurnShape::for_spacing(d, r) };
            let mut t = Turtle::new(1.0, -2.0, h);
            shape.append(&mut t, d, r, left);
            let sg = if left { 1.0 } else { -1.0 };
            let (ex, ey) = (1.0 - sg * d * h.sin(), -2.0 + sg * d * h.cos());
            prop_assert!((t.x - ex).abs() < 1e-9 && (t.y - ey).abs() < 1e-9, "{:?}", (t.x, t.y));
            prop_assert!(wrap(t.h - h - PI).abs() < 1e-9);
            let len: f64 = t.pieces.iter().map(|p| p.len).sum();
            prop_assert!((len - shape.length(d, r)).abs() < 1e-9);
            // Reach: the farthest point beyond the pass end, along the pass direction, sampled.
            let mut far: f64 = 0.0;
            for p in &t.pieces {
                for i in 0..=200 {
                    let q = p.at(p.len * i as f64 / 200.0);
                    far = far.max((q.x - 1.0) * h.cos() + (q.y + 2.0) * h.sin());
                }
            }
            prop_assert!(far <= shape.reach(d, r) + 1e-9);
            prop_assert!(far >= shape.reach(d, r) - 1e-3 * r);
            // Never tighter than r.
            prop_assert!(t.pieces.iter().all(|p| p.curvature.abs() <= 1.0 / r + 1e-12));
        }
    }

    #[test]
    fn the_radius_keeps_the_outer_wheel_within_its_margin() {
        // 0.6 m track, 2 m/s wheels, 10 % margin, 1 m/s: r = 0.3·1/(1.8 − 1) = 0.375 m, where
        // the outer wheel runs 1·(1 + 0.3/0.375) = 1.8 m/s.
        let r = min_radius(0.6, Some(2.0), 0.1, 1.0).unwrap();
        assert!((r - 0.375).abs() < 1e-12);
        assert!((1.0 * (1.0 + 0.3 / r) - 1.8).abs() < 1e-12);
        assert_eq!(min_radius(0.6, Some(2.0), 0.1, 1.8), None);
        assert_eq!(
            min_radius(0.6, Some(2.0), 0.1, 0.1),
            Some(0.3),
            "never below b/2"
        );
    }
}
