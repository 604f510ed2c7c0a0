//! The pieces a route is made of: straight lines and circular arcs, in closed form.
//!
//! A piece starts at `(x0, y0)` with heading `h0`; at arc length `s ∈ [0, len]`:
//!
//! ```text
//! line:  p(s) = p0 + s·(cos h0, sin h0),                       θ(s) = h0,            κ = 0
//! arc:   p(s) = c + r·(cos(a0 + σs/r), sin(a0 + σs/r)),        θ(s) = h0 + σs/r,     κ = σ/r
//!        c = p0 + σr·(−sin h0, cos h0),  a0 = h0 − σπ/2        (σ = +1 left, −1 right)
//! ```
//!
//! A pivot (a turn on the spot, which a differential-drive robot can make) is a line of no
//! length whose `h0` differs from the end heading of the piece before it: the robot stops
//! there and turns to `h0`.

use crate::angle::wrap;
use crate::geometry::PathPoint;
use std::f64::consts::{FRAC_PI_2, TAU};

/// A line or an arc of a route.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    pub x0: f64,
    pub y0: f64,
    pub h0: f64,
    /// Arc length (m, > 0; 0 for a pivot).
    pub len: f64,
    /// Signed curvature (1/m): 0 for a line, `σ/r` for an arc.
    pub curvature: f64,
}

impl Piece {
    /// The point at `s` (not clamped: beyond the ends a line extrapolates, an arc goes on).
    pub fn at(&self, s: f64) -> PathPoint {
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
        let s = if self.curvature == 0.0 {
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
            });
        }
        self
    }

    fn push(&mut self, len: f64, curvature: f64) -> &mut Self {
        {
            let p = Piece {
                x0: self.x,
                y0: self.y,
                h0: self.h,
                len,
                curvature,
            };
            let e = p.end();
            (self.x, self.y, self.h) = (e.x, e.y, self.h + curvature * len);
            self.pieces.push(p);
        }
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
