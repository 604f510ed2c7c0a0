//! A circle driven at constant curvature: the paper's simulation and field-test path,
//! generated consistently with eq. (3).
//!
//! With centre `c`, radius `r`, start angle `a₀` and direction `σ = +1` (counter-clockwise) or
//! `−1` (clockwise):
//!
//! ```text
//! a(s) = a₀ + σ·s/r,   p(s) = c + r·(cos a, sin a),   θ(s) = a + σ·π/2,   κ = σ/r
//! ```
//!
//! The paper prints `x_r = 2cos t, y_r = 2sin t` with `θ_r = t` (docs/paper.md, defect 2); here
//! the heading is the tangent `t + π/2`.

use super::projection::wrap_period;
use super::Path;
use crate::angle::wrap;
use crate::error::Error;
use crate::geometry::PathPoint;
use std::f64::consts::{FRAC_PI_2, TAU};

/// A closed circular path; `s = 0` at `centre + r·(cos a₀, sin a₀)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    cx: f64,
    cy: f64,
    r: f64,
    a0: f64,
    /// `+1` counter-clockwise, `−1` clockwise.
    sigma: f64,
}

impl Circle {
    /// A circle of `radius` (m) around `(cx, cy)`, starting at polar angle `start_angle_rad`,
    /// driven counter-clockwise (`ccw`, turning left) or clockwise.
    ///
    /// ```
    /// use furrow_control::reference::{Circle, Path};
    /// let c = Circle::new(0.0, 0.0, 2.0, 0.0, true).unwrap();
    /// let p = c.at(0.0);
    /// assert_eq!((p.x, p.y), (2.0, 0.0));
    /// assert!((p.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-15); // tangent, not 0
    /// assert!(Circle::new(0.0, 0.0, -2.0, 0.0, true).is_err());
    /// ```
    pub fn new(
        cx: f64,
        cy: f64,
        radius: f64,
        start_angle_rad: f64,
        ccw: bool,
    ) -> Result<Circle, Error> {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(Error::Path(format!(
                "circle radius must be a finite number > 0 (m), got {radius}"
            )));
        }
        if !(cx.is_finite() && cy.is_finite()) {
            return Err(Error::Path(format!(
                "circle centre must be finite, got ({cx}, {cy})"
            )));
        }
        if !start_angle_rad.is_finite() {
            return Err(Error::Path(format!(
                "circle start angle must be finite (rad), got {start_angle_rad}"
            )));
        }
        Ok(Circle {
            cx,
            cy,
            r: radius,
            a0: start_angle_rad,
            sigma: if ccw { 1.0 } else { -1.0 },
        })
    }

    /// Centre `(x, y)` (m).
    pub fn center(&self) -> (f64, f64) {
        (self.cx, self.cy)
    }

    /// Radius (m).
    pub fn radius(&self) -> f64 {
        self.r
    }

    /// Whether the circle is driven counter-clockwise.
    pub fn is_ccw(&self) -> bool {
        self.sigma > 0.0
    }
}

impl Path for Circle {
    fn length(&self) -> f64 {
        TAU * self.r
    }

    fn is_closed(&self) -> bool {
        true
    }

    fn at(&self, s: f64) -> PathPoint {
        // Wrap first so that many laps do not cost precision in the angle.
        let s = if s.is_finite() {
            wrap_period(s, self.length())
        } else {
            s
        };
        let a = self.a0 + self.sigma * s / self.r;
        let (sn, cs) = a.sin_cos();
        PathPoint {
            x: self.cx + self.r * cs,
            y: self.cy + self.r * sn,
            heading: wrap(a + self.sigma * FRAC_PI_2),
            curvature: self.sigma / self.r,
        }
    }

    fn curvature(&self, _s: f64) -> f64 {
        self.sigma / self.r
    }

