//! Any smooth parametric curve `p(u)`, `u ∈ [u₀, u₁]`, re-parametrised by arc length.
//!
//! ```text
//! s(u) = ∫_{u₀}^{u} |p′(w)| dw
//! θ    = atan2(y′, x′)
//! κ    = (x′·y″ − y′·x″) / |p′|³
//! ```
//!
//! At construction `s(u)` is tabulated on cells refined until 5-point Gauss–Legendre on a
//! cell agrees with the sum over its two halves to 1e-13 (relative, or rounding level) and the
//! tangent turns by at most 0.05 rad within the cell; the sum of the halves, whose error is
//! about 2⁻¹⁰ of that difference, is kept. `at(s)` inverts the table: binary search for the cell, a
//! cubic Hermite guess (`du/ds = 1/|p′|` is known at both nodes), then bracketed Newton steps
//! on `s(u) − s = 0` with `ds/du = |p′(u)|`. Heading and curvature are then evaluated exactly
//! at that `u` from `p′`, `p″`, so they are as accurate as the curve, not the table.

use super::projection::{project_scanned, wrap_period, Scan};
use super::Path;
use crate::error::Error;
use crate::geometry::PathPoint;

/// A curve point with its first and second derivatives with respect to the parameter `u`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurvePoint {
    pub x: f64,
    pub y: f64,
    /// `x′(u)`.
    pub dx: f64,
    /// `y′(u)`.
    pub dy: f64,
    /// `x″(u)`.
    pub ddx: f64,
    /// `y″(u)`.
    pub ddy: f64,
}

/// A smooth parametric curve: `p(u)`, `p′(u)`, `p″(u)`.
///
/// It must be regular (`p′ ≠ 0`) on its interval; derivatives must be exact (they give the
/// heading and curvature of the path).
pub trait Curve: Send + Sync {
    /// The point and derivatives at parameter `u`.
    fn eval(&self, u: f64) -> CurvePoint;
}

/// A [`Curve`] from three closures.
struct FnCurve<P, D, DD> {
    p: P,
    dp: D,
    ddp: DD,
}

impl<P, D, DD> Curve for FnCurve<P, D, DD>
where
    P: Fn(f64) -> (f64, f64) + Send + Sync,
    D: Fn(f64) -> (f64, f64) + Send + Sync,
    DD: Fn(f64) -> (f64, f64) + Send + Sync,
{
    fn eval(&self, u: f64) -> CurvePoint {
        let (x, y) = (self.p)(u);
        let (dx, dy) = (self.dp)(u);
        let (ddx, ddy) = (self.ddp)(u);
        CurvePoint {
            x,
            y,
            dx,
            dy,
            ddx,
            ddy,
        }
    }
}

/// Largest tangent turn within one table cell (rad): keeps the Hermite guess of `u(s)` good
/// and gives the curvature bound used for the projection's scan spacing.
const MAX_CELL_TURN: f64 = 0.05;
/// Cell acceptance: GL5 on the cell vs. on its halves, relative.
const CELL_RTOL: f64 = 1e-13;
/// Refusing curves that need more cells than this bounds memory (16 bytes per cell × 3).
const MAX_CELLS: usize = 1 << 21;

/// Gauss–Legendre 5-point nodes and weights on [−1, 1] (exact for degree 9).
const GL_X: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683_1,
    0.0,
    0.538_469_310_105_683_1,
    0.906_179_845_938_664,
];
const GL_W: [f64; 5] = [
    0.236_926_885_056_189_08,
    0.478_628_670_499_366_47,
    0.568_888_888_888_888_9,
    0.478_628_670_499_366_47,
    0.236_926_885_056_189_08,
];

