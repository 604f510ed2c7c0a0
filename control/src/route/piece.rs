//! The pieces a route is made of: straight lines and circular arcs, in closed form, and
//! clothoids (curvature linear in arc length), by quadrature.
//!
//! A piece starts at `(x0, y0)` with heading `h0`; at arc length `s ∈ [0, len]`:
//!
//! ```text
//! line:  p(s) = p0 + s·(cos h0, sin h0),                       θ(s) = h0,            κ = 0
//! arc:   p(s) = c + r·(cos(a0 + σs/r), sin(a0 + σs/r)),        θ(s) = h0 + σs/r,     κ = σ/r
//!        c = p0 + σr·(−sin h0, cos h0),  a0 = h0 − σπ/2        (σ = +1 left, −1 right)
//! clothoid:  κ(s) = κ0 + c·s,   θ(s) = h0 + κ0·s + c·s²/2,   p(s) = p0 + ∫₀ˢ (cos θ, sin θ) du
//! ```
//!
//! The clothoid's integral (a Fresnel integral) is taken by 8-point Gauss–Legendre quadrature
//! on stretches turning at most [`CLOTHOID_STEP_RAD`] each, where its error is below 1e-15 of
//! the length (the integrand is entire and its derivatives of order 16 are bounded by the
//! turn's); its nearest point by sampling and Newton's method.
//!
//! A pivot (a turn on the spot, which a differential-drive robot can make) is a line of no
//! length whose `h0` differs from the end heading of the piece before it: the robot stops
//! there and turns to `h0`.

use crate::angle::wrap;
use crate::geometry::PathPoint;
use std::f64::consts::{FRAC_PI_2, TAU};

/// The most a clothoid turns over one stretch of its quadrature (rad).
pub const CLOTHOID_STEP_RAD: f64 = 0.25;
/// Stretches a clothoid's quadrature takes at most (a clothoid of a route turns a few
/// tenths of a radian).
const MAX_STRETCHES: usize = 64;

/// Gauss–Legendre nodes and weights on [−1, 1], 8 points (Abramowitz & Stegun 25.4.30).
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// A line, an arc or a clothoid of a route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    pub x0: f64,
    pub y0: f64,
    pub h0: f64,
    /// Arc length (m, > 0; 0 for a pivot).
    pub len: f64,
    /// Signed curvature at the start (1/m): 0 for a line, `σ/r` for an arc.
    pub curvature: f64,
    /// Rate of the curvature along the piece (1/m²): 0 but for a clothoid.
    pub dk: f64,
}

impl Piece {
    /// Whether this is a straight line (or a pivot).
    pub fn is_line(&self) -> bool {
        self.curvature == 0.0 && self.dk == 0.0
    }

    /// The largest |curvature| along the piece (1/m).
    pub fn max_curvature(&self) -> f64 {
        self.curvature
            .abs()
            .max((self.curvature + self.dk * self.len).abs())
    }

    /// The point at `s` (not clamped: beyond the ends a line extrapolates, an arc goes on, a
    /// clothoid goes on curving).
    pub fn at(&self, s: f64) -> PathPoint {
        if self.dk != 0.0 {
            return self.clothoid_at(s);
        }
        let k = self.curvature;
        if k == 0.0 {
            let (sn, cs) = self.h0.sin_cos();
            return PathPoint {
                x: self.x0 + s * cs,
                y: self.y0 + s * sn,
                heading: self.h0,
                curvature: 0.0,
            };
        }
        let (cx, cy) = self.centre();
        let r = 1.0 / k.abs();
        let a = self.h0 - k.signum() * FRAC_PI_2 + k * s;
        PathPoint {
            x: cx + r * a.cos(),
            y: cy + r * a.sin(),
            heading: wrap(self.h0 + k * s),
            curvature: k,
        }
    }

    /// `at(s).curvature` without the point (no integration along a clothoid).
    pub fn curvature_at(&self, s: f64) -> f64 {
        if self.dk != 0.0 {
            self.curvature + self.dk * s
        } else if self.curvature == 0.0 {
            // A straight piece's point says +0.0, whatever the sign of its stored zero.
            0.0
        } else {
            self.curvature
        }
    }

