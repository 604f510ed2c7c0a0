//! Projection of a point on any [`Path`]: the arc length of the nearest path point.
//!
//! The nearest point minimises `d(s) = ½|q − p(s)|²`. With `t(s)` the unit tangent, `n(s)` the
//! left normal and `κ(s)` the curvature (`p′ = t`, `t′ = κ·n`), its stationary points are the
//! roots of
//!
//! ```text
//! f(s)  = (q − p(s))·t(s)                      (= −d′(s))
//! f′(s) = −1 + κ(s)·((q − p(s))·n(s))          (= −d″(s))
//! ```
//!
//! and a minimum is a root where `f` changes sign from + to −. Newton's step `s − f/f′` is
//! used only inside a bracket `[lo, hi]` with `f(lo) > 0 > f(hi)` and only where `f′ < 0`;
//! otherwise the bracket is bisected. So the iteration cannot diverge, cannot settle on a
//! maximum of the distance, and never produces NaN.
//!
//! The bracket is found by walking downhill from the start in steps `δ` (`f > 0` means the
//! nearest point is ahead). From a hint that is the continuous tracking of a moving robot;
//! without a hint the path is scanned (uniformly at spacing `δ`, or at a path's own nodes) and
//! every local minimum of the sampled distances that can still beat the best point found is
//! refined: a basin's true minimum is at most half a sample gap nearer than its nearest
//! sample, because arc length ≥ chord.
//!
//! Open paths extend along their end tangents, so the projection on those straight
//! extensions is closed form: `s = f(0)` before the start, `s = L + f(L)` past the end.

use super::Path;

/// Arc length of the point of `path` nearest to `(x, y)` (see [`Path::project`]), found
/// numerically from `path.at`.
///
/// `step` is the scan and walk spacing (m); it should resolve the path's bends (a tenth of
/// the smallest radius of curvature is ample). Non-finite or non-positive values are replaced
/// by `length / 256`. Allocation-free; the result is finite for any input: a non-finite
/// `(x, y)` returns the hint (or 0).
///
/// ```
/// use furrow_control::reference::{project_numeric, Circle};
/// let c = Circle::new(0.0, 0.0, 2.0, 0.0, true).unwrap();
/// // The point (0, 3) is nearest to the top of the circle, a quarter lap from the start.
/// let s = project_numeric(&c, 0.0, 3.0, None, 0.05);
/// assert!((s - std::f64::consts::PI).abs() < 1e-9);
/// ```
pub fn project_numeric<P: Path + ?Sized>(
    path: &P,
    x: f64,
    y: f64,
    s_hint: Option<f64>,
    step: f64,
) -> f64 {
    let len = path.length();
    let step = if step.is_finite() && step > 0.0 && len.is_finite() {
        step.min(len)
    } else {
        len / 256.0
    };
    // Uniform scan in s, `count` samples (a closed path does not repeat s = L).
    let n = if step > 0.0 {
        ((len / step).ceil().min(1e7) as usize).max(4)
    } else {
        4
    };
    let ds = len / n as f64;
    let closed = path.is_closed();
    let scan = Scan {
        count: if closed { n } else { n + 1 },
        max_gap: ds,
        sample: |k: usize| {
            let s = (k as f64 * ds).min(len);
            let p = path.at(s);
            (s, p.x, p.y)
        },
    };
    project_scanned(path, x, y, s_hint, step, scan)
}

/// The samples of a path that a global projection scans.
pub(crate) struct Scan<F: Fn(usize) -> (f64, f64, f64)> {
    /// Number of samples; for a closed path the sample at `s = L` is left out.
    pub count: usize,
    /// Largest arc length between consecutive samples (m).
    pub max_gap: f64,
    /// Sample `k`: `(s_k, x_k, y_k)`, `s_k` increasing from 0 to L.
    pub sample: F,
}

