//! Field paths from waypoints: a C² cubic spline through them, so that heading and curvature
//! (hence `ω_r = κ·v_r`, eq. 3) are continuous — a polyline's corners would ask for infinite
//! yaw rate.
//!
//! Parametrised by cumulative chord length `t_i = Σ_{j≤i} |P_j − P_{j−1}|`, each coordinate is
//! the cubic spline with second derivatives `M_i` solving, at every interior knot,
//!
//! ```text
//! h_{i−1}·M_{i−1} + 2(h_{i−1} + h_i)·M_i + h_i·M_{i+1}
//!     = 6·((y_{i+1} − y_i)/h_i − (y_i − y_{i−1})/h_{i−1}),      h_i = t_{i+1} − t_i
//! ```
//!
//! with natural ends (`M = 0`) for an open path and periodic (cyclic) conditions for a closed
//! one. On a segment, with `τ = u − t_i`:
//!
//! ```text
//! S(u) = y_i + b_i·τ + M_i/2·τ² + (M_{i+1} − M_i)/(6h_i)·τ³,
//! b_i  = (y_{i+1} − y_i)/h_i − h_i·(2M_i + M_{i+1})/6
//! ```
//!
//! whose exact `S′`, `S″` go to [`ParametricPath`] for the arc-length parametrisation.

use super::parametric::{Curve, CurvePoint, ParametricPath};
use crate::error::Error;

/// Parses waypoints from CSV text: one `x,y` per line (m), extra columns ignored.
///
/// A first line whose x and y are not numbers is a header (`x,y`); `#` comment lines and blank
/// lines are skipped. Errors name `source_name`, the line and what is wrong.
///
/// ```
/// use furrow_control::reference::parse_waypoints_csv;
/// let pts = parse_waypoints_csv("x,y,note\n# row 1\n0,0,start\n\n10,0.5,end\n", "row.csv");
/// assert_eq!(pts.unwrap(), vec![(0.0, 0.0), (10.0, 0.5)]);
/// let e = parse_waypoints_csv("0,0\n1,abc\n", "row.csv").unwrap_err();
/// assert_eq!(e.to_string(), "row.csv line 2: 'abc' is not a number in column y");
/// ```
pub fn parse_waypoints_csv(text: &str, source_name: &str) -> Result<Vec<(f64, f64)>, Error> {
    Ok(parse_lines(text, source_name)?
        .into_iter()
        .map(|(_, x, y)| (x, y))
        .collect())
}

/// Waypoints with their 1-based line numbers.
fn parse_lines(text: &str, source: &str) -> Result<Vec<(usize, f64, f64)>, Error> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut out = Vec::new();
    let mut first_content = true;
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let is_number = |f: &str| f.parse::<f64>().is_ok();
        if first_content {
            first_content = false;
            if !fields.iter().take(2).any(|f| is_number(f)) {
                continue; // header such as `x,y`
            }
        }
        if fields.len() < 2 {
            return Err(Error::Path(format!(
                "{source} line {line_no}: expected at least 2 comma-separated columns x,y, \
                 found 1 ('{line}')"
            )));
        }
        let num = |f: &str, col: &str| -> Result<f64, Error> {
            if f.is_empty() {
                return Err(Error::Path(format!(
                    "{source} line {line_no}: column {col} is empty"
                )));
            }
            match f.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(Error::Path(format!(
                    "{source} line {line_no}: '{f}' is not a finite number in column {col}"
                ))),
                Err(_) => Err(Error::Path(format!(
                    "{source} line {line_no}: '{f}' is not a number in column {col}"
                ))),
            }
        };
        out.push((line_no, num(fields[0], "x")?, num(fields[1], "y")?));
    }
    Ok(out)
}

/// A smooth path through `points` (m): a C² cubic spline, natural at the ends of an open
/// path, periodic for a closed one (the closing segment runs from the last point back to the
/// first; a last point equal to the first is dropped). Two points give a straight segment.
///
/// ```
/// use furrow_control::reference::{polyline, Path};
/// let p = polyline(&[(0.0, 0.0), (10.0, 0.0), (20.0, 5.0)], false).unwrap();
/// assert!(p.at(0.0).curvature.abs() < 1e-12); // natural end: κ = 0
/// assert!(polyline(&[(0.0, 0.0), (0.0, 0.0)], false).is_err());
/// ```
pub fn polyline(points: &[(f64, f64)], closed: bool) -> Result<ParametricPath, Error> {
    build(points, closed, "waypoints", &|i| {
        format!("waypoint {}", i + 1)
    })
}