    /// A clothoid's point at `s` (module doc).
    fn clothoid_at(&self, s: f64) -> PathPoint {
        let (k0, c) = (self.curvature, self.dk);
        let theta = |u: f64| self.h0 + k0 * u + 0.5 * c * u * u;
        // Stretches turning at most CLOTHOID_STEP_RAD: |θ'| ≤ max |κ| over [0, s].
        let turn = s.abs() * k0.abs().max((k0 + c * s).abs());
        let n = ((turn / CLOTHOID_STEP_RAD).ceil() as usize).clamp(1, MAX_STRETCHES);
        let h = s / n as f64;
        let (mut x, mut y) = (self.x0, self.y0);
        for i in 0..n {
            let mid = (i as f64 + 0.5) * h;
            for (t, w) in GL8 {
                let (sn, cs) = theta(mid + 0.5 * h * t).sin_cos();
                x += 0.5 * h * w * cs;
                y += 0.5 * h * w * sn;
            }
        }
        PathPoint {
            x,
            y,
            heading: wrap(theta(s)),
            curvature: k0 + c * s,
        }
    }

    /// An arc's centre (meaningless for a line).
    pub fn centre(&self) -> (f64, f64) {
        let k = self.curvature;
        let (sn, cs) = self.h0.sin_cos();
        (self.x0 - sn / k, self.y0 + cs / k)
    }

    /// Whether this is a pivot (module doc).
    pub fn is_pivot(&self) -> bool {
        self.len == 0.0
    }

    /// The end point of the piece.
    pub fn end(&self) -> PathPoint {
        self.at(self.len)
    }

    /// Arc length in `[0, len]` of the point nearest to `(x, y)`, and its squared distance.
    pub fn nearest(&self, x: f64, y: f64) -> (f64, f64) {
        let s = if self.dk != 0.0 {
            self.clothoid_nearest(x, y)
        } else if self.curvature == 0.0 {
            let (sn, cs) = self.h0.sin_cos();
            ((x - self.x0) * cs + (y - self.y0) * sn).clamp(0.0, self.len)
        } else {
            let k = self.curvature;
            let (cx, cy) = self.centre();
            let a0 = self.h0 - k.signum() * FRAC_PI_2;
            // Angle swept from the start towards (x, y), in the arc's direction, in [0, 2π).
            let phi = (k.signum() * ((y - cy).atan2(x - cx) - a0)).rem_euclid(TAU);
            let sweep = self.len * k.abs();
            if phi <= sweep {
                phi / k.abs()
            } else if phi - sweep < TAU - phi {
                self.len
            } else {
                0.0
            }
        };
        let p = self.at(s);
        (s, (p.x - x).powi(2) + (p.y - y).powi(2))
    }
}

impl Piece {
    /// A clothoid's nearest point: the best of 17 samples, then Newton on
    /// `g(s) = (p(s) − q)·T(s)`, `g'(s) = 1 + κ(s)·(p(s) − q)·N(s)` (`T`, `N` the unit tangent
    /// and left normal), kept in `[0, len]`.
    fn clothoid_nearest(&self, x: f64, y: f64) -> f64 {
        const SAMPLES: usize = 16;
        let d2 = |s: f64| {
            let p = self.at(s);
            (p.x - x).powi(2) + (p.y - y).powi(2)
        };
        let mut s = (0..=SAMPLES)
            .map(|i| self.len * i as f64 / SAMPLES as f64)
            .min_by(|a, b| d2(*a).total_cmp(&d2(*b)))
            .unwrap_or(0.0);
        for _ in 0..8 {
            let p = self.at(s);
            let (sn, cs) = p.heading.sin_cos();
            let (dx, dy) = (p.x - x, p.y - y);
            let g = dx * cs + dy * sn;
            let dg = 1.0 + p.curvature * (-dx * sn + dy * cs);
            if !(dg > 0.1) {
                break;
            }
            let next = (s - g / dg).clamp(0.0, self.len);
            if (next - s).abs() < 1e-12 {
                break;
            }
            // Newton may only overshoot where the sampling started it far off: then stop.
            if d2(next) <= d2(s) * (1.0 + 1e-9) + 1e-18 {
                s = next;
            } else {
                break;
            }
        }
        s
    }
}

