//! Passes around a boundary field's headland, driven after the field's passes (whose turns
//! have run over the headland by then), each turning on the spot at its corners.
//!
//! Headland pass `k` (k = 0 at the boundary) follows the boundary's exterior inset by
//! `h_0 + k·d`, with `h_0` half the wider of the track and the implement (the implement's edge
//! on the boundary when it is the wider) and `d = w − overlap`: geo's buffer, its joins mitred
//! so that a corner stays a corner (a pivot) instead of becoming an arc of many short pieces.
//! From the last pass's end the robot turns on the spot towards the nearest point of the
//! innermost headland pass, drives straight there, turns onto it, drives it once round (in
//! the boundary's sense, counter-clockwise) back to that point, and goes on the same way to
//! the nearest point of the next headland pass out, the boundary's last. Written here: the
//! ways between them and the order; geo gives the insets.
//!
//! The headland passes must fit the headland: the innermost lies `h_0 + (n−1)·d` in, inside
//! `headland_m`, and reaches `h_0 + (n−1)·d + w/2` in, at least `headland_m`, so no strip is
//! left between the headland passes and the field's (a headland narrower than that overlaps the
//! field's passes by more than the planned overlap, which the coverage reports).

use geo::algorithm::buffer::{BufferStyle, LineJoin};
use geo::{Buffer, Coord, LineString, Polygon, Simplify};

use super::piece::{Piece, Turtle};
use super::turn::TurnShape;
use super::SegmentKind;
use crate::angle::wrap;
use crate::config::FieldConfig;
use crate::error::Error;

/// How far the simplified track the headland's coverage is swept along may be off the
/// driven one (m): far less than the tracking error, and corners (pivots) are kept.
pub const TRACK_TOLERANCE_M: f64 = 2e-3;
/// The angle each chord of the implement's sweep around a corner spans (rad): a quarter turn
/// in 32 chords, whose polygon misses 0.16 % of the disc's sector.
pub const JOIN_STEP_RAD: f64 = 0.05;
/// Gaps thinner than this on average (twice the area over the perimeter, m) are not listed
/// (they count in the gap's area): the slivers between strips that abut.
pub const MIN_GAP_WIDTH_M: f64 = 1e-3;

/// Mitre limit of the insets (the mitre's length over the inset): corners sharper than
/// 2·asin(1/limit) ≈ 11.5° are bevelled.
const MITRE_LIMIT: f64 = 10.0;
/// Vertices closer than this to the line through their neighbours are dropped (m): a pivot
/// for a bend of a millimetre would stop the robot for nothing.
const SIMPLIFY_M: f64 = 1e-3;
/// Each inset is this much deeper (m) than its nominal depth: the outermost headland pass
/// lies exactly the body's half width in, and geo's buffer is exact only to about 1e-6 m,
/// which the clearance check would count against it.
const INSET_SLACK_M: f64 = 1e-4;

/// Checks a stretch's pieces (the planner's clearance), naming it in the error.
pub(super) type Check<'a> = dyn Fn(&[Piece], &str) -> Result<(), Error> + 'a;

/// A pass's end, where the headland passes begin: position, heading, the pass's number.
pub(super) struct From {
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    pub pass: usize,
}

