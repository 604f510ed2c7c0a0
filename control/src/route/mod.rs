//! Field jobs as one path: the passes of a field and the headland turns between them, in the
//! order they are driven (a route), which the reference follows like any [`Path`].
//!
//! - [`piece`]: the lines, arcs and clothoids a route is made of;
//! - [`turn`]: headland turns (`u`, `omega`, `cc`, `pivot`) and the radius and curvature rate
//!   the wheels allow;
//! - [`headland`]: passes around a boundary field's headland;
//! - [`ab`]: passes parallel to an A-B line at the implement's spacing, boustrophedon order;
//! - [`polygon`]: passes across a boundary polygon inside its headland, around its obstacles;
//! - [`export`]: the plan as GeoJSON and SVG.
//!
//! A route is open: it starts at the first pass's start and ends at the last pass's end. Its
//! [`Route::segments`] say which part of it is a pass and which a turn, for the report; its
//! pivots (turns on the spot, [`piece`]) are where the reference stops the robot and turns it
//! ([`crate::reference::Pivot`]).

pub mod ab;
pub mod export;
pub mod headland;
pub mod piece;
pub mod polygon;
pub mod turn;

use crate::error::Error;
use crate::geometry::PathPoint;
use crate::reference::{Path, Pivot};
use piece::Piece;
pub use turn::TurnShape;

/// The robot the planners' tests plan for: 0.6 m track, 2 m/s and 2 m/s² per wheel.
#[cfg(test)]
fn test_robot() -> crate::config::RobotConfig {
    crate::config::RobotConfig {
        name: "r".into(),
        track_width_m: 0.6,
        wheel_radius_m: 0.2,
        max_wheel_speed_mps: Some(2.0),
        max_wheel_accel_mps2: Some(2.0),
    }
}

/// A convex ring of `n` corners on the ellipse of half-axes `a`, `b`, the first at `turn`
/// (rad), each moved along it by up to 0.4 of the spacing (`jitter` in [−1, 1]): the
/// planners' random convex fields.
#[cfg(test)]
fn test_convex(n: usize, a: f64, b: f64, turn: f64, jitter: &[f64]) -> Vec<[f64; 2]> {
    use std::f64::consts::PI;
    let mut pts: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let t = 2.0 * PI * (i as f64 + 0.4 * jitter[i]) / n as f64 + turn;
            [a * t.cos(), b * t.sin()]
        })
        .collect();
    pts.push(pts[0]);
    pts
}

/// What a stretch of a route is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    /// A working pass (implement down).
    Pass,
    /// A headland turn of this shape.
    Turn(TurnShape),
    /// The way around an obstacle in a pass (implement up), driven at the turn speed.
    Bypass,
    /// A working pass around the headland (its number counted from the boundary), turning on
    /// the spot at its corners.
    Headland,
}

/// What a planner hands [`Route::new`]: a stretch's kind, its number and its pieces.
pub type Stretch = (SegmentKind, usize, Vec<Piece>);

/// A stretch of a route: a pass or a turn, `[s_start, s_end)` of its arc length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub kind: SegmentKind,
    /// The pass's number across the field (0 = the A-B line's, whatever the driving order),
    /// or the number of the pass a turn leaves.
    pub index: usize,
    pub s_start: f64,
    pub s_end: f64,
    /// Its pieces: `pieces()[first_piece..end_piece]`.
    pub first_piece: usize,
    pub end_piece: usize,
}

/// Passes and turns as one continuous path of lines, arcs, clothoids and pivots.
#[derive(Debug, Clone)]
pub struct Route {
    pieces: Vec<Piece>,
    /// Arc length at the start of each piece.
    starts: Vec<f64>,
    segments: Vec<Segment>,
    length: f64,
    /// Speed in the turns (m/s) and the deceleration that reaches it before each (m/s²).
    turn_speed: f64,
    decel: f64,
    /// The pivots: arc length, the angle turned by and the heading turned to, in driving
    /// order.
    pivots: Vec<(f64, f64, f64)>,
    /// Yaw rate (rad/s) and acceleration (rad/s²) of a pivot.
    pivot_rate: f64,
    pivot_accel: f64,
}

/// The speed a route arrives at a pivot or its end with (m/s), over its last
/// [`STOP_CREEP_M`]: a creep, not zero, so that the robot gets there in finite time; from it
/// the wheels stop within `v_c²/(2a)`, under a millimetre, and a motor lag `τ` adds `v_c·τ`
/// (5 mm at 0.1 s).
const STOP_CREEP_MPS: f64 = 0.05;
const STOP_CREEP_M: f64 = 0.05;

/// Two consecutive pieces may be this far apart (m, rad) and still join.
const JOIN_TOLERANCE: f64 = 1e-6;