/// A path through a smooth parametric curve, parametrised by arc length.
///
/// ```
/// use furrow_control::reference::{ParametricPath, Path};
/// // A unit circle from its parametrisation u ↦ (cos u, sin u): length 2π, curvature 1.
/// let c = ParametricPath::from_fns(
///     |u: f64| (u.cos(), u.sin()),
///     |u: f64| (-u.sin(), u.cos()),
///     |u: f64| (-u.cos(), -u.sin()),
///     0.0,
///     std::f64::consts::TAU,
///     true,
/// )
/// .unwrap();
/// assert!((c.length() - std::f64::consts::TAU).abs() < 1e-12);
/// assert!((c.at(1.0).curvature - 1.0).abs() < 1e-12);
/// ```
pub struct ParametricPath {
    curve: Box<dyn Curve>,
    /// Table nodes `u_k`, increasing, from `u₀` to `u₁`.
    u: Vec<f64>,
    /// `s(u_k)`.
    s: Vec<f64>,
    /// `|p′(u_k)|`.
    speed: Vec<f64>,
    closed: bool,
    len: f64,
    /// Walk spacing for the projection (m).
    step: f64,
    /// Longest table cell (m), the projection's scan gap.
    max_gap: f64,
    start: PathPoint,
    end: PathPoint,
}

impl std::fmt::Debug for ParametricPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParametricPath")
            .field("length", &self.len)
            .field("closed", &self.closed)
            .field("u", &(self.u[0], self.u[self.u.len() - 1]))
            .field("cells", &(self.u.len() - 1))
            .finish()
    }
}

impl ParametricPath {
    /// The curve on `[u0, u1]`. A closed path needs `p(u1) = p(u0)` with the same tangent
    /// direction.
    pub fn new(
        curve: impl Curve + 'static,
        u0: f64,
        u1: f64,
        closed: bool,
    ) -> Result<ParametricPath, Error> {
        Self::with_breaks(curve, &[u0, u1], closed)
    }

    /// As [`ParametricPath::new`] from closures `p(u)`, `p′(u)`, `p″(u)`.
    pub fn from_fns<P, D, DD>(
        p: P,
        dp: D,
        ddp: DD,
        u0: f64,
        u1: f64,
        closed: bool,
    ) -> Result<ParametricPath, Error>
    where
        P: Fn(f64) -> (f64, f64) + Send + Sync + 'static,
        D: Fn(f64) -> (f64, f64) + Send + Sync + 'static,
        DD: Fn(f64) -> (f64, f64) + Send + Sync + 'static,
    {
        Self::new(FnCurve { p, dp, ddp }, u0, u1, closed)
    }

    /// The curve on `[breaks[0], breaks[last]]`, where the curve is smooth between
    /// consecutive breaks but possibly not across them (the knots of a spline): table cells
    /// never straddle a break, so the quadrature stays accurate.
    pub fn with_breaks(
        curve: impl Curve + 'static,
        breaks: &[f64],
        closed: bool,
    ) -> Result<ParametricPath, Error> {
        if breaks.len() < 2 {
            return Err(Error::Path(format!(
                "a parametric path needs a parameter interval [u0, u1], got {} break(s)",
                breaks.len()
            )));
        }
        if let Some(b) = breaks.iter().find(|b| !b.is_finite()) {
            return Err(Error::Path(format!(
                "parameter interval bounds must be finite, got {b}"
            )));
        }
        if let Some(w) = breaks.windows(2).find(|w| w[1] <= w[0]) {
            return Err(Error::Path(format!(
                "parameter breaks must increase, got {} then {}; give u0 < u1",
                w[0], w[1]
            )));
        }
        let curve: Box<dyn Curve> = Box::new(curve);
        let (u, s, speed, kmax) = tabulate(curve.as_ref(), breaks)?;
        let len = s[s.len() - 1];
        if !(len.is_finite() && len > 0.0) {
            return Err(Error::Path(format!(
                "the curve's arc length must be finite and > 0, got {len}"
            )));
        }
        let max_gap = s.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        let mut path = ParametricPath {
            max_gap,
            curve,
            u,
            s,
            speed,
            closed,
            len,
            step: (0.1 / kmax).min(len / 64.0).max(len / 200_000.0),
            start: PathPoint::default(),
            end: PathPoint::default(),
        };
        path.start = path.point_at_u(breaks[0]);
        path.end = path.point_at_u(breaks[breaks.len() - 1]);
        if closed {
            let gap = (path.end.x - path.start.x).hypot(path.end.y - path.start.y);
            if gap.is_nan() || gap > 1e-9 * len.max(1.0) {
                return Err(Error::Path(format!(
                    "a closed curve must end where it starts: p(u0) = ({}, {}), p(u1) = ({}, {}); \
                     fix the curve or build it as an open path",
                    path.start.x, path.start.y, path.end.x, path.end.y
                )));
            }
            let turn = crate::angle::wrap(path.end.heading - path.start.heading);
            if turn.is_nan() || turn.abs() > 1e-6 {
                return Err(Error::Path(format!(
                    "a closed curve must be smooth where it closes: heading {} rad at u0 but {} \
                     rad at u1",
                    path.start.heading, path.end.heading
                )));
            }
        }
        Ok(path)
    }