/// [`parse_waypoints_csv`] then [`polyline`], with errors naming the file and line.
///
/// ```
/// use furrow_control::reference::polyline_from_csv;
/// let e = polyline_from_csv("x,y\n0,0\n1,1\n1,1\n", "headland.csv", false).unwrap_err();
/// assert!(e.to_string().contains("headland.csv line 4"), "{e}");
/// ```
pub fn polyline_from_csv(
    text: &str,
    source_name: &str,
    closed: bool,
) -> Result<ParametricPath, Error> {
    let rows = parse_lines(text, source_name)?;
    let points: Vec<(f64, f64)> = rows.iter().map(|&(_, x, y)| (x, y)).collect();
    build(&points, closed, source_name, &|i| {
        format!("{source_name} line {}", rows[i].0)
    })
}

fn build(
    points: &[(f64, f64)],
    closed: bool,
    source: &str,
    name: &dyn Fn(usize) -> String,
) -> Result<ParametricPath, Error> {
    if let Some(i) = points
        .iter()
        .position(|(x, y)| !(x.is_finite() && y.is_finite()))
    {
        let (x, y) = points[i];
        return Err(Error::Path(format!(
            "{}: coordinates must be finite, got ({x}, {y})",
            name(i)
        )));
    }
    let mut pts = points;
    if closed && pts.len() > 1 && pts[0] == pts[pts.len() - 1] {
        pts = &pts[..pts.len() - 1];
    }
    let need = if closed { 3 } else { 2 };
    if pts.len() < need {
        return Err(Error::Path(format!(
            "{source}: {} path needs at least {need} distinct waypoints, got {}",
            if closed { "a closed" } else { "an open" },
            pts.len()
        )));
    }
    for i in 1..pts.len() {
        if pts[i] == pts[i - 1] {
            return Err(Error::Path(format!(
                "{} repeats the point of {} ({}, {}); remove the duplicate",
                name(i),
                name(i - 1),
                pts[i].0,
                pts[i].1
            )));
        }
    }
    let spline = Spline::new(pts, closed)?;
    let breaks = spline.t.clone();
    ParametricPath::with_breaks(spline, &breaks, closed).map_err(|e| e.within(source))
}

/// A parametric cubic spline `(x(u), y(u))` through the knots `(t_i, x_i, y_i)`.
struct Spline {
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    mx: Vec<f64>,
    my: Vec<f64>,
}

impl Spline {
    fn new(pts: &[(f64, f64)], closed: bool) -> Result<Spline, Error> {
        let mut x: Vec<f64> = pts.iter().map(|p| p.0).collect();
        let mut y: Vec<f64> = pts.iter().map(|p| p.1).collect();
        if closed {
            x.push(pts[0].0);
            y.push(pts[0].1);
        }
        let mut t = vec![0.0];
        for i in 1..x.len() {
            let h = (x[i] - x[i - 1]).hypot(y[i] - y[i - 1]);
            if !(h.is_finite() && h > 0.0) {
                return Err(Error::Path(format!(
                    "waypoints ({}, {}) and ({}, {}) are too far apart to compute with; use \
                     local coordinates (m)",
                    x[i - 1],
                    y[i - 1],
                    x[i],
                    y[i]
                )));
            }
            t.push(t[i - 1] + h);
        }
        let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        let (mx, my) = if closed {
            (periodic_m(&h, &x), periodic_m(&h, &y))
        } else {
            (natural_m(&h, &x), natural_m(&h, &y))
        };
        Ok(Spline { t, x, y, mx, my })
    }
}

/// Right-hand side `6·(Δ_i/h_i − Δ_{i−1}/h_{i−1})` at knot `i` (indices of the segments).
fn rhs(h: &[f64], v: &[f64], prev: usize, i: usize, next: usize) -> f64 {
    6.0 * ((v[next] - v[i]) / h[i] - (v[i] - v[prev]) / h[prev])
}

/// Second derivatives of the natural spline (`M_0 = M_{n−1} = 0`).
fn natural_m(h: &[f64], v: &[f64]) -> Vec<f64> {
    let n = v.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let k = n - 2; // interior knots 1..=n−2
    let sub: Vec<f64> = (1..=k).map(|i| h[i - 1]).collect();
    let diag: Vec<f64> = (1..=k).map(|i| 2.0 * (h[i - 1] + h[i])).collect();
    let sup: Vec<f64> = (1..=k).map(|i| h[i]).collect();
    let r: Vec<f64> = (1..=k).map(|i| rhs(h, v, i - 1, i, i + 1)).collect();
    let sol = thomas(&sub, &diag, &sup, &r);
    m[1..=k].copy_from_slice(&sol);
    m
}

