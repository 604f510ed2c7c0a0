//! An agricultural A-B line: the straight row a guidance system is taught by driving to point
//! A and point B.
//!
//! ```text
//! p(s) = A + s·t,   t = (B − A)/|B − A|,   θ = atan2(t_y, t_x),   κ = 0
//! ```
//!
//! `s = 0` at A and the nominal length is `|AB|`, but the line extends both ways: rows run on
//! past the two points that defined them, and a robot before A still sees its lateral error.

use super::Path;
use crate::error::Error;
use crate::geometry::PathPoint;

/// A straight A-B line (open path; `at` extrapolates before A and past B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    ax: f64,
    ay: f64,
    /// Unit direction A→B.
    tx: f64,
    ty: f64,
    len: f64,
    heading: f64,
}

impl Line {
    /// The line from A = `(ax, ay)` towards B = `(bx, by)`.
    ///
    /// ```
    /// use furrow_control::reference::{Line, Path};
    /// let ab = Line::new(0.0, 0.0, 3.0, 4.0).unwrap();
    /// assert_eq!(ab.length(), 5.0);
    /// assert!((ab.project(-3.0, -4.0, None) + 5.0).abs() < 1e-12); // behind A
    /// assert!(Line::new(1.0, 1.0, 1.0, 1.0).is_err());
    /// ```
    pub fn new(ax: f64, ay: f64, bx: f64, by: f64) -> Result<Line, Error> {
        if ![ax, ay, bx, by].iter().all(|v| v.is_finite()) {
            return Err(Error::Path(format!(
                "A-B line points must be finite, got A = ({ax}, {ay}), B = ({bx}, {by})"
            )));
        }
        let (dx, dy) = (bx - ax, by - ay);
        let len = dx.hypot(dy);
        if !len.is_finite() {
            return Err(Error::Path(format!(
                "A-B line points are too far apart to compute with, A = ({ax}, {ay}), \
                 B = ({bx}, {by}); use local coordinates (m) near the field"
            )));
        }
        if len == 0.0 {
            return Err(Error::Path(format!(
                "A-B line needs two distinct points, got A = B = ({ax}, {ay}); \
                 record B further along the row"
            )));
        }
        Ok(Line {
            ax,
            ay,
            tx: dx / len,
            ty: dy / len,
            len,
            heading: dy.atan2(dx),
        })
    }

    /// Point A `(x, y)`.
    pub fn a(&self) -> (f64, f64) {
        (self.ax, self.ay)
    }

    /// Point B `(x, y)`.
    pub fn b(&self) -> (f64, f64) {
        (self.ax + self.len * self.tx, self.ay + self.len * self.ty)
    }
}

impl Path for Line {
    fn length(&self) -> f64 {
        self.len
    }

    fn is_closed(&self) -> bool {
        false
    }

    fn at(&self, s: f64) -> PathPoint {
        PathPoint {
            x: self.ax + s * self.tx,
            y: self.ay + s * self.ty,
            heading: self.heading,
            curvature: 0.0,
        }
    }

    fn curvature(&self, _s: f64) -> f64 {
        0.0
    }

    /// Closed form `s = (q − A)·t`; the hint is not needed (a line has one nearest point).
    fn project(&self, x: f64, y: f64, s_hint: Option<f64>) -> f64 {
        let s = (x - self.ax) * self.tx + (y - self.ay) * self.ty;
        if s.is_finite() {
            s
        } else {
            s_hint.filter(|h| h.is_finite()).unwrap_or(0.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::cross_track;

    /// A 3-4-5 line: t = (0.6, 0.8), left normal n = (−0.8, 0.6).
    fn l345() -> Line {
        Line::new(1.0, 1.0, 4.0, 5.0).unwrap()
    }

    #[test]
    fn at_is_a_plus_s_t_and_extrapolates() {
        let l = l345();
        assert_eq!(l.length(), 5.0);
        assert!(!l.is_closed());
        for s in [-10.0, 0.0, 2.5, 5.0, 17.0] {
            let p = l.at(s);
            assert!((p.x - (1.0 + 0.6 * s)).abs() < 1e-12 && (p.y - (1.0 + 0.8 * s)).abs() < 1e-12);
            assert!((p.heading - 0.8f64.atan2(0.6)).abs() < 1e-15);
            assert_eq!(p.curvature, 0.0);
        }
        let (bx, by) = l.b();
        assert!((bx - 4.0).abs() < 1e-12 && (by - 5.0).abs() < 1e-12);
    }

    /// q = A + a·t + c·n projects to a whatever a is (before A, on AB, past B), and its
    /// cross-track error is c (positive on the left).
    #[test]
    fn projection_and_cross_track_match_closed_form() {
        let l = l345();
        for a in [-7.0, -0.1, 0.0, 1.3, 5.0, 9.0] {
            for c in [-2.0, -0.01, 0.0, 0.5, 3.0] {
                let (x, y) = (1.0 + 0.6 * a - 0.8 * c, 1.0 + 0.8 * a + 0.6 * c);
                let s = l.project(x, y, None);
                assert!((s - a).abs() < 1e-12, "a={a} c={c}: {s}");
                assert_eq!(l.project(x, y, Some(100.0)), s, "the hint does not matter");
                assert!((cross_track(&l, x, y, s) - c).abs() < 1e-12, "a={a} c={c}");
            }
        }
    }

    #[test]
    fn rejects_degenerate_lines() {
        let e = Line::new(2.0, 3.0, 2.0, 3.0).unwrap_err();
        assert!(e.to_string().contains("distinct"), "{e}");
        assert!(Line::new(0.0, f64::NAN, 1.0, 1.0).is_err());
        // |AB| overflows: refused rather than producing NaN directions.
        let e = Line::new(-1e308, 0.0, 1e308, 0.0).unwrap_err();
        assert!(e.to_string().contains("too far apart"), "{e}");
    }
}