    /// The parameter interval `(u0, u1)`.
    pub fn u_range(&self) -> (f64, f64) {
        (self.u[0], self.u[self.u.len() - 1])
    }

    /// The underlying curve.
    pub fn curve(&self) -> &dyn Curve {
        self.curve.as_ref()
    }

    /// Arc length `s(u)` from `u0` (`u` clamped to the parameter interval).
    pub fn s_at_u(&self, u: f64) -> f64 {
        let (u0, u1) = self.u_range();
        if u.is_nan() {
            return 0.0;
        }
        let u = u.clamp(u0, u1);
        let k = self.cell_of(&self.u, u);
        self.s[k] + self.gl5(self.u[k], u)
    }

    /// Parameter `u(s)` for `0 ≤ s ≤ length` (clamped); the inverse of [`Self::s_at_u`].
    pub fn u_at_s(&self, s: f64) -> f64 {
        if s.is_nan() {
            return self.u[0];
        }
        let s = s.clamp(0.0, self.len);
        let k = self.cell_of(&self.s, s);
        let (ua, ub) = (self.u[k], self.u[k + 1]);
        let (sa, sb) = (self.s[k], self.s[k + 1]);
        let h = sb - sa;
        if h.is_nan() || h <= 0.0 {
            return ua;
        }
        // Cubic Hermite guess for u(s) with du/ds = 1/|p′| at both nodes.
        let t = (s - sa) / h;
        let (t2, t3) = (t * t, t * t * t);
        let guess = (2.0 * t3 - 3.0 * t2 + 1.0) * ua
            + (t3 - 2.0 * t2 + t) * h / self.speed[k]
            + (-2.0 * t3 + 3.0 * t2) * ub
            + (t3 - t2) * h / self.speed[k + 1];
        let (mut lo, mut hi) = (ua, ub);
        let mut u = guess.clamp(ua, ub);
        let tol = 1e-12_f64.max(8.0 * f64::EPSILON * self.len);
        for _ in 0..20 {
            let g = sa + self.gl5(ua, u) - s;
            if g.abs() <= tol {
                break;
            }
            if g > 0.0 {
                hi = u;
            } else {
                lo = u;
            }
            let p = self.curve.eval(u);
            let newton = u - g / p.dx.hypot(p.dy);
            let next = if newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if next == u {
                break;
            }
            u = next;
        }
        u
    }

    /// Position, heading and curvature of the curve at parameter `u` (not clamped).
    pub fn point_at_u(&self, u: f64) -> PathPoint {
        let p = self.curve.eval(u);
        let sp = p.dx.hypot(p.dy);
        PathPoint {
            x: p.x,
            y: p.y,
            heading: p.dy.atan2(p.dx),
            curvature: (p.dx * p.ddy - p.dy * p.ddx) / (sp * sp * sp),
        }
    }

    /// Index `k` of the table cell `[t_k, t_{k+1}]` holding `v` (`t` increasing).
    fn cell_of(&self, t: &[f64], v: f64) -> usize {
        t.partition_point(|&w| w <= v)
            .saturating_sub(1)
            .min(t.len() - 2)
    }

    fn gl5(&self, a: f64, b: f64) -> f64 {
        gl5(self.curve.as_ref(), a, b)
    }
}

fn speed_at(c: &dyn Curve, u: f64) -> f64 {
    let p = c.eval(u);
    p.dx.hypot(p.dy)
}