/// Second derivatives of the periodic spline; `v` has `n + 1` entries with `v[n] = v[0]`.
/// The cyclic tridiagonal system is solved by Sherman–Morrison (Numerical Recipes §2.7).
fn periodic_m(h: &[f64], v: &[f64]) -> Vec<f64> {
    let n = h.len(); // segments = unknowns M_0..M_{n−1}
    let prev = |i: usize| (i + n - 1) % n;
    let sub: Vec<f64> = (0..n).map(|i| h[prev(i)]).collect();
    let diag: Vec<f64> = (0..n).map(|i| 2.0 * (h[prev(i)] + h[i])).collect();
    let sup: Vec<f64> = (0..n).map(|i| h[i]).collect();
    let r: Vec<f64> = (0..n).map(|i| rhs(h, v, prev(i), i, i + 1)).collect();
    // Corners: row 0 couples M_{n−1} (β = sub[0]), row n−1 couples M_0 (α = sup[n−1]).
    let (alpha, beta) = (sup[n - 1], sub[0]);
    let gamma = -diag[0];
    let mut bb = diag.clone();
    bb[0] -= gamma;
    bb[n - 1] -= alpha * beta / gamma;
    let xs = thomas(&sub, &bb, &sup, &r);
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = alpha;
    let z = thomas(&sub, &bb, &sup, &u);
    let fact = (xs[0] + beta * xs[n - 1] / gamma) / (1.0 + z[0] + beta * z[n - 1] / gamma);
    let mut m: Vec<f64> = xs.iter().zip(&z).map(|(a, b)| a - fact * b).collect();
    m.push(m[0]);
    m
}

/// Tridiagonal solve (`sub[0]` and `sup[last]` unused). The spline systems are strictly
/// diagonally dominant, so no pivoting is needed.
fn thomas(sub: &[f64], diag: &[f64], sup: &[f64], r: &[f64]) -> Vec<f64> {
    let n = diag.len();
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    c[0] = sup[0] / diag[0];
    d[0] = r[0] / diag[0];
    for i in 1..n {
        let den = diag[i] - sub[i] * c[i - 1];
        c[i] = sup[i] / den;
        d[i] = (r[i] - sub[i] * d[i - 1]) / den;
    }
    for i in (0..n - 1).rev() {
        d[i] -= c[i] * d[i + 1];
    }
    d
}