/// Builds consecutive pieces from a pose, as a turtle: each piece starts where the last ended.
#[derive(Debug, Clone)]
pub struct Turtle {
    pub x: f64,
    pub y: f64,
    pub h: f64,
    pub pieces: Vec<Piece>,
}

impl Turtle {
    /// A turtle at `(x, y)` heading `h`.
    pub fn new(x: f64, y: f64, h: f64) -> Self {
        Turtle {
            x,
            y,
            h,
            pieces: Vec::new(),
        }
    }

    /// A straight piece of `len` (nothing for `len` ≤ 1 µm).
    pub fn line(&mut self, len: f64) -> &mut Self {
        if len > 1e-6 {
            self.push(len, 0.0);
        }
        self
    }

    /// An arc of radius `r` turning by `angle` (rad, positive left); nothing for no turn
    /// (however short, an arc that turns is kept: its heading change matters).
    pub fn arc(&mut self, r: f64, angle: f64) -> &mut Self {
        if angle.abs() > 1e-12 && r * angle.abs() > 0.0 {
            self.push(r * angle.abs(), angle.signum() / r);
        }
        self
    }

    /// A turn on the spot by `angle` (rad, positive left): a pivot piece (module doc);
    /// nothing for no turn.
    pub fn pivot(&mut self, angle: f64) -> &mut Self {
        if angle.abs() > 1e-12 {
            self.h += angle;
            self.pieces.push(Piece {
                x0: self.x,
                y0: self.y,
                h0: self.h,
                len: 0.0,
                curvature: 0.0,
                dk: 0.0,
            });
        }
        self
    }

    /// A clothoid of `len` from curvature `k0` to `k1` (nothing for `len` ≤ 1 µm).
    pub fn clothoid(&mut self, k0: f64, k1: f64, len: f64) -> &mut Self {
        if len > 1e-6 {
            self.push_with(len, k0, (k1 - k0) / len);
        }
        self
    }

    fn push(&mut self, len: f64, curvature: f64) -> &mut Self {
        self.push_with(len, curvature, 0.0)
    }