/// `∫_a^b |p′(u)| du` by 5-point Gauss–Legendre.
fn gl5(c: &dyn Curve, a: f64, b: f64) -> f64 {
    let half = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    let mut sum = 0.0;
    for (x, w) in GL_X.iter().zip(GL_W) {
        sum += w * speed_at(c, mid + half * x);
    }
    sum * half
}

/// Builds the arc-length table `(u_k, s_k, |p′(u_k)|)` and the largest curvature seen.
#[allow(clippy::type_complexity)]
fn tabulate(c: &dyn Curve, breaks: &[f64]) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>, f64), Error> {
    let n_int = breaks.len() - 1;
    // Enough initial cells that the refinement tests cannot be fooled by a curve that
    // repeats itself across one cell (e.g. many sine periods).
    let init = (1024 / n_int).clamp(4, 256);
    let span = breaks[n_int] - breaks[0];
    let min_width = span * 1e-12;
    let regular = |u: f64| -> Result<(CurvePoint, f64), Error> {
        let p = c.eval(u);
        let sp = p.dx.hypot(p.dy);
        if ![p.x, p.y, p.dx, p.dy, p.ddx, p.ddy]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(Error::Path(format!(
                "the curve is not finite at u = {u}: p = ({}, {}), p′ = ({}, {}), p″ = ({}, {})",
                p.x, p.y, p.dx, p.dy, p.ddx, p.ddy
            )));
        }
        if sp.is_nan() || sp <= 0.0 {
            return Err(Error::Path(format!(
                "the curve stops (p′ = 0) at u = {u}, point ({}, {}): its heading is undefined \
                 there; remove the cusp (e.g. move or drop a waypoint)",
                p.x, p.y
            )));
        }
        Ok((p, sp))
    };
    let curvature = |p: &CurvePoint, sp: f64| (p.dx * p.ddy - p.dy * p.ddx).abs() / (sp * sp * sp);
    let turn = |a: &CurvePoint, b: &CurvePoint| {
        (a.dx * b.dy - a.dy * b.dx)
            .atan2(a.dx * b.dx + a.dy * b.dy)
            .abs()
    };

    let (p0, sp0) = regular(breaks[0])?;
    let mut u = vec![breaks[0]];
    let mut s = vec![0.0];
    let mut speed = vec![sp0];
    let mut kmax = curvature(&p0, sp0);
    let mut stack: Vec<(f64, f64)> = Vec::new();
    for w in breaks.windows(2) {
        let (a0, b0) = (w[0], w[1]);
        for i in (0..init).rev() {
            let a = a0 + (b0 - a0) * i as f64 / init as f64;
            let b = if i + 1 == init {
                b0
            } else {
                a0 + (b0 - a0) * (i + 1) as f64 / init as f64
            };
            stack.push((a, b));
        }
        while let Some((a, b)) = stack.pop() {
            let m = 0.5 * (a + b);
            let (pa, _) = regular(a)?;
            let (pm, spm) = regular(m)?;
            let (pb, spb) = regular(b)?;
            let whole = gl5(c, a, b);
            let halves = gl5(c, a, m) + gl5(c, m, b);
            if !halves.is_finite() {
                return Err(Error::Path(format!(
                    "the curve's speed |p′| is not finite on [{a}, {b}]"
                )));
            }
            let bent = turn(&pa, &pm) + turn(&pm, &pb) > MAX_CELL_TURN;
            // Rounding floor of whole − halves: the nodes carry an error ε·|u|, which moves the
            // integrand by |d|p′|/du|·ε·|u|; far from u = 0 (a long spline) that floor can
            // exceed the relative tolerance, and splitting further would not lower it.
            let dspeed = |p: &CurvePoint| (p.dx * p.ddx + p.dy * p.ddy).abs() / p.dx.hypot(p.dy);
            let slope = dspeed(&pa).max(dspeed(&pm)).max(dspeed(&pb));
            let noise = 16.0 * f64::EPSILON * (b - a) * (spm + slope * a.abs().max(b.abs()));
            let inexact = (whole - halves).abs() > CELL_RTOL * halves + noise;
            if bent || inexact {
                if b - a <= min_width {
                    return Err(Error::Path(format!(
                        "the curve turns abruptly near u = {m}, point ({}, {}) (a cusp or a \
                         tiny loop): it cannot be driven; smooth the curve there",
                        pm.x, pm.y
                    )));
                }
                stack.push((m, b));
                stack.push((a, m));
                continue;
            }
            if u.len() > MAX_CELLS {
                return Err(Error::Path(format!(
                    "the curve needs more than {MAX_CELLS} table cells (it is very long or very \
                     wiggly for its length); split it into shorter paths"
                )));
            }
            kmax = kmax.max(curvature(&pm, spm)).max(curvature(&pb, spb));
            let s_b = s[s.len() - 1] + halves;
            u.push(b);
            s.push(s_b);
            speed.push(spb);
        }
    }
    Ok((u, s, speed, kmax))
}