    /// Closed form: the nearest point is at the polar angle of `(x, y)` about the centre.
    /// With a hint, the lap nearest the hint is returned; the centre itself (equidistant from
    /// every point) returns the hint.
    fn project(&self, x: f64, y: f64, s_hint: Option<f64>) -> f64 {
        let hint = s_hint.filter(|h| h.is_finite());
        let (dx, dy) = (x - self.cx, y - self.cy);
        if !(dx.is_finite() && dy.is_finite()) || (dx == 0.0 && dy == 0.0) {
            return hint.unwrap_or(0.0);
        }
        let len = self.length();
        let phi = dy.atan2(dx);
        let s0 = wrap_period(self.r * self.sigma * (phi - self.a0), len);
        match hint {
            Some(h) => {
                let laps = ((h - s0) / len).round();
                let s = s0 + laps * len;
                if s.is_finite() {
                    s
                } else {
                    h
                }
            }
            None => s0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::cross_track;
    use std::f64::consts::PI;

    /// `at(s)` against the closed form, both directions, including negative s and many laps.
    #[test]
    fn at_matches_closed_form() {
        let (cx, cy, r, a0) = (3.0, -1.0, 7.0, 0.4);
        for ccw in [true, false] {
            let c = Circle::new(cx, cy, r, a0, ccw).unwrap();
            let sg = if ccw { 1.0 } else { -1.0 };
            assert!((c.length() - 2.0 * PI * r).abs() < 1e-12);
            for k in -40..40 {
                let s = k as f64 * 1.37;
                let p = c.at(s);
                let a = a0 + sg * s / r;
                assert!((p.x - (cx + r * a.cos())).abs() < 1e-12, "s={s}");
                assert!((p.y - (cy + r * a.sin())).abs() < 1e-12, "s={s}");
                assert!(wrap(p.heading - (a + sg * PI / 2.0)).abs() < 1e-12, "s={s}");
                assert_eq!(p.curvature, sg / r);
            }
            // 1000 laps later the point is the same (closed path; s taken modulo L).
            let p0 = c.at(1.0);
            let p1 = c.at(1.0 + 1000.0 * c.length());
            assert!((p0.x - p1.x).abs() < 1e-9 && (p0.y - p1.y).abs() < 1e-9);
        }
    }

    /// Points inside, outside and "behind" the start project to their polar angle.
    #[test]
    fn projection_matches_polar_angle() {
        let c = Circle::new(1.0, 2.0, 5.0, PI / 2.0, true).unwrap();
        let cw = Circle::new(1.0, 2.0, 5.0, PI / 2.0, false).unwrap();
        for rho in [0.1, 2.5, 4.999, 5.0, 7.0, 50.0] {
            for k in 0..36 {
                let phi = -PI + 0.1 + k as f64 * (2.0 * PI / 36.0);
                let (x, y) = (1.0 + rho * phi.cos(), 2.0 + rho * phi.sin());
                // ccw from the top: s = r·(φ − π/2) mod 2πr; cw: s = r·(π/2 − φ) mod 2πr.
                let want = (5.0 * (phi - PI / 2.0)).rem_euclid(c.length());
                let got = c.project(x, y, None);
                assert!(
                    (got - want).abs() < 1e-9,
                    "ccw rho={rho} phi={phi}: {got} vs {want}"
                );
                let want = (5.0 * (PI / 2.0 - phi)).rem_euclid(cw.length());
                let got = cw.project(x, y, None);
                let d = (got - want).abs();
                assert!(
                    d < 1e-9 || (d - cw.length()).abs() < 1e-9,
                    "cw: {got} vs {want}"
                );
                // A hint on the third lap keeps the lap count.
                let h = 2.0 * c.length() + want + 0.2;
                let got = cw.project(x, y, Some(h));
                assert!(
                    (got - (h - 0.2)).abs() < 1e-9,
                    "cw hinted: {got} vs {}",
                    h - 0.2
                );
            }
        }
        // Just behind the start (ccw): the last metre of the lap, or -1 with a hint of 0.
        let (x, y) = (
            1.0 + 5.0 * (PI / 2.0 - 0.2).cos(),
            2.0 + 5.0 * (PI / 2.0 - 0.2).sin(),
        );
        assert!((c.project(x, y, None) - (c.length() - 1.0)).abs() < 1e-9);
        assert!((c.project(x, y, Some(0.0)) + 1.0).abs() < 1e-9);
        // The centre is equidistant from everything: the hint is kept.
        assert_eq!(c.project(1.0, 2.0, Some(3.0)), 3.0);
    }

    /// Left of the direction of travel is positive: the inside of a ccw circle, the outside
    /// of a cw one.
    #[test]
    fn cross_track_sign() {
        let ccw = Circle::new(0.0, 0.0, 2.0, 0.0, true).unwrap();
        let cw = Circle::new(0.0, 0.0, 2.0, 0.0, false).unwrap();
        for (x, y, want_ccw) in [(1.5, 0.0, 0.5), (0.0, 2.3, -0.3), (-1.0, 0.0, 1.0)] {
            let s = ccw.project(x, y, None);
            assert!((cross_track(&ccw, x, y, s) - want_ccw).abs() < 1e-12);
            let s = cw.project(x, y, None);
            assert!((cross_track(&cw, x, y, s) + want_ccw).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = Circle::new(0.0, 0.0, r, 0.0, true).unwrap_err();
            assert!(e.to_string().contains("radius"), "{e}");
        }
        assert!(Circle::new(f64::NAN, 0.0, 1.0, 0.0, true).is_err());
        assert!(Circle::new(0.0, 0.0, 1.0, f64::INFINITY, true).is_err());
    }
}