impl Route {
    /// A route of `stretches` (kind, index, pieces), in driving order; each must start where
    /// the last ended, in position and heading.
    pub fn new(stretches: Vec<Stretch>) -> Result<Route, Error> {
        let mut r = Route {
            pieces: Vec::new(),
            starts: Vec::new(),
            segments: Vec::new(),
            length: 0.0,
            turn_speed: f64::INFINITY,
            decel: f64::INFINITY,
            pivots: Vec::new(),
            pivot_rate: f64::INFINITY,
            pivot_accel: f64::INFINITY,
        };
        for (kind, index, pieces) in stretches {
            let (s_start, first_piece) = (r.length, r.pieces.len());
            for p in pieces {
                if let Some(last) = r.pieces.last() {
                    let e = last.end();
                    let gap = (e.x - p.x0).hypot(e.y - p.y0);
                    // A pivot turns on the spot: only its position must join.
                    let turn = if p.is_pivot() {
                        0.0
                    } else {
                        crate::angle::wrap(e.heading - p.h0).abs()
                    };
                    // Written so that NaN fails too.
                    if !(gap <= JOIN_TOLERANCE && turn <= JOIN_TOLERANCE) {
                        return Err(Error::invalid(format!(
                            "route: piece {} does not start where piece {} ends ({gap:.3e} m, \
                             {turn:.3e} rad apart)",
                            r.pieces.len(),
                            r.pieces.len() - 1
                        )));
                    }
                }
                if p.is_pivot() {
                    let from = r.pieces.last().map_or(p.h0, |l| l.end().heading);
                    r.pivots
                        .push((r.length, crate::angle::wrap(p.h0 - from), p.h0));
                }
                r.starts.push(r.length);
                r.length += p.len;
                r.pieces.push(p);
            }
            r.segments.push(Segment {
                kind,
                index,
                s_start,
                s_end: r.length,
                first_piece,
                end_piece: r.pieces.len(),
            });
        }
        if r.pieces.iter().all(Piece::is_pivot) {
            return Err(Error::invalid("route: no passes"));
        }
        Ok(r)
    }

    /// The same route driving its turns at `speed` (m/s), reached from a pass's speed at
    /// `decel` (m/s²) before each turn.
    pub fn with_turn_speed(self, speed: f64, decel: f64) -> Route {
        Route {
            turn_speed: speed,
            decel,
            ..self
        }
    }

    /// The same route turning on the spot at `rate` (rad/s), reached at `accel` (rad/s²).
    pub fn with_pivot_rate(self, rate: f64, accel: f64) -> Route {
        Route {
            pivot_rate: rate,
            pivot_accel: accel,
            ..self
        }
    }

    /// The passes and turns in driving order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The pieces, in driving order.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The pieces of `g`, each with the route's arc length at its start.
    pub fn pieces_of<'a>(&'a self, g: &'a Segment) -> impl Iterator<Item = (f64, &'a Piece)> + 'a {
        let range = g.first_piece..g.end_piece;
        self.starts[range.clone()]
            .iter()
            .zip(&self.pieces[range])
            .map(|(&s, p)| (s, p))
    }

    /// The segment at arc length `s` (the first before the start, the last after the end).
    pub fn segment_at(&self, s: f64) -> &Segment {
        &self.segments[self.segment_index_at(s, 0.0)]
    }

    /// The index of the segment at `s`, where a segment that ends with a pivot keeps the arc
    /// lengths up to `slack` past its end (the robot turning there is still in it, and a
    /// robot standing on the pivot projects up to its offset from it past it).
    pub fn segment_index_at(&self, s: f64, slack: f64) -> usize {
        let i = self.segments.partition_point(|g| g.s_end <= s);
        let i = i.min(self.segments.len() - 1);
        match i.checked_sub(1).map(|j| &self.segments[j]) {
            Some(g)
                if s - g.s_end <= slack
                    && g.end_piece > g.first_piece
                    && self.pieces[g.end_piece - 1].is_pivot() =>
            {
                i - 1
            }
            _ => i,
        }
    }

    /// The piece holding `s` and its local arc length (extrapolated beyond the ends).
    fn locate(&self, s: f64) -> (usize, f64) {
        let i = self.starts.partition_point(|&a| a <= s).saturating_sub(1);
        (i, s - self.starts[i])
    }

    /// Nearest point over pieces `lo..hi` (the first and last extended beyond the route's
    /// ends): its arc length.
    fn nearest_in(&self, x: f64, y: f64, lo: usize, hi: usize) -> f64 {
        let mut best = (f64::INFINITY, 0.0);
        for i in lo..hi {
            let p = &self.pieces[i];
            let (mut s, mut d2) = p.nearest(x, y);
            // Before the start or past the end: along the end tangents.
            let extend = |t: f64| {
                let q = p.at(t);
                (t, (q.x - x).powi(2) + (q.y - y).powi(2))
            };
            if i == 0 && s == 0.0 && p.is_line() {
                let (sn, cs) = p.h0.sin_cos();
                (s, d2) = extend(((x - p.x0) * cs + (y - p.y0) * sn).min(0.0));
            }
            if i + 1 == self.pieces.len() && s == p.len && p.is_line() {
                let (sn, cs) = p.h0.sin_cos();
                (s, d2) = extend(((x - p.x0) * cs + (y - p.y0) * sn).max(p.len));
            }
            if d2 < best.0 {
                best = (d2, self.starts[i] + s);
            }
        }
        best.1
    }
}