impl Path for ParametricPath {
    fn length(&self) -> f64 {
        self.len
    }

    fn is_closed(&self) -> bool {
        self.closed
    }

    fn at(&self, s: f64) -> PathPoint {
        if self.closed {
            let s = if s.is_finite() {
                wrap_period(s, self.len)
            } else {
                s
            };
            return self.point_at_u(self.u_at_s(s));
        }
        // Open: straight extensions along the end tangents.
        let (e, ds) = if s < 0.0 {
            (self.start, s)
        } else if s > self.len {
            (self.end, s - self.len)
        } else {
            return self.point_at_u(self.u_at_s(s));
        };
        let (sn, cs) = e.heading.sin_cos();
        PathPoint {
            x: e.x + ds * cs,
            y: e.y + ds * sn,
            heading: e.heading,
            curvature: 0.0,
        }
    }

    /// The global scan runs over the table nodes: dense where the path bends, and evaluated
    /// from the curve directly (no inversion of s).
    fn project(&self, x: f64, y: f64, s_hint: Option<f64>) -> f64 {
        let nodes = self.u.len();
        let scan = Scan {
            count: if self.closed { nodes - 1 } else { nodes },
            max_gap: self.max_gap,
            sample: |k: usize| {
                let p = self.curve.eval(self.u[k]);
                (self.s[k], p.x, p.y)
            },
        };
        project_scanned(self, x, y, s_hint, self.step, scan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    /// An ellipse x = a·cos u, y = b·sin u (closed, ccw).
    fn ellipse(a: f64, b: f64) -> ParametricPath {
        ParametricPath::from_fns(
            move |u: f64| (a * u.cos(), b * u.sin()),
            move |u: f64| (-a * u.sin(), b * u.cos()),
            move |u: f64| (-a * u.cos(), -b * u.sin()),
            0.0,
            TAU,
            true,
        )
        .unwrap()
    }

    /// The circle's arc length is r·u exactly, so `u_at_s` can be checked in closed form.
    #[test]
    fn circle_parametrisation_inverts_exactly() {
        let c = ellipse(3.0, 3.0);
        assert!((c.length() - 6.0 * PI).abs() < 1e-12);
        for k in 0..100 {
            let s = k as f64 * 0.19;
            assert!((c.u_at_s(s) - s / 3.0).abs() < 1e-13, "s={s}");
            assert!((c.s_at_u(s / 3.0) - s).abs() < 1e-12, "s={s}");
            let p = c.at(s);
            assert!((p.x - 3.0 * (s / 3.0).cos()).abs() < 1e-12);
            assert!((p.curvature - 1.0 / 3.0).abs() < 1e-12);
        }
    }

    /// The ellipse perimeter by the Gauss–Kummer series
    /// `P = π(a+b)·Σ C(1/2, n)²·hⁿ`, `h = ((a−b)/(a+b))²`, summed until the terms vanish.
    #[test]
    fn ellipse_perimeter_matches_gauss_kummer() {
        let (a, b): (f64, f64) = (2.0, 1.0);
        let h = ((a - b) / (a + b)).powi(2);
        let (mut sum, mut binom, mut hn) = (1.0, 1.0, 1.0);
        for n in 1..60 {
            // C(1/2, n) = C(1/2, n−1)·(1/2 − (n−1))/n
            binom *= (0.5 - (n - 1) as f64) / n as f64;
            hn *= h;
            sum += binom * binom * hn;
        }
        let perimeter = PI * (a + b) * sum;
        let e = ellipse(a, b);
        assert!(
            (e.length() - perimeter).abs() < 1e-11,
            "{} vs {perimeter}",
            e.length()
        );
        // Curvature at the end of the major axis is a/b², at the minor one b/a².
        assert!((e.at(0.0).curvature - a / (b * b)).abs() < 1e-9);
        let quarter = e.s_at_u(PI / 2.0);
        assert!((e.at(quarter).curvature - b / (a * a)).abs() < 1e-9);
    }

    /// A flat ellipse (10 × 1) and a point 0.02 m above its centre: the top branch is nearer
    /// (0.98 m) than the bottom one (1.02 m). A hint on the bottom branch keeps the projection
    /// there (the robot is tracked, it must not jump); without a hint the top wins.
    #[test]
    fn hint_keeps_the_branch() {
        let e = ellipse(10.0, 1.0);
        let top = e.s_at_u(PI / 2.0);
        let bottom = e.s_at_u(1.5 * PI);
        let s = e.project(0.0, 0.02, None);
        assert!((s - top).abs() < 1e-9, "{s} vs {top}");
        let s = e.project(0.0, 0.02, Some(bottom + 0.3));
        assert!((s - bottom).abs() < 1e-9, "{s} vs {bottom}");
        // Lap counting: a hint two laps on stays two laps on.
        let s = e.project(0.0, 0.02, Some(bottom + 2.0 * e.length()));
        assert!((s - bottom - 2.0 * e.length()).abs() < 1e-8);
    }

    #[test]
    fn rejects_bad_curves() {
        let zero = |_: f64| (0.0, 0.0);
        let e = ParametricPath::from_fns(|u: f64| (u, 0.0), |_| (1.0, 0.0), zero, 1.0, 1.0, false)
            .unwrap_err();
        assert!(e.to_string().contains("increase"), "{e}");
        // A cusp: p = (u³, u²) has p′ = 0 at u = 0, the start of the interval.
        let e = ParametricPath::from_fns(
            |u: f64| (u * u * u, u * u),
            |u: f64| (3.0 * u * u, 2.0 * u),
            |u: f64| (6.0 * u, 2.0),
            0.0,
            1.0,
            false,
        )
        .unwrap_err();
        assert!(e.to_string().contains("stops"), "{e}");
        // An open arc declared closed.
        let e = ParametricPath::from_fns(
            |u: f64| (u.cos(), u.sin()),
            |u: f64| (-u.sin(), u.cos()),
            |u: f64| (-u.cos(), -u.sin()),
            0.0,
            3.0,
            true,
        )
        .unwrap_err();
        assert!(e.to_string().contains("end where it starts"), "{e}");
        let e = ParametricPath::from_fns(
            |u: f64| (u, f64::NAN),
            |_| (1.0, 0.0),
            |_| (0.0, 0.0),
            0.0,
            1.0,
            false,
        )
        .unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
    }

    /// Open paths extend straight along the end tangents.
    #[test]
    fn open_ends_extrapolate() {
        let arc = ParametricPath::from_fns(
            |u: f64| (u.cos(), u.sin()),
            |u: f64| (-u.sin(), u.cos()),
            |u: f64| (-u.cos(), -u.sin()),
            0.0,
            PI / 2.0,
            false,
        )
        .unwrap();
        let before = arc.at(-2.0);
        assert!((before.x - 1.0).abs() < 1e-12 && (before.y + 2.0).abs() < 1e-12);
        assert_eq!(before.curvature, 0.0);
        let after = arc.at(arc.length() + 1.5);
        assert!((after.x + 1.5).abs() < 1e-12 && (after.y - 1.0).abs() < 1e-12);
        // A point past the end projects onto the extension, beyond the length.
        assert!((arc.project(-4.0, 1.2, None) - (arc.length() + 4.0)).abs() < 1e-9);
    }
}
