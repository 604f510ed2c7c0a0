//! The paper's sine-curve reference, as a path parametrised by arc length.
//!
//! In the path frame the curve is
//!
//! ```text
//! y = A·sin(k·x),   k = 2π/λ,   x ∈ [0, length_x]
//! p(x) = (x, A·sin kx),  p′(x) = (1, A·k·cos kx),  p″(x) = (0, −A·k²·sin kx)
//! ```
//!
//! rotated by `heading` and translated to `origin`. The paper drives it by time with a
//! reference heading that is not the tangent (docs/paper.md, defect 2); here the heading is
//! `atan2(y′, x′)` and `κ = (x′y″ − y′x″)/|p′|³`, so `ω_r = κ·v_r` is consistent with eq. (3).

use super::parametric::{Curve, CurvePoint, ParametricPath};
use crate::error::Error;

struct SineCurve {
    a: f64,
    k: f64,
    ox: f64,
    oy: f64,
    cos_h: f64,
    sin_h: f64,
}

impl SineCurve {
    /// Path frame → world frame (rotation by the heading).
    #[inline]
    fn rot(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.cos_h * x - self.sin_h * y,
            self.sin_h * x + self.cos_h * y,
        )
    }
}

impl Curve for SineCurve {
    fn eval(&self, u: f64) -> CurvePoint {
        let (sn, cs) = (self.k * u).sin_cos();
        let (x, y) = self.rot(u, self.a * sn);
        let (dx, dy) = self.rot(1.0, self.a * self.k * cs);
        let (ddx, ddy) = self.rot(0.0, -self.a * self.k * self.k * sn);
        CurvePoint {
            x: self.ox + x,
            y: self.oy + y,
            dx,
            dy,
            ddx,
            ddy,
        }
    }
}

