//! Headland turns between two parallel passes driven in opposite directions, spaced `d`
//! apart, with a turn radius `r` the wheels can drive (written here, not taken from a library:
//! four shapes of arcs, lines, clothoids and pivots whose geometry is closed-form, or a
//! quadrature for the clothoid's, checked against it in tests).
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
//! - `cc` (`d ≥ 2X`), the `u` turn made curvature-continuous: each quarter arc entered and
//!   left by a clothoid at the curvature rate `c` the wheels allow ([`curvature_rate`]), so
//!   the wheels' speeds ramp instead of stepping. A quarter: a clothoid from 0 to `κ_m` over
//!   `L = κ_m/c`, an arc of `1/κ_m` through `π/2 − κ_m·L`, a clothoid back to 0, with
//!   `κ_m = min(1/r, √(π·c/2))` (when the clothoids alone make the quarter, no arc); it is
//!   symmetric about its bisector, so it ends `X` ahead and `X` aside, `X` from the
//!   clothoid's Fresnel integral (by quadrature, [`super::piece`]); the turn is a quarter, a
//!   line of `d − 2X`, a quarter, of length `2·(2L + (π/2 − κ_m·L)/κ_m) + d − 2X`, reaching
//!   `X` beyond the pass end.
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
    Cc,
}

impl TurnShape {
    /// The name in `field.turn`.
    pub fn name(self) -> &'static str {
        match self {
            TurnShape::U => "u",
            TurnShape::Omega => "omega",
            TurnShape::Pivot => "pivot",
            TurnShape::Cc => "cc",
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

    /// How far beyond the pass end the robot's centre goes (m), at curvature rate `c`
    /// (1/m², for `cc`).
    pub fn reach(self, d: f64, r: f64, c: f64) -> f64 {
        match self {
            TurnShape::Cc => cc_quarter_extent(r, c),
            TurnShape::U => r,
            TurnShape::Omega => r * (1.0 + 2.0 * Self::omega_alpha(d, r).sin()),
            TurnShape::Pivot => 0.0,
        }
    }

    /// Length of the turn (m).
    pub fn length(self, d: f64, r: f64, c: f64) -> f64 {
        match self {
            TurnShape::Cc => {
                let (k, l) = cc_quarter_curvature(r, c);
                2.0 * (2.0 * l + (PI / 2.0 - k * l) / k) + d - 2.0 * cc_quarter_extent(r, c)
            }
            TurnShape::U => PI * r + (d - 2.0 * r),
            TurnShape::Omega => r * (PI + 4.0 * Self::omega_alpha(d, r)),
            TurnShape::Pivot => d,
        }
    }

    /// Appends the turn to `t` (at a pass end): towards the next pass on the left (`left`) or
    /// the right, `d` away.
    pub fn append(self, t: &mut Turtle, d: f64, r: f64, c: f64, left: bool) {
        let sg = if left { 1.0 } else { -1.0 };
        match self {
            TurnShape::Cc => {
                cc_quarter(t, r, c, sg);
                t.line(d - 2.0 * cc_quarter_extent(r, c));
                cc_quarter(t, r, c, sg);
            }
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

/// `κ_m` and `L` of a `cc` quarter (module doc).
fn cc_quarter_curvature(r: f64, c: f64) -> (f64, f64) {
    let k = (1.0 / r).min((0.5 * PI * c).sqrt());
    (k, k / c)
}

/// Appends a `cc` quarter turning left (`sg` = 1) or right (−1).
fn cc_quarter(t: &mut Turtle, r: f64, c: f64, sg: f64) {
    let (k, l) = cc_quarter_curvature(r, c);
    t.clothoid(0.0, sg * k, l)
        .arc(1.0 / k, sg * (PI / 2.0 - k * l))
        .clothoid(sg * k, 0.0, l);
}

/// `X` of a `cc` quarter: how far ahead (and aside) it ends.
fn cc_quarter_extent(r: f64, c: f64) -> f64 {
    let mut t = Turtle::new(0.0, 0.0, 0.0);
    cc_quarter(&mut t, r, c, 1.0);
    t.x
}

/// The curvature rate (1/m²) the wheels allow at the turn speed `v`: a curvature changing at
/// `c` per metre changes each wheel's speed `v·(1 ± κ·b/2)` at `v²·(b/2)·c`, held to half the
/// deceleration `a` the route brakes with (the other half left to the controller):
/// `c = a/(v²·b)`.
pub fn curvature_rate(track: f64, speed: f64, decel: f64) -> f64 {
    decel / (speed * speed * track)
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
            d in 0.05f64..20.0, r in 0.3f64..8.0, left: bool, h in -3.0f64..3.0, kind in 0u8..3,
            c in 0.05f64..100.0,
        ) {
            let shape = match kind {
                0 => TurnShape::for_spacing(d, r),
                1 => TurnShape::Pivot,
                _ => TurnShape::Cc,
            };
            prop_assume!(shape != TurnShape::Cc || d >= 2.0 * shape.reach(d, r, c));
            let mut t = Turtle::new(1.0, -2.0, h);
            shape.append(&mut t, d, r, c, left);
            let sg = if left { 1.0 } else { -1.0 };
            let (ex, ey) = (1.0 - sg * d * h.sin(), -2.0 + sg * d * h.cos());
            prop_assert!((t.x - ex).abs() < 1e-9 && (t.y - ey).abs() < 1e-9, "{:?}", (t.x, t.y));
            prop_assert!(wrap(t.h - h - PI).abs() < 1e-9);
            let len: f64 = t.pieces.iter().map(|p| p.len).sum();
            prop_assert!((len - shape.length(d, r, c)).abs() < 1e-9);
            // Reach: the farthest point beyond the pass end, along the pass direction, sampled.
            let mut far: f64 = 0.0;
            for p in &t.pieces {
                for i in 0..=200 {
                    let q = p.at(p.len * i as f64 / 200.0);
                    far = far.max((q.x - 1.0) * h.cos() + (q.y + 2.0) * h.sin());
                }
            }
            prop_assert!(far <= shape.reach(d, r, c) + 1e-9);
            prop_assert!(far >= shape.reach(d, r, c) - 1e-3 * r);
            // Never tighter than r, and never a step of curvature in a cc turn, whose
            // curvature changes at c at most.
            prop_assert!(t.pieces.iter().all(|p| p.max_curvature() <= 1.0 / r + 1e-12));
            if shape == TurnShape::Cc {
                prop_assert!(t.pieces.iter().all(|p| p.dk.abs() <= c * (1.0 + 1e-12)));
                let mut k = 0.0;
                for p in t.pieces.iter().filter(|p| !p.is_pivot()) {
                    prop_assert!((p.curvature - k).abs() < 1e-9, "a step at {p:?}");
                    k = p.curvature + p.dk * p.len;
                }
                prop_assert!(k.abs() < 1e-9);
            }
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