/// The headland passes of `field` around `exterior` (the boundary without its holes) from
/// `from`, in driving order with the spokes between them; each stretch checked by `check`
/// (which names it). `h0` is the outermost pass's inset (module doc).
pub(super) fn plan(
    exterior: &Polygon<f64>,
    field: &FieldConfig,
    h0: f64,
    from: From,
    check: &Check<'_>,
) -> Result<Vec<super::Stretch>, Error> {
    let n = field.headland_passes as usize;
    let (w, d) = (
        field.implement_width_m,
        field.implement_width_m - field.overlap_m,
    );
    let (inner, reach) = (h0 + (n - 1) as f64 * d, h0 + (n - 1) as f64 * d + 0.5 * w);
    if !(inner <= field.headland_m + 1e-9 && reach >= field.headland_m - 1e-9) {
        return Err(Error::invalid(format!(
            "field.headland_passes = {n} needs field.headland_m in [{inner:.3}, {reach:.3}] m \
             (the innermost headland pass, {inner:.3} m in, inside the headland, and reaching \
             its inner edge), got {}: set field.headland_m = {:.3}, or another number of \
             headland passes",
            field.headland_m,
            0.5 * (inner + reach)
        )));
    }
    let mut out = Vec::new();
    let mut t = Turtle::new(from.x, from.y, from.heading);
    let mut after = (from.pass, "the last pass".to_string());
    for k in (0..n).rev() {
        let ring = inset(exterior, h0 + k as f64 * d + INSET_SLACK_M, k)?;
        let (q, j) = nearest(&ring, [t.x, t.y]);
        straight_to(&mut t, q);
        let pieces = std::mem::take(&mut t.pieces);
        let what = format!("the way from {} to headland pass {k}", after.1);
        check(&pieces, &what)?;
        if !pieces.is_empty() {
            out.push((SegmentKind::Turn(TurnShape::Pivot), after.0, pieces));
        }
        // Once round from q, on edge j, counter-clockwise: the rest of edge j, the others, and
        // edge j up to q.
        let m = ring.len() - 1;
        for e in 0..=m {
            straight_to(&mut t, if e == m { q } else { ring[(j + 1 + e) % m] });
        }
        let pieces = std::mem::take(&mut t.pieces);
        check(&pieces, &format!("headland pass {k}"))?;
        out.push((SegmentKind::Headland, k, pieces));
        after = (k, format!("headland pass {k}"));
    }
    Ok(out)
}

/// The closed, counter-clockwise centreline of headland pass `k`: `exterior` inset by `by`.
fn inset(exterior: &Polygon<f64>, by: f64, k: usize) -> Result<Vec<[f64; 2]>, Error> {
    let style = BufferStyle::new(-by).line_join(LineJoin::Miter(MITRE_LIMIT));
    let parts = exterior.buffer_with_style(style);
    let [p] = parts.0.as_slice() else {
        return Err(Error::invalid(format!(
            "headland pass {k}, {by:.3} m in from the boundary, falls into {} parts (a neck of \
             the field narrower than the headland): fewer headland passes, or a boundary \
             without the neck",
            parts.0.len()
        )));
    };
    let ls: LineString<f64> = p.exterior().simplify(SIMPLIFY_M);
    let mut ring: Vec<[f64; 2]> = ls.coords().map(|c: &Coord<f64>| [c.x, c.y]).collect();
    if super::export::ring_area(&ring) < 0.0 {
        ring.reverse();
    }
    if ring.len() < 4 {
        return Err(Error::invalid(format!(
            "headland pass {k}, {by:.3} m in from the boundary, has no length: fewer headland \
             passes"
        )));
    }
    Ok(ring)
}

/// A turn on the spot towards `q` and a line to it (nothing for a point closer than 1 µm).
fn straight_to(t: &mut Turtle, q: [f64; 2]) {
    let len = (q[0] - t.x).hypot(q[1] - t.y);
    if len > 1e-6 {
        t.pivot(wrap((q[1] - t.y).atan2(q[0] - t.x) - t.h));
        t.line(len);
    }
}