/// [`project_numeric`] with the global scan over given samples (e.g. the nodes of an
/// arc-length table, which are dense where the path bends and cheap to evaluate).
pub(crate) fn project_scanned<P: Path + ?Sized, F: Fn(usize) -> (f64, f64, f64)>(
    path: &P,
    x: f64,
    y: f64,
    s_hint: Option<f64>,
    step: f64,
    scan: Scan<F>,
) -> f64 {
    let len = path.length();
    let hint = s_hint.filter(|h| h.is_finite());
    if !(x.is_finite() && y.is_finite() && len.is_finite() && len > 0.0) {
        return hint.unwrap_or(0.0);
    }
    let step = if step.is_finite() && step > 0.0 {
        step.min(len)
    } else {
        len / 256.0
    };
    let p = Projector {
        path,
        qx: x,
        qy: y,
        len,
        closed: path.is_closed(),
        step,
    };
    let s = match hint {
        Some(h) => p.descend(h),
        None => {
            let s = p.global(scan);
            if p.closed {
                wrap_period(s, len)
            } else {
                s
            }
        }
    };
    if s.is_finite() {
        s
    } else {
        hint.unwrap_or(0.0)
    }
}

/// `s` moved into `[0, len)` by whole periods.
pub(crate) fn wrap_period(s: f64, len: f64) -> f64 {
    let r = s.rem_euclid(len);
    // rem_euclid can round a tiny negative value up to `len` itself.
    if r >= len {
        0.0
    } else {
        r
    }
}

struct Projector<'a, P: Path + ?Sized> {
    path: &'a P,
    qx: f64,
    qy: f64,
    len: f64,
    closed: bool,
    step: f64,
}

/// `f(s)`, `f′(s)` and the squared distance at one arc length.
#[derive(Clone, Copy)]
struct Eval {
    f: f64,
    fp: f64,
    d2: f64,
}