/// Pieces either side of the hint's that a hinted projection looks at: the pieces of a
/// stretch follow one another, so the next piece is always in reach, and from a pass's
/// pieces the neighbouring pass (a spacing away) is not: a turn between them has at least
/// three pieces (an arc, a line, an arc; a pivot, a line, a pivot; seven in a `cc` turn).
const HINT_WINDOW: usize = 2;

impl Path for Route {
    fn length(&self) -> f64 {
        self.length
    }

    fn is_closed(&self) -> bool {
        false
    }

    fn at(&self, s: f64) -> PathPoint {
        let s = if s.is_nan() { 0.0 } else { s };
        let (i, t) = self.locate(s);
        let p = &self.pieces[i];
        if s > self.length && !p.is_line() {
            // Past the end of a final arc: straight along its end tangent.
            let e = p.end();
            let d = s - self.length;
            return PathPoint {
                x: e.x + d * e.heading.cos(),
                y: e.y + d * e.heading.sin(),
                heading: e.heading,
                curvature: 0.0,
            };
        }
        if s < 0.0 && !p.is_line() {
            let a = p.at(0.0);
            return PathPoint {
                x: a.x + s * a.heading.cos(),
                y: a.y + s * a.heading.sin(),
                heading: a.heading,
                curvature: 0.0,
            };
        }
        p.at(t)
    }

    /// As `at(s).curvature`: 0 on the extrapolated ends.
    fn curvature(&self, s: f64) -> f64 {
        let s = if s.is_nan() { 0.0 } else { s };
        let (i, t) = self.locate(s);
        let p = &self.pieces[i];
        if (s > self.length || s < 0.0) && !p.is_line() {
            return 0.0;
        }
        p.curvature_at(t)
    }

    /// In a turn its speed; before one, `√(v_t² + 2·a·(s_t − s))`, the speed from which
    /// braking at `a` reaches the turn's `v_t` at its start `s_t` (forward driving; `a` is the
    /// wheels' limit less the margin, without a slip-compensating controller's wheel gains);
    /// before a pivot at `s_p` and before the route's end, `√(v_c² + 2·(a/2)·(s_p − d_c − s))`
    /// down to the creep `v_c` over its last `d_c`: at half the deceleration, so that a robot
    /// whose motors lag the command by `τ` (`a·τ/2` faster than the cap) still stops there
    /// (without it a robot reaching the end at full speed stops `v²/(2a)` beyond it).
    fn speed_cap(&self, s: f64) -> f64 {
        // At or past `at` the speed itself (so that an unlimited `a` never makes ∞·0).
        let brake = |v: f64, a: f64, at: f64| {
            if at > s {
                (v * v + 2.0 * a * (at - s)).sqrt()
            } else {
                v
            }
        };
        let stop = |at: f64| brake(STOP_CREEP_MPS, 0.5 * self.decel, at - STOP_CREEP_M);
        let i = self.pivots.partition_point(|p| p.0 <= s);
        let pivot = self.pivots.get(i).map_or(stop(self.length), |p| stop(p.0));
        let i = self.segments.partition_point(|g| g.s_end <= s);
        let Some(g) = self.segments.get(i) else {
            return f64::INFINITY;
        };
        let turn = match g.kind {
            SegmentKind::Turn(_) | SegmentKind::Bypass => self.turn_speed,
            SegmentKind::Pass | SegmentKind::Headland => {
                self.segments.get(i + 1).map_or(f64::INFINITY, |t| {
                    brake(self.turn_speed, self.decel, t.s_start)
                })
            }
        };
        turn.min(pivot)
    }

    fn next_pivot(&self, s: f64) -> Option<Pivot> {
        let i = self.pivots.partition_point(|p| p.0 <= s);
        self.pivots.get(i).map(|&(s, angle, heading)| Pivot {
            s,
            angle,
            heading,
            rate: self.pivot_rate,
            accel: self.pivot_accel,
        })
    }

    fn stretch(&self, s: f64) -> Option<SegmentKind> {
        Some(self.segment_at(s).kind)
    }