/// The open path `y = amplitude·sin(2π·x/wavelength)`, `x ∈ [0, length_x]` (m), rotated by
/// `heading` (rad) and translated so that `x = 0` is at `(origin_x, origin_y)`.
///
/// ```
/// use furrow_control::reference::{sine, Path};
/// let p = sine(1.0, 10.0, 20.0, 0.0, 0.0, 0.0).unwrap();
/// // Heading at the start: atan(2πA/λ).
/// let h0 = (2.0 * std::f64::consts::PI / 10.0f64).atan();
/// assert!((p.at(0.0).heading - h0).abs() < 1e-12);
/// assert!(sine(1.0, 0.0, 20.0, 0.0, 0.0, 0.0).is_err());
/// ```
pub fn sine(
    amplitude: f64,
    wavelength: f64,
    length_x: f64,
    origin_x: f64,
    origin_y: f64,
    heading: f64,
) -> Result<ParametricPath, Error> {
    if !(wavelength.is_finite() && wavelength > 0.0) {
        return Err(Error::Path(format!(
            "sine wavelength must be a finite number > 0 (m), got {wavelength}"
        )));
    }
    if !(length_x.is_finite() && length_x > 0.0) {
        return Err(Error::Path(format!(
            "sine length_x must be a finite number > 0 (m), got {length_x}"
        )));
    }
    if !amplitude.is_finite() {
        return Err(Error::Path(format!(
            "sine amplitude must be finite (m), got {amplitude}"
        )));
    }
    if !(origin_x.is_finite() && origin_y.is_finite()) {
        return Err(Error::Path(format!(
            "sine origin must be finite, got ({origin_x}, {origin_y})"
        )));
    }
    if !heading.is_finite() {
        return Err(Error::Path(format!(
            "sine heading must be finite (rad), got {heading}"
        )));
    }
    let (sin_h, cos_h) = heading.sin_cos();
    let curve = SineCurve {
        a: amplitude,
        k: std::f64::consts::TAU / wavelength,
        ox: origin_x,
        oy: origin_y,
        cos_h,
        sin_h,
    };
    ParametricPath::new(curve, 0.0, length_x, false).map_err(|e| e.within("sine path"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::wrap;
    use crate::reference::Path;
    use proptest::prelude::*;
    use std::f64::consts::{PI, TAU};

    /// Independent arc length `∫₀^x √(1 + (A·k·cos kw)²) dw` by composite Simpson with
    /// 2·10⁴ steps per metre of x (error ~h⁴·f⁗/180 ≈ 1e-18 per metre, far below the 1e-9
    /// target).
    fn simpson_arc(a: f64, lambda: f64, x: f64) -> f64 {
        let k = TAU / lambda;
        let f = |w: f64| (1.0 + (a * k * (k * w).cos()).powi(2)).sqrt();
        let n = 2 * ((x * 1e4).ceil() as usize).max(1);
        let h = x / n as f64;
        let mut sum = f(0.0) + f(x);
        for i in 1..n {
            sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    }

    /// One wavelength's arc length against a 10⁶-step trapezoid (spectrally accurate for a
    /// periodic integrand over a full period, so the reference is exact to rounding).
    #[test]
    fn arc_length_of_one_wavelength() {
        let (a, lambda) = (1.0, 10.0);
        let p = sine(a, lambda, lambda, 0.0, 0.0, 0.0).unwrap();
        let k = TAU / lambda;
        let n = 1_000_000;
        let h = lambda / n as f64;
        let f = |w: f64| (1.0 + (a * k * (k * w).cos()).powi(2)).sqrt();
        let mut sum = 0.5 * (f(0.0) + f(lambda));
        for i in 1..n {
            sum += f(i as f64 * h);
        }
        let want = sum * h;
        assert!((p.length() - want).abs() < 1e-9, "{} vs {want}", p.length());
    }

    /// `at(s)` at independently computed arc lengths lands on the curve point of that x,
    /// within 1e-9 m, on a rotated and translated sine.
    #[test]
    fn position_error_below_a_nanometre() {
        let (a, lambda, hd, ox, oy) = (1.0, 10.0, 0.3, 5.0, -2.0);
        let p = sine(a, lambda, 30.0, ox, oy, hd).unwrap();
        let k = TAU / lambda;
        let mut s = 0.0;
        let mut x0 = 0.0;
        for i in 1..=12 {
            let x = i as f64 * 2.5 - 0.3 * (i % 3) as f64;
            // Segment by segment, so Simpson's step stays fine.
            s += simpson_arc(a, lambda, x) - simpson_arc(a, lambda, x0);
            x0 = x;
            let q = p.at(s);
            let (lx, ly) = (x, a * (k * x).sin());
            let (wx, wy) = (
                ox + hd.cos() * lx - hd.sin() * ly,
                oy + hd.sin() * lx + hd.cos() * ly,
            );
            let err = (q.x - wx).hypot(q.y - wy);
            assert!(err < 1e-9, "x={x}: error {err:e} m");
        }
    }

    /// Heading at x = 0 is atan(2πA/λ) (+ the rotation); curvature at the crest x = λ/4 is
    /// −A·(2π/λ)² (the tangent is level there, so κ = y″); at x = λ/2 the curve is straight
    /// for an instant (inflection, κ = 0).
    #[test]
    fn heading_and_curvature_against_closed_form() {
        let (a, lambda) = (0.5, 8.0);
        for hd in [0.0, 1.0, -2.5] {
            let p = sine(a, lambda, 16.0, 0.0, 0.0, hd).unwrap();
            let h0 = (TAU * a / lambda).atan() + hd;
            assert!(wrap(p.at(0.0).heading - h0).abs() < 1e-12);
            let crest = simpson_arc(a, lambda, lambda / 4.0);
            let c = p.at(crest);
            let kc = -a * (TAU / lambda).powi(2);
            assert!((c.curvature - kc).abs() < 1e-9, "{} vs {kc}", c.curvature);
            assert!(wrap(c.heading - hd).abs() < 1e-9);
            let inflection = simpson_arc(a, lambda, lambda / 2.0);
            assert!(p.at(inflection).curvature.abs() < 1e-9);
        }
    }

    /// A robot driving 0.3 m to the left of the sine, tracked with its previous projection as hint:
    /// the projection moves forward continuously and agrees with the global projection.
    #[test]
    fn tracked_projection_is_continuous() {
        let p = sine(1.0, 10.0, 40.0, 0.0, 0.0, 0.0).unwrap();
        // Before the start, on the extension of the start tangent: s = (q − p(0))·t(0).
        let mut hint = p.project(-1.0, 0.0, None);
        let want = -(TAU / 10.0f64).atan().cos();
        assert!(
            (hint - want).abs() < 1e-12,
            "before the start: {hint} vs {want}"
        );
        let mut prev = hint;
        for i in 0..2000 {
            let s = i as f64 * 0.025;
            let q = p.at(s);
            let (x, y) = (q.x - 0.3 * q.heading.sin(), q.y + 0.3 * q.heading.cos());
            hint = p.project(x, y, Some(hint));
            assert!((hint - s).abs() < 1e-9, "step {i}: {hint} vs {s}");
            assert!(hint >= prev - 1e-12);
            prev = hint;
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(sine(1.0, -1.0, 10.0, 0.0, 0.0, 0.0)
            .unwrap_err()
            .to_string()
            .contains("wavelength"));
        assert!(sine(1.0, 1.0, 0.0, 0.0, 0.0, 0.0)
            .unwrap_err()
            .to_string()
            .contains("length_x"));
        assert!(sine(f64::NAN, 1.0, 1.0, 0.0, 0.0, 0.0)
            .unwrap_err()
            .to_string()
            .contains("amplitude"));
        assert!(sine(1.0, 1.0, 1.0, 0.0, 0.0, f64::INFINITY)
            .unwrap_err()
            .to_string()
            .contains("heading"));
        // A = 0 is a straight line of length length_x.
        let flat = sine(0.0, 1.0, 7.0, 0.0, 0.0, PI / 2.0).unwrap();
        assert!((flat.length() - 7.0).abs() < 1e-12);
    }

    proptest! {
        /// Without a hint the projection is the global nearest point: no sample of the true
        /// curve (4001 points, computed from the formula, not the table) is nearer, and the
        /// result is never NaN.
        #[test]
        fn projection_is_nearest(
            a in 0.0f64..3.0,
            lambda in 2.0f64..20.0,
            hd in -PI..PI,
            u in -0.2f64..1.2,
            off in -4.0f64..4.0,
        ) {
            let len = 30.0;
            let p = sine(a, lambda, len, 1.0, 2.0, hd).unwrap();
            let k = TAU / lambda;
            let (c, sn) = (hd.cos(), hd.sin());
            let world = |lx: f64, ly: f64| (1.0 + c * lx - sn * ly, 2.0 + sn * lx + c * ly);
            let (qx, qy) = world(u * len, a * (k * u * len).sin() + off);
            let s = p.project(qx, qy, None);
            prop_assert!(s.is_finite());
            let r = p.at(s);
            let d = (qx - r.x).hypot(qy - r.y);
            for j in 0..=4000 {
                let x = len * j as f64 / 4000.0;
                let (sx, sy) = world(x, a * (k * x).sin());
                let dj = (qx - sx).hypot(qy - sy);
                prop_assert!(d <= dj + 1e-9, "s={} d={} but sample x={} is at {}", s, d, x, dj);
            }
        }
    }
}