/// The point of the closed `ring` nearest to `p`, and its edge (the index of the edge's first
/// vertex): per edge, the projection `a + clamp(((p − a)·v)/|v|², 0, 1)·v`, `v = b − a`.
fn nearest(ring: &[[f64; 2]], p: [f64; 2]) -> ([f64; 2], usize) {
    let mut best = (f64::INFINITY, ring[0], 0);
    for (j, e) in ring.windows(2).enumerate() {
        let (a, b) = (e[0], e[1]);
        let v = [b[0] - a[0], b[1] - a[1]];
        let vv = v[0] * v[0] + v[1] * v[1];
        let s = if vv > 0.0 {
            (((p[0] - a[0]) * v[0] + (p[1] - a[1]) * v[1]) / vv).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = [a[0] + s * v[0], a[1] + s * v[1]];
        let d2 = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
        if d2 < best.0 {
            best = (d2, q, j);
        }
    }
    (best.1, best.2)
}

/// What an implement swept of a field's headland band: the field less its exterior inset by
/// the headland (the band the headland passes work, without the obstacles' own headlands).
#[derive(Debug, Clone, PartialEq)]
pub struct Swept {
    /// The band's area (m²).
    pub band_m2: f64,
    /// Its area the implement swept at least once (m²).
    pub covered_m2: f64,
    /// The band's parts left unswept: each its exterior ring and its holes (local m).
    pub gaps: Vec<Vec<Vec<[f64; 2]>>>,
}

/// What an implement `width` wide, centred on the driven `tracks` (the robot's positions in
/// each headland pass, in order), swept of `plan`'s headland band `headland` wide: each
/// track's buffer by half the width, flat at its ends and round at its corners (where the
/// robot pivots, the implement sweeps a disc's sector), clipped to the band (geo's boolean
/// operations). The tracks are simplified first (Ramer–Douglas–Peucker, geo's `Simplify`, to
/// [`TRACK_TOLERANCE_M`]); gaps thinner than [`MIN_GAP_WIDTH_M`] are not listed.
pub fn swept(
    plan: &super::ab::FieldPlan,
    headland: f64,
    width: f64,
    tracks: &[Vec<[f64; 2]>],
) -> Swept {
    use geo::algorithm::buffer::LineCap;
    use geo::{Area, BooleanOps, MultiPolygon};
    let ls = |r: &Vec<[f64; 2]>| LineString::from(r.clone());
    let field = Polygon::new(
        ls(&plan.outline[0]),
        plan.outline[1..].iter().map(ls).collect(),
    );
    let inner = Polygon::new(ls(&plan.outline[0]), vec![]).buffer(-headland);
    let band = MultiPolygon::new(vec![field]).difference(&inner);
    let mut swept = MultiPolygon::<f64>::new(vec![]);
    for t in tracks.iter().filter(|t| t.len() >= 2) {
        let thin = LineString::from(t.clone()).simplify(TRACK_TOLERANCE_M);
        let style = BufferStyle::new(0.5 * width)
            .line_cap(LineCap::Butt)
            .line_join(LineJoin::Round(JOIN_STEP_RAD));
        swept = swept.union(&thin.buffer_with_style(style));
    }
    let covered = band.intersection(&swept);
    let gaps = band
        .difference(&swept)
        .0
        .iter()
        .filter(|p| {
            use geo::{Euclidean, Length};
            let perimeter: f64 = std::iter::once(p.exterior())
                .chain(p.interiors())
                .map(|r| Euclidean.length(r))
                .sum();
            2.0 * p.unsigned_area() >= MIN_GAP_WIDTH_M * perimeter
        })
        .map(|p| {
            std::iter::once(p.exterior())
                .chain(p.interiors())
                .map(|r| r.coords().map(|c| [c.x, c.y]).collect())
                .collect()
        })
        .collect();
    Swept {
        band_m2: band.unsigned_area(),
        covered_m2: covered.unsigned_area(),
        gaps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{FieldDirection, PassOrder, Side, TurnKind};
    use crate::route::{ab, SegmentKind};
    use geo::{Distance, Euclidean, Point};
    use std::f64::consts::PI;

    /// A `wx` × `wy` rectangle with `n` headland passes of a 1.5 m implement (no overlap) in
    /// a headland of `headland` m, pivot turns.
    fn field(wx: f64, wy: f64, n: u32, headland: f64) -> FieldConfig {
        FieldConfig {
            a_m: None,
            b_m: None,
            passes: None,
            boundary: None,
            boundary_m: Some(vec![vec![
                [0.0, 0.0],
                [wx, 0.0],
                [wx, wy],
                [0.0, wy],
                [0.0, 0.0],
            ]]),
            direction_deg: Some(90.0),
            direction: FieldDirection::LongestEdge,
            implement_width_m: 1.5,
            overlap_m: 0.0,
            offset_m: 0.0,
            side: Side::Left,
            headland_m: headland,
            turn_speed_mps: 0.3,
            turn_radius_m: None,
            turn: TurnKind::Pivot,
            order: PassOrder::Boustrophedon,
            skip: 1,
            headland_passes: n,
        }
    }

    fn plan_of(f: &FieldConfig) -> Result<ab::FieldPlan, Error> {
        ab::plan(f, &crate::route::test_robot(), 0.1)
    }

    /// Two headland passes around a 30 × 40 m rectangle, a 3 m headland: they come after the
    /// field's passes, pass k lies 0.75 + 1.5·k m in from every edge of the boundary (to the
    /// inset's slack), is the rectangle inset by that much (perimeter 2·(30 + 40 − 4·inset)),
    /// turns on the spot at its four corners (the ways to and between them add two pivots
    /// each), and the route joins them to the last pass.
    #[test]
    fn headland_passes_are_insets_at_the_spacing_with_pivots_at_the_corners() {
        let f = field(30.0, 40.0, 2, 3.0);
        let p = plan_of(&f).unwrap();
        let g = p.route.segments();
        let first = g
            .iter()
            .position(|g| g.kind == SegmentKind::Headland)
            .unwrap();
        assert!(g[..first].iter().all(|g| g.kind != SegmentKind::Headland));
        let rings: Vec<_> = g[first..]
            .iter()
            .filter(|g| g.kind == SegmentKind::Headland)
            .collect();
        assert_eq!(rings.iter().map(|g| g.index).collect::<Vec<_>>(), [1, 0]);
        let boundary = geo::LineString::from(f.boundary_m.as_ref().unwrap()[0].clone());
        for r in rings {
            let inset = 0.75 + 1.5 * r.index as f64 + INSET_SLACK_M;
            let want = 2.0 * (30.0 + 40.0 - 4.0 * inset);
            assert!(
                (r.s_end - r.s_start - want).abs() < 1e-6,
                "{} vs {want}",
                r.s_end - r.s_start
            );
            let pieces: Vec<_> = p.route.pieces_of(r).map(|(_, q)| *q).collect();
            for q in &pieces {
                for e in [q.at(0.0), q.end()] {
                    let d = Euclidean.distance(&Point::new(e.x, e.y), &boundary);
                    assert!((d - inset).abs() < 1e-6, "ring {}: {d}", r.index);
                }
                assert_eq!(q.curvature, 0.0);
            }
            let pivots: Vec<f64> = pieces
                .windows(2)
                .filter(|w| w[1].is_pivot())
                .map(|w| wrap(w[1].h0 - w[0].h0))
                .collect();
            // Its corners, counter-clockwise: four quarter turns left, and no other pivot
            // (its first piece, the turn onto it, is not among these).
            assert_eq!(
                pivots
                    .iter()
                    .filter(|a| (**a - PI / 2.0).abs() < 1e-9)
                    .count(),
                4
            );
            assert!(pivots.len() <= 4);
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(16))]

        /// Random convex quadrilaterals to octagons (60–120 m across) with six headland
        /// passes of a 1.4–2 m implement (an 8.4–12 m headland) and pivot turns: planned,
        /// the headland passes after the field's, innermost first, each straight pieces whose
        /// ends lie exactly its inset in from the boundary (a corner of a convex inset is its
        /// inset from both its edges), inside the field by the half width (the planner's
        /// clearance, checked again here from the pieces).
        #[test]
        fn random_convex_fields_get_their_headland_passes_at_their_insets(
            n in 4usize..=8,
            a in 30.0..60.0f64,
            b in 30.0..60.0f64,
            turn in 0.0..PI,
            jitter in proptest::collection::vec(-1.0..1.0f64, 8),
            width in 1.4..2.0f64,
        ) {
            let ring = crate::route::test_convex(n, a, b, turn, &jitter);
            let mut f = field(30.0, 40.0, 6, 6.0 * width);
            (f.boundary_m, f.implement_width_m, f.direction_deg) = (Some(vec![ring.clone()]), width, None);
            let p = plan_of(&f);
            proptest::prop_assert!(p.is_ok(), "{:?}", p.err());
            let p = p.unwrap();
            let g = p.route.segments();
            let first = g.iter().position(|g| g.kind == SegmentKind::Headland).unwrap();
            let order: Vec<usize> = g[first..]
                .iter()
                .filter(|g| g.kind == SegmentKind::Headland)
                .map(|g| g.index)
                .collect();
            proptest::prop_assert_eq!(order, vec![5, 4, 3, 2, 1, 0]);
            proptest::prop_assert!(g[first..].iter().all(|g| g.kind != SegmentKind::Pass));
            let boundary = geo::LineString::from(ring);
            let h0 = 0.5 * width.max(0.6);
            for r in g.iter().filter(|g| g.kind == SegmentKind::Headland) {
                let inset = h0 + width * r.index as f64 + INSET_SLACK_M;
                for (_, q) in p.route.pieces_of(r) {
                    proptest::prop_assert_eq!(q.curvature, 0.0);
                    for e in [q.at(0.0), q.end()] {
                        let d = Euclidean.distance(&Point::new(e.x, e.y), &boundary);
                        proptest::prop_assert!((d - inset).abs() < 1e-6, "pass {}: {} vs {}", r.index, d, inset);
                    }
                }
            }
        }
    }

    /// The headland passes must lie in the headland and reach its inner edge: 2 passes need
    /// a headland of [0.75 + 1.5, 0.75 + 1.5 + 0.75] m; an A-B field has none, and the error
    /// says so before anything is planned.
    #[test]
    fn a_headland_that_the_passes_do_not_fit_is_refused_with_its_range() {
        let e = plan_of(&field(30.0, 40.0, 2, 3.5)).unwrap_err().to_string();
        assert!(
            e.contains("field.headland_passes = 2 needs field.headland_m in [2.250, 3.000]"),
            "{e}"
        );
        let e = plan_of(&field(30.0, 40.0, 2, 2.2)).unwrap_err().to_string();
        assert!(e.contains("[2.250, 3.000] m"), "{e}");
        let mut ab = field(30.0, 40.0, 2, 3.0);
        (ab.boundary_m, ab.a_m, ab.b_m, ab.passes) =
            (None, Some([0.0, 0.0]), Some([0.0, 9.0]), Some(3));
        let e = ab.validate().unwrap_err().to_string();
        assert!(
            e.contains("field.headland_passes needs a boundary field"),
            "{e}"
        );
    }

    /// Without `headland_m` the headland is its passes' width, `n·(w − overlap)`; without
    /// either, the config is refused naming both.
    #[test]
    fn a_headland_of_passes_needs_no_width() {
        let frame = crate::geodesy::LocalFrame::new(32.0, 118.0, 0.0);
        let mut f = field(30.0, 40.0, 3, f64::NAN);
        f.overlap_m = 0.1;
        f.resolve_files(std::path::Path::new("."), &frame).unwrap();
        assert!((f.headland_m - 3.0 * 1.4).abs() < 1e-12, "{}", f.headland_m);
        assert!(f.validate().is_ok() && plan_of(&f).is_ok());
        let mut f = field(30.0, 40.0, 0, f64::NAN);
        f.resolve_files(std::path::Path::new("."), &frame).unwrap();
        let e = f.validate().unwrap_err().to_string();
        assert!(
            e.contains("field.headland_m is missing") && e.contains("field.headland_passes"),
            "{e}"
        );
    }

    /// The sweep of a rectangle's headland band (2 passes of a 1.5 m implement, 3 m wide)
    /// along the planned headland passes themselves covers the band but, at each of the 4
    /// corners of each pass, the corner of its strip outside the sector its implement sweeps
    /// turning there: (w/2)² less the sector's polygon of n = ⌈(π/2)/JOIN_STEP_RAD⌉ chords,
    /// n·(w/2)²/2·sin(π/(2n)), 8 of them.
    #[test]
    fn the_planned_headland_passes_sweep_the_band_but_their_outer_corners() {
        let f = field(30.0, 40.0, 2, 3.0);
        let p = plan_of(&f).unwrap();
        let tracks: Vec<Vec<[f64; 2]>> = p
            .route
            .segments()
            .iter()
            .filter(|g| g.kind == SegmentKind::Headland)
            .map(|g| {
                let mut pts: Vec<[f64; 2]> = Vec::new();
                for (_, q) in p.route.pieces_of(g) {
                    let n = (q.len / 0.05).ceil() as usize;
                    pts.extend((0..=n).map(|i| {
                        let a = q.at(q.len * i as f64 / n.max(1) as f64);
                        [a.x, a.y]
                    }));
                }
                pts
            })
            .collect();
        let s = swept(&p, 3.0, 1.5, &tracks);
        let band = 30.0 * 40.0 - 24.0 * 34.0;
        assert!((s.band_m2 - band).abs() < 1e-6, "{}", s.band_m2);
        let n = (PI / 2.0 / JOIN_STEP_RAD).ceil();
        let corners = 8.0 * 0.75f64.powi(2) * (1.0 - 0.5 * n * (PI / (2.0 * n)).sin());
        let gap = s.band_m2 - s.covered_m2;
        // The slack moves every strip 0.1 mm in, so the boundary keeps a 0.1 mm sliver:
        // 0.1 mm × 140 m = 0.014 m².
        let sliver = INSET_SLACK_M * 2.0 * (30.0 + 40.0);
        assert!(
            (gap - corners - sliver).abs() < 1e-3,
            "{gap} vs {corners} + {sliver}"
        );
    }
}