    fn project(&self, x: f64, y: f64, s_hint: Option<f64>) -> f64 {
        if !(x.is_finite() && y.is_finite()) {
            return s_hint.filter(|s| s.is_finite()).unwrap_or(0.0);
        }
        match s_hint.filter(|s| s.is_finite()) {
            Some(h) => {
                let (i, _) = self.locate(h);
                let lo = i.saturating_sub(HINT_WINDOW);
                let hi = (i + HINT_WINDOW + 1).min(self.pieces.len());
                self.nearest_in(x, y, lo, hi)
            }
            None => self.nearest_in(x, y, 0, self.pieces.len()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::piece::Turtle;
    use super::*;
    use crate::reference::Path;

    /// A pivot turn's segment (a line and a pivot at its end), then a pass: the pivot's arc
    /// length, and up to the slack past it, belong to the turn; beyond, to the pass.
    #[test]
    fn a_pivot_that_ends_a_segment_belongs_to_it() {
        let mut t = Turtle::new(0.0, 0.0, 0.0);
        t.line(1.0).pivot(1.0);
        let turn = std::mem::take(&mut t.pieces);
        t.line(5.0);
        let r = Route::new(vec![
            (SegmentKind::Turn(TurnShape::Pivot), 0, turn),
            (SegmentKind::Pass, 1, t.pieces),
        ])
        .unwrap();
        assert_eq!(r.segment_index_at(0.5, 0.0), 0);
        assert_eq!(r.segment_index_at(1.0, 0.0), 0, "the pivot, with no slack");
        assert_eq!(r.segment_index_at(1.02, 0.03), 0);
        assert_eq!(r.segment_index_at(1.04, 0.03), 1);
        assert_eq!(r.segment_index_at(1.02, 0.0), 1);
        assert_eq!(r.segment_at(1.0).kind, SegmentKind::Turn(TurnShape::Pivot));
    }

    /// `curvature(s)` is `at(s).curvature` to the bit, on every kind of piece, on the
    /// extrapolated ends and for a NaN, for routes that end on an arc and on a line.
    #[test]
    fn curvature_alone_is_that_of_the_point() {
        use crate::reference::{Circle, Line};
        let mut t = Turtle::new(1.0, -2.0, 0.3);
        t.line(2.0)
            .clothoid(0.0, 0.5, 1.5)
            .arc(2.0, 1.2)
            .clothoid(-0.5, 0.25, 2.0)
            .pivot(-1.0)
            .arc(-1.5, 0.7);
        let on_arc = Route::new(vec![(SegmentKind::Pass, 0, t.pieces.clone())]).unwrap();
        t.line(1.0);
        let on_line = Route::new(vec![(SegmentKind::Pass, 0, t.pieces)]).unwrap();
        let circle = Circle::new(0.5, 0.5, 3.0, 0.2, false).unwrap();
        let line = Line::new(0.0, 0.0, 3.0, 4.0).unwrap();
        let paths: [&dyn Path; 4] = [&on_arc, &on_line, &circle, &line];
        for p in paths {
            let l = p.length();
            for i in -40..=440 {
                let s = l * i as f64 / 400.0;
                assert_eq!(
                    p.curvature(s).to_bits(),
                    p.at(s).curvature.to_bits(),
                    "s = {s}"
                );
            }
            assert_eq!(
                p.curvature(f64::NAN).to_bits(),
                p.at(f64::NAN).curvature.to_bits()
            );
        }
    }

    /// A route brakes for its end as for a pivot: at `s` before the end `L`,
    /// `√(v_c² + 2·(a/2)·(L − d_c − s))`, the creep over the last `d_c`, and the speed
    /// itself without a deceleration limit.
    #[test]
    fn a_route_brakes_to_rest_at_its_end() {
        let mut t = Turtle::new(0.0, 0.0, 0.0);
        t.line(10.0);
        let pieces = t.pieces;
        let r = Route::new(vec![(SegmentKind::Pass, 0, pieces.clone())])
            .unwrap()
            .with_turn_speed(0.3, 1.8);
        for s in [0.0, 5.0, 9.9] {
            let want = (STOP_CREEP_MPS.powi(2) + 1.8 * (10.0 - STOP_CREEP_M - s)).sqrt();
            assert!((r.speed_cap(s) - want).abs() < 1e-12, "{s}");
        }
        assert_eq!(r.speed_cap(9.97), STOP_CREEP_MPS);
        let free = Route::new(vec![(SegmentKind::Pass, 0, pieces)])
            .unwrap()
            .with_turn_speed(0.3, f64::INFINITY);
        assert_eq!(free.speed_cap(9.97), STOP_CREEP_MPS, "no ∞·0");
        assert_eq!(free.speed_cap(5.0), f64::INFINITY);
    }
}