impl Curve for Spline {
    fn eval(&self, u: f64) -> CurvePoint {
        let t = &self.t;
        let i = t
            .partition_point(|&w| w <= u)
            .saturating_sub(1)
            .min(t.len() - 2);
        let h = t[i + 1] - t[i];
        let tau = u - t[i];
        let cubic = |v: &[f64], m: &[f64]| {
            let (m0, m1) = (m[i], m[i + 1]);
            let b = (v[i + 1] - v[i]) / h - h * (2.0 * m0 + m1) / 6.0;
            let c3 = (m1 - m0) / (6.0 * h);
            let val = v[i] + tau * (b + tau * (0.5 * m0 + tau * c3));
            let d1 = b + tau * (m0 + 3.0 * c3 * tau);
            let d2 = m0 + 6.0 * c3 * tau;
            (val, d1, d2)
        };
        let (x, dx, ddx) = cubic(&self.x, &self.mx);
        let (y, dy, ddy) = cubic(&self.y, &self.my);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::wrap;
    use crate::reference::Path;
    use proptest::prelude::*;

    /// A headland-like path: a row, a turn, a row back, with uneven spacing.
    const PTS: [(f64, f64); 7] = [
        (0.0, 0.0),
        (10.0, 0.5),
        (18.0, 0.0),
        (22.0, 3.0),
        (18.0, 6.0),
        (9.0, 6.5),
        (0.0, 6.0),
    ];

    /// Knot arc lengths: the spline is parametrised by cumulative chord, so waypoint i is at
    /// u = Σ chords, whose arc length the path reports.
    fn knot_s(p: &ParametricPath, pts: &[(f64, f64)]) -> Vec<f64> {
        let mut u = 0.0;
        let mut out = vec![p.s_at_u(0.0)];
        for w in pts.windows(2) {
            u += (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
            out.push(p.s_at_u(u));
        }
        out
    }

    #[test]
    fn passes_through_every_waypoint() {
        for closed in [false, true] {
            let p = polyline(&PTS, closed).unwrap();
            let mut pts = PTS.to_vec();
            if closed {
                pts.push(PTS[0]);
            }
            for (i, s) in knot_s(&p, &pts).into_iter().enumerate() {
                let q = p.at(s);
                let err = (q.x - pts[i].0).hypot(q.y - pts[i].1);
                assert!(err < 1e-9, "closed={closed} waypoint {i}: off by {err:e} m");
                // And the projection of the waypoint is on it (distance 0).
                let r = p.at(p.project(pts[i].0, pts[i].1, None));
                assert!((r.x - pts[i].0).hypot(r.y - pts[i].1) < 1e-9);
            }
        }
    }

    /// Heading and curvature just left and right of every knot agree to within what their
    /// smooth change over 2ε allows (|Δθ| ≤ 2ε·max|κ|, |Δκ| ≤ 2ε·max|κ′|, both ≪ 1e-4 here
    /// with ε = 1e-7 m), while the curvature itself reaches > 0.05 1/m, so a spline that were
    /// only C¹ would fail. For the closed path the seam s = 0 ≡ L is checked too.
    #[test]
    fn heading_and_curvature_continuous_at_knots() {
        let eps = 1e-7;
        for closed in [false, true] {
            let p = polyline(&PTS, closed).unwrap();
            let mut pts = PTS.to_vec();
            if closed {
                pts.push(PTS[0]);
            }
            let ks = knot_s(&p, &pts);
            let mut max_kappa: f64 = 0.0;
            for (i, &s) in ks.iter().enumerate() {
                if !closed && (i == 0 || i == ks.len() - 1) {
                    continue;
                }
                let (l, r) = (p.at(s - eps), p.at(s + eps));
                max_kappa = max_kappa.max(l.curvature.abs());
                assert!(wrap(l.heading - r.heading).abs() < 1e-4, "knot {i} heading");
                assert!(
                    (l.curvature - r.curvature).abs() < 1e-4,
                    "knot {i}: {l:?} {r:?}"
                );
            }
            assert!(
                max_kappa > 0.05,
                "the check is not vacuous: the path does bend"
            );
            if closed {
                let (l, r) = (p.at(p.length() - eps), p.at(eps));
                assert!(wrap(l.heading - r.heading).abs() < 1e-4);
                assert!((l.curvature - r.curvature).abs() < 1e-4);
            }
        }
    }

    /// A robot driving twice around a closed path, tracked with its previous projection as
    /// hint, crosses the seam s = L ≡ 0 without a jump: s keeps counting to 2L.
    #[test]
    fn tracking_counts_laps_across_the_seam() {
        let p = polyline(&PTS, true).unwrap();
        let len = p.length();
        let mut s = p.project(PTS[0].0, PTS[0].1, None);
        assert!(s.abs() < 1e-9);
        for k in 1..=2000 {
            let want = 2.0 * len * k as f64 / 2000.0;
            let q = p.at(want);
            // 0.2 m to the right of the path.
            let (x, y) = (q.x + 0.2 * q.heading.sin(), q.y - 0.2 * q.heading.cos());
            s = p.project(x, y, Some(s));
            assert!((s - want).abs() < 1e-9, "k={k}: {s} vs {want}");
        }
    }

    #[test]
    fn natural_ends_have_zero_curvature() {
        let p = polyline(&PTS, false).unwrap();
        assert!(p.at(0.0).curvature.abs() < 1e-12);
        assert!(p.at(p.length()).curvature.abs() < 1e-9);
    }

    /// Two points: a straight segment, length the distance, curvature 0 everywhere.
    #[test]
    fn two_points_are_straight() {
        let p = polyline(&[(1.0, 2.0), (4.0, 6.0)], false).unwrap();
        assert!((p.length() - 5.0).abs() < 1e-12);
        let h = 4.0f64.atan2(3.0);
        for k in 0..=10 {
            let s = k as f64 * 0.5;
            let q = p.at(s);
            assert!((q.x - (1.0 + 0.6 * s)).abs() < 1e-12 && (q.y - (2.0 + 0.8 * s)).abs() < 1e-12);
            assert!((q.heading - h).abs() < 1e-12 && q.curvature.abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_waypoints() {
        let e = polyline(&[(0.0, 0.0)], false).unwrap_err();
        assert!(e.to_string().contains("at least 2"), "{e}");
        let e = polyline(&[(0.0, 0.0), (1.0, 0.0), (1.0, 0.0)], false).unwrap_err();
        assert_eq!(
            e.to_string(),
            "waypoint 3 repeats the point of waypoint 2 (1, 0); remove the duplicate"
        );
        let e = polyline(&[(0.0, 0.0), (f64::NAN, 0.0)], false).unwrap_err();
        assert!(
            e.to_string().contains("waypoint 2") && e.to_string().contains("finite"),
            "{e}"
        );
        let e = polyline(&[(0.0, 0.0), (1.0, 0.0), (0.0, 0.0)], true).unwrap_err();
        assert!(e.to_string().contains("at least 3"), "{e}");
        // A closed path given with its first point repeated at the end is accepted.
        let sq = [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0), (0.0, 0.0)];
        assert!(polyline(&sq, true).unwrap().is_closed());
    }

    #[test]
    fn csv_header_comments_and_extra_columns() {
        let text = "\u{feff}# exported from the field tool\nx, y, speed\n\n1.5,2,0.8\n  3 , 4 \n# end\n5e1,-6\r\n";
        let pts = parse_waypoints_csv(text, "f.csv").unwrap();
        assert_eq!(pts, vec![(1.5, 2.0), (3.0, 4.0), (50.0, -6.0)]);
        // No header at all.
        assert_eq!(parse_waypoints_csv("0,0\n1,1", "f.csv").unwrap().len(), 2);
    }

    #[test]
    fn csv_errors_name_the_line() {
        let cases = [
            (
                "x,y\n0,0\n1,abc\n",
                "path.csv line 3: 'abc' is not a number in column y",
            ),
            (
                "0,0\n\n# c\nq,1\n",
                "path.csv line 4: 'q' is not a number in column x",
            ),
            (
                "0,0\n7\n",
                "path.csv line 2: expected at least 2 comma-separated columns x,y, found 1 ('7')",
            ),
            ("0,0\n1,\n", "path.csv line 2: column y is empty"),
            (
                "0,0\n1,inf\n",
                "path.csv line 2: 'inf' is not a finite number in column y",
            ),
            // A header-looking line after the first data line is an error, not a header.
            (
                "0,0\nx,y\n",
                "path.csv line 2: 'x' is not a number in column x",
            ),
        ];
        for (text, want) in cases {
            assert_eq!(
                parse_waypoints_csv(text, "path.csv")
                    .unwrap_err()
                    .to_string(),
                want
            );
        }
        let e = polyline_from_csv("x,y\n0,0\n\n5,5\n5,5\n", "path.csv", false).unwrap_err();
        assert_eq!(
            e.to_string(),
            "path.csv line 5 repeats the point of path.csv line 4 (5, 5); remove the duplicate"
        );
        let e = polyline_from_csv("x,y\n# nothing yet\n", "path.csv", false).unwrap_err();
        assert_eq!(
            e.to_string(),
            "path.csv: an open path needs at least 2 distinct waypoints, got 0"
        );
    }

    proptest! {
        /// Without a hint, no sample of the spline (4001 points evaluated from the curve by
        /// parameter, bypassing the arc-length table) is nearer than the projection; never NaN.
        #[test]
        fn projection_is_nearest(
            ys in proptest::collection::vec(-3.0f64..3.0, 2..9),
            jit in proptest::collection::vec(-1.0f64..1.0, 9),
            closed in any::<bool>(),
            qx in -5.0f64..30.0,
            qy in -6.0f64..6.0,
        ) {
            let n = ys.len();
            prop_assume!(!closed || n >= 3);
            // Waypoints on a ring when closed, along x when open (spacing ≥ 1 m either way).
            let pts: Vec<(f64, f64)> = (0..n).map(|i| {
                if closed {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    let r = 8.0 + ys[i];
                    (12.0 + r * a.cos() + 0.3 * jit[i], r * a.sin())
                } else {
                    (3.0 * i as f64 + jit[i], ys[i])
                }
            }).collect();
            let p = polyline(&pts, closed);
            prop_assume!(p.is_ok());
            let p = p.unwrap();
            let s = p.project(qx, qy, None);
            prop_assert!(s.is_finite());
            let r = p.at(s);
            let d = (qx - r.x).hypot(qy - r.y);
            let (u0, u1) = p.u_range();
            for j in 0..=4000 {
                let q = p.point_at_u(u0 + (u1 - u0) * j as f64 / 4000.0);
                let dj = (qx - q.x).hypot(qy - q.y);
                prop_assert!(d <= dj + 1e-9, "s={} d={} but u-sample {} is at {}", s, d, j, dj);
            }
        }
    }
}