    fn push_with(&mut self, len: f64, curvature: f64, dk: f64) -> &mut Self {
        let p = Piece {
            x0: self.x,
            y0: self.y,
            h0: self.h,
            len,
            curvature,
            dk,
        };
        let e = p.end();
        let turn = curvature * len + 0.5 * dk * len * len;
        (self.x, self.y, self.h) = (e.x, e.y, self.h + turn);
        self.pieces.push(p);
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_half_circle_left_ends_two_radii_to_the_left_heading_back() {
        let mut t = Turtle::new(1.0, 2.0, 0.0);
        t.arc(3.0, PI);
        let e = t.pieces[0].end();
        assert!(
            (e.x - 1.0).abs() < 1e-12 && (e.y - 8.0).abs() < 1e-12,
            "{e:?}"
        );
        assert!(wrap(e.heading - PI).abs() < 1e-12);
        assert!((t.pieces[0].len - 3.0 * PI).abs() < 1e-12);
        // The tangent is the derivative of the position (central difference).
        let p = &t.pieces[0];
        for s in [0.5, 2.0, 7.0] {
            let (a, b) = (p.at(s - 1e-6), p.at(s + 1e-6));
            let h = (b.y - a.y).atan2(b.x - a.x);
            assert!(wrap(h - p.at(s).heading).abs() < 1e-6);
        }
    }

    /// A clothoid from 0 to κ1 over L, against the Fresnel integrals' series
    /// `x = Σ (−1)ⁿ a^{2n} L^{4n+1} / ((2n)!·(4n+1))`, `y = Σ (−1)ⁿ a^{2n+1} L^{4n+3} /
    /// ((2n+1)!·(4n+3))` with `a = κ1/(2L)` (θ = a·s²), summed to 1e-16; its heading and
    /// curvature in closed form; and a clothoid whose curvature does not change is the arc.
    #[test]
    fn a_clothoid_is_where_the_fresnel_series_puts_it() {
        for (k1, l) in [(3.3, 0.1), (1.0, 2.0), (-0.5, 3.0), (2.0, 1.5)] {
            let mut t = Turtle::new(0.0, 0.0, 0.0);
            t.clothoid(0.0, k1, l);
            let p = t.pieces[0];
            let a: f64 = k1 / (2.0 * l);
            let (mut x, mut y, mut fact) = (0.0, 0.0, 1.0);
            for n in 0..30i32 {
                let (e, o) = (2 * n, 2 * n + 1);
                if n > 0 {
                    fact *= f64::from((e - 1) * e);
                }
                let sg = if n % 2 == 0 { 1.0 } else { -1.0 };
                x += sg * a.powi(e) * l.powi(4 * n + 1) / (fact * f64::from(4 * n + 1));
                y += sg * a.powi(o) * l.powi(4 * n + 3) / (fact * f64::from(o * (4 * n + 3)));
            }
            let e = p.end();
            assert!(
                (e.x - x).abs() < 1e-12 && (e.y - y).abs() < 1e-12,
                "{e:?} vs {x}, {y}"
            );
            assert!(
                (e.heading - wrap(a * l * l)).abs() < 1e-12 && (e.curvature - k1).abs() < 1e-12
            );
            assert!((t.h - a * l * l).abs() < 1e-12, "the turtle turns with it");
        }
        let mut arc = Turtle::new(1.0, 2.0, 0.3);
        arc.arc(2.0, 1.2);
        let mut c = Piece {
            dk: 1e-300,
            ..arc.pieces[0]
        };
        c.len = arc.pieces[0].len;
        for s in [0.0, 0.7, 2.4] {
            let (a, b) = (arc.pieces[0].at(s), c.at(s));
            assert!(
                (a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12,
                "{s}"
            );
        }
    }

    /// The nearest point of a clothoid: the foot of the normal through a point off it, found
    /// back (a point `d` along the left normal at `s` projects to `s` for `|d|` under the
    /// radius of curvature), and clamped outside it.
    #[test]
    fn nearest_finds_the_foot_of_the_normal_on_a_clothoid() {
        let mut t = Turtle::new(0.5, -1.0, 1.0);
        t.clothoid(0.2, 2.0, 1.5);
        let p = t.pieces[0];
        for (s, d) in [(0.3, 0.2), (0.9, -0.3), (1.4, 0.1)] {
            let q = p.at(s);
            let (sn, cs) = q.heading.sin_cos();
            let (x, y) = (q.x - d * sn, q.y + d * cs);
            let (got, d2) = p.nearest(x, y);
            assert!((got - s).abs() < 1e-9, "{got} vs {s}");
            assert!((d2 - d * d).abs() < 1e-9);
        }
        let e = p.end();
        assert_eq!(
            p.nearest(e.x + 5.0 * e.heading.cos(), e.y + 5.0 * e.heading.sin())
                .0,
            p.len
        );
    }

    #[test]
    fn nearest_finds_the_point_of_a_right_arc_and_clamps_outside_it() {
        let mut t = Turtle::new(0.0, 0.0, 0.0);
        t.arc(2.0, -PI / 2.0); // centre (0, −2), ends at (2, −2) heading −π/2
        let p = t.pieces[0];
        let (s, d2) = p.nearest(3.0_f64.sqrt() * 0.5 * 3.0, -2.0 + 1.5);
        // 3 m from the centre at 30°: 60° along the arc (s = 2π/3), 1 m off it.
        assert!((s - 2.0 * PI / 3.0).abs() < 1e-9, "{s}");
        assert!((d2 - 1.0).abs() < 1e-9);
        assert_eq!(p.nearest(-5.0, 0.1).0, 0.0);
        assert_eq!(p.nearest(2.1, -6.0).0, p.len);
    }
}