impl<P: Path + ?Sized> Projector<'_, P> {
    fn eval(&self, s: f64) -> Eval {
        let p = self.path.at(s);
        let (sn, cs) = p.heading.sin_cos();
        let (dx, dy) = (self.qx - p.x, self.qy - p.y);
        let along = dx * cs + dy * sn;
        let left = -dx * sn + dy * cs;
        Eval {
            f: along,
            fp: -1.0 + p.curvature * left,
            d2: dx * dx + dy * dy,
        }
    }

    /// Walks downhill from `start` to a bracket and refines it: the local minimum of the
    /// distance reached from `start`.
    fn descend(&self, start: f64) -> f64 {
        let h = if self.closed {
            start
        } else {
            start.clamp(0.0, self.len)
        };
        let e = self.eval(h);
        if e.f == 0.0 && e.fp < 0.0 {
            return h;
        }
        // f = 0 with f′ ≥ 0 is a maximum (or flat): either side is downhill; go forward.
        let forward = e.f >= 0.0;
        // A closed path never needs more than one lap; an open one stops at its ends.
        let max_steps = (self.len / self.step).ceil() as usize + 2;
        let mut a = h;
        let mut fa = e.f;
        for _ in 0..max_steps {
            let mut b = if forward {
                a + self.step
            } else {
                a - self.step
            };
            if !self.closed {
                b = b.clamp(0.0, self.len);
            }
            let fb = self.eval(b).f;
            if forward && fb <= 0.0 {
                return self.refine(a, fa, b, fb);
            }
            if !forward && fb >= 0.0 {
                return self.refine(b, fb, a, fa);
            }
            if !self.closed && (b == 0.0 || b == self.len) {
                // Downhill beyond an end: the nearest point is on the straight extension.
                return b + fb;
            }
            a = b;
            fa = fb;
        }
        a
    }

    /// Safeguarded Newton on `f` in `[lo, hi]` with `f(lo) ≥ 0 ≥ f(hi)`.
    fn refine(&self, mut lo: f64, flo: f64, mut hi: f64, fhi: f64) -> f64 {
        if flo == 0.0 {
            return lo;
        }
        if fhi == 0.0 {
            return hi;
        }
        // Start from the end nearer the root; for a tracked robot that is the hint itself.
        let mut s = if flo.abs() <= fhi.abs() { lo } else { hi };
        for _ in 0..100 {
            let e = self.eval(s);
            if e.f == 0.0 {
                return s;
            }
            if e.f > 0.0 {
                lo = s;
            } else {
                hi = s;
            }
            let newton = s - e.f / e.fp;
            let next = if e.fp < 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            let tol = 1e-13 * s.abs().max(1.0);
            if (next - s).abs() <= tol || hi - lo <= tol {
                return next;
            }
            s = next;
        }
        s
    }

    /// Scans the samples, refining (by descent) every local minimum of their distances that
    /// can still beat the best point found so far.
    fn global<F: Fn(usize) -> (f64, f64, f64)>(&self, scan: Scan<F>) -> f64 {
        let count = scan.count.max(1);
        let sample = |k: usize| {
            let (s, px, py) = (scan.sample)(k);
            let (dx, dy) = (self.qx - px, self.qy - py);
            (s, (dx * dx + dy * dy).sqrt())
        };
        // A basin's minimum is at most half a gap nearer than its nearest sample (arc length
        // ≥ chord), so minima of the samples farther than that from the best cannot win.
        let margin = 0.5 * scan.max_gap;
        let mut best_s = 0.0;
        let mut best_d = f64::INFINITY;
        // Sliding window (previous, current, next) so no buffer is needed.
        let mut prev = if self.closed {
            sample(count - 1).1
        } else {
            f64::INFINITY
        };
        let first = sample(0);
        let mut cur = first;
        for k in 0..count {
            let next = if k + 1 < count {
                sample(k + 1)
            } else if self.closed {
                first
            } else {
                (f64::NAN, f64::INFINITY)
            };
            if cur.1 <= prev && cur.1 <= next.1 && cur.1 < best_d + margin {
                let s = self.descend(cur.0);
                let d = self.eval(s).d2.sqrt();
                if d < best_d {
                    best_d = d;
                    best_s = s;
                }
            }
            prev = cur.1;
            cur = next;
        }
        best_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PathPoint;
    use std::f64::consts::PI;

    /// A unit circle written out here, so the helper is tested against the closed form
    /// without the closed-form projection of `Circle`.
    struct Unit;
    impl Path for Unit {
        fn length(&self) -> f64 {
            2.0 * PI
        }
        fn is_closed(&self) -> bool {
            true
        }
        fn at(&self, s: f64) -> PathPoint {
            PathPoint {
                x: s.cos(),
                y: s.sin(),
                heading: s + PI / 2.0,
                curvature: 1.0,
            }
        }
        fn project(&self, x: f64, y: f64, h: Option<f64>) -> f64 {
            project_numeric(self, x, y, h, 0.1)
        }
    }

    /// Outside, inside, and beyond the centre: the nearest point is at the polar angle.
    #[test]
    fn numeric_projection_matches_polar_angle() {
        for k in 0..24 {
            let a = 0.1 + k as f64 * 0.26;
            for r in [0.05, 0.5, 0.99, 1.01, 3.0, 40.0] {
                let s = Unit.project(r * a.cos(), r * a.sin(), None);
                assert!((s - a).abs() < 1e-10, "a={a} r={r}: s={s}");
                // With a hint half a lap off the result stays within one lap of the hint.
                let s = Unit.project(r * a.cos(), r * a.sin(), Some(a + 4.0 * PI + 0.3));
                assert!((s - a - 4.0 * PI).abs() < 1e-10, "a={a} r={r}: s={s}");
            }
        }
    }

    /// Never NaN, whatever the input.
    #[test]
    fn degenerate_inputs_give_finite_results() {
        for (x, y) in [
            (0.0, 0.0),
            (f64::NAN, 1.0),
            (1e300, -1e300),
            (f64::INFINITY, 0.0),
        ] {
            for h in [None, Some(0.5), Some(f64::NAN), Some(1e300)] {
                assert!(Unit.project(x, y, h).is_finite(), "{x} {y} {h:?}");
            }
        }
        assert_eq!(Unit.project(f64::NAN, 0.0, Some(0.5)), 0.5);
    }
}
