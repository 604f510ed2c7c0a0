//! Fields given by their boundary: a polygon (GeoJSON, WGS84 or local metres), its holes
//! obstacles. The geometry that is not ours to write comes from `geo`: the headland inset
//! (a negative buffer of the boundary, which also grows every hole by the headland), the
//! strip each pass's implement sweeps clipped to the worked area (a boolean intersection),
//! validity (self-intersection, holes outside the boundary), distances and areas. Written
//! here: the turns (the closed forms of [`super::turn`]) and the bypass of an obstacle, whose
//! geometry is closed-form too:
//!
//! ```text
//! Around a circle of radius R centred q off the pass (q < R), with fillets of radius r, in
//! the robot's frame (x along the pass, O at (x_O, −q)):
//!   D = √((R + r)² − (r + q)²),   φ = atan2(D, r + q)
//!   line to x_O − D, arc r left by φ, arc R right by 2φ, arc r left by φ: back on the pass
//!   at x_O + D, heading unchanged.
//! ```
//!
//! Passes run in the chosen direction (`field.direction_deg`, the boundary's longest edge, or
//! the edge direction that needs the fewest passes), `width − overlap` apart, the first with
//! the implement's edge on the worked area's edge. A pass the boundary cuts in two (a concave
//! edge across it) is refused, naming the pass: such a field needs splitting into cells.

use geo::{
    Area, BooleanOps, Buffer, Centroid, Contains, Coord, Distance, Euclidean, LineString,
    MultiPolygon, Point, Polygon, Validation,
};

use super::ab::{pass_order, turn_radius, turn_shape, FieldPlan};
use super::piece::Turtle;
use super::SegmentKind;
use crate::config::{
    FieldConfig, FieldDirection, RobotConfig, MAX_COORD_M, MAX_LENGTH_M, MAX_PASSES,
};
use crate::error::Error;
use crate::geodesy::LocalFrame;

/// Most vertices a field's rings may have in all: a surveyed field has hundreds.
pub const MAX_VERTICES: usize = 100_000;

/// A drawn or checked curve has a point at least this often (m).
const SAMPLE_M: f64 = 0.05;

/// Rings (exterior first, then holes; local metres) of the one polygon in a GeoJSON text.
/// Coordinates are WGS84 longitude, latitude (RFC 7946), placed in `frame`; a feature whose
/// properties say `"frame": "local_m"` gives local metres (east, north) instead. `file` names
/// the text in errors.
pub fn read_geojson(
    text: &str,
    file: &str,
    frame: &LocalFrame,
) -> Result<Vec<Vec<[f64; 2]>>, Error> {
    use geojson::{GeoJson, GeometryValue};
    let bad = |what: String| Error::invalid(format!("{file}: {what}"));
    let doc: GeoJson = text.parse().map_err(|e| {
        bad(format!(
            "not GeoJSON ({e}); a field is a Feature (or a FeatureCollection of one) with a \
             Polygon geometry"
        ))
    })?;
    let features: Vec<(Option<geojson::Geometry>, bool)> = match doc {
        GeoJson::Geometry(g) => vec![(Some(g), false)],
        GeoJson::Feature(f) => vec![(f.geometry.clone(), local(&f))],
        GeoJson::FeatureCollection(c) => c
            .features
            .iter()
            .map(|f| (f.geometry.clone(), local(f)))
            .collect(),
    };
    let mut found = None;
    for (i, (g, local_m)) in features.into_iter().enumerate() {
        let Some(g) = g else { continue };
        match g.value {
            GeometryValue::Polygon { coordinates } => {
                if found.is_some() {
                    return Err(bad(format!(
                        "feature {i} is a second Polygon; a file holds one field (its holes \
                         are the obstacles): keep one"
                    )));
                }
                found = Some((i, coordinates, local_m));
            }
            other => {
                return Err(bad(format!(
                    "feature {i} is a {}, not a Polygon: give the field as one Polygon, its \
                     obstacles as the polygon's holes",
                    other.type_name()
                )))
            }
        }
    }
    let (i, rings, local_m) = found
        .ok_or_else(|| bad("no Polygon: give the field's boundary as a Polygon feature".into()))?;
    let total: usize = rings.iter().map(Vec::len).sum();
    if total > MAX_VERTICES {
        return Err(bad(format!(
            "feature {i} has {total} vertices, more than {MAX_VERTICES}: simplify the boundary"
        )));
    }
    let mut out = Vec::with_capacity(rings.len());
    for (r, ring) in rings.iter().enumerate() {
        let mut pts = Vec::with_capacity(ring.len());
        for (k, p) in ring.iter().enumerate() {
            let p = p.as_slice();
            let at = || format!("feature {i}, ring {r}, position {k}");
            let (Some(&a), Some(&b)) = (p.first(), p.get(1)) else {
                return Err(bad(format!("{}: a position needs two numbers", at())));
            };
            let xy = if local_m {
                [a, b]
            } else {
                if !(a.abs() <= 180.0 && b.abs() <= 90.0) {
                    return Err(bad(format!(
                        "{}: ({a}, {b}) is not a WGS84 longitude, latitude; for local metres \
                         set the feature's property \"frame\": \"local_m\"",
                        at()
                    )));
                }
                let e = frame.to_enu(b, a, 0.0);
                [e.x, e.y]
            };
            pts.push(xy);
        }
        out.push(pts);
    }
    outline(&out).map_err(|e| e.within(format!("{file}: feature {i}")))?;
    Ok(out)
}

/// True if the feature's properties ask for local metres.
fn local(f: &geojson::Feature) -> bool {
    f.property("frame").and_then(|v| v.as_str()) == Some("local_m")
}

/// The field as a valid polygon: each ring of at least three distinct points within
/// [`MAX_COORD_M`], none crossing itself or another, the holes inside the boundary.
pub fn outline(rings: &[Vec<[f64; 2]>]) -> Result<Polygon<f64>, Error> {
    let Some((exterior, holes)) = rings.split_first() else {
        return Err(Error::invalid("the field has no boundary ring"));
    };
    let total: usize = rings.iter().map(Vec::len).sum();
    if total > MAX_VERTICES {
        return Err(Error::invalid(format!(
            "{total} vertices, more than {MAX_VERTICES}: simplify the boundary"
        )));
    }
    let ring = |r: usize, pts: &[[f64; 2]]| -> Result<LineString<f64>, Error> {
        let mut distinct: Vec<[f64; 2]> = Vec::with_capacity(pts.len());
        for (k, p) in pts.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite() && p[0].abs().max(p[1].abs()) <= MAX_COORD_M)
            {
                return Err(Error::invalid(format!(
                    "ring {r}, point {k}: ({}, {}) must be finite and within {MAX_COORD_M} m \
                     of the local origin (gps.origin_lat_deg, gps.origin_lon_deg)",
                    p[0], p[1]
                )));
            }
            if !distinct.contains(p) {
                distinct.push(*p);
            }
        }
        if distinct.len() < 3 {
            return Err(Error::invalid(format!(
                "ring {r} has {} distinct points: a ring needs at least three",
                distinct.len()
            )));
        }
        // −0 as 0: geo's relate graph takes the two for different points and panics.
        Ok(LineString::from(
            pts.iter()
                .map(|p| [p[0] + 0.0, p[1] + 0.0])
                .collect::<Vec<_>>(),
        ))
    };
    let poly = Polygon::new(
        ring(0, exterior)?,
        holes
            .iter()
            .enumerate()
            .map(|(k, h)| ring(k + 1, h))
            .collect::<Result<_, _>>()?,
    );
    // A panic inside geo on a degenerate ring is a refusal too, never a crash.
    let checked = std::panic::catch_unwind(|| poly.check_validation().map_err(|e| e.to_string()))
        .unwrap_or_else(|_| Err("its geometry is degenerate".into()));
    checked.map_err(|e| {
        Error::invalid(format!(
            "the polygon is not valid ({e}): a boundary must not cross itself, and each hole \
             must lie inside it without touching another"
        ))
    })?;
    if poly.unsigned_area() <= 0.0 {
        return Err(Error::invalid("the polygon encloses no area"));
    }
    Ok(poly)
}

/// The pass heading for `field` over `outline` (rad): `direction_deg` (east = 0, counter-
/// clockwise), else the longest edge's, else the edge direction with the fewest passes over
/// `worked` (ties to the longer edge).
fn direction(field: &FieldConfig, outline: &Polygon<f64>, worked: &MultiPolygon<f64>) -> f64 {
    if let Some(d) = field.direction_deg {
        return d.to_radians();
    }
    let mut edges: Vec<(f64, f64)> = outline
        .exterior()
        .lines()
        .map(|l| (l.dx().hypot(l.dy()), l.dy().atan2(l.dx())))
        .filter(|e| e.0 > 0.0)
        .collect();
    edges.sort_by(|a, b| b.0.total_cmp(&a.0));
    match field.direction {
        FieldDirection::LongestEdge => edges[0].1,
        FieldDirection::FewestTurns => {
            let across = |h: f64| {
                let (l0, l1) = lateral_extent(worked, h);
                l1 - l0
            };
            edges
                .iter()
                .map(|e| e.1)
                .min_by(|&a, &b| across(a).total_cmp(&across(b)))
                .unwrap_or(edges[0].1)
        }
    }
}

/// Coordinates along heading `h` and to its left.
#[derive(Clone, Copy)]
struct Axis {
    u: [f64; 2],
    n: [f64; 2],
}

impl Axis {
    fn new(h: f64) -> Axis {
        let (s, c) = h.sin_cos();
        Axis {
            u: [c, s],
            n: [-s, c],
        }
    }
    fn sl(&self, x: f64, y: f64) -> (f64, f64) {
        (x * self.u[0] + y * self.u[1], x * self.n[0] + y * self.n[1])
    }
    fn xy(&self, s: f64, l: f64) -> [f64; 2] {
        [s * self.u[0] + l * self.n[0], s * self.u[1] + l * self.n[1]]
    }
}

/// The lowest and highest lateral coordinate of `m` across heading `h`.
fn lateral_extent(m: &MultiPolygon<f64>, h: f64) -> (f64, f64) {
    let a = Axis::new(h);
    m.iter()
        .flat_map(|p| p.exterior().coords())
        .map(|c| a.sl(c.x, c.y).1)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), l| {
            (lo.min(l), hi.max(l))
        })
}

/// A pass across the field: its number, lateral position, and the along-pass ranges where
/// its strip meets the worked area.
type Swath = (usize, f64, Vec<(f64, f64)>);

/// `runs` (sorted, disjoint) without the intervals of `cut`.
fn subtract(runs: Vec<(f64, f64)>, cut: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = runs;
    for &(c0, c1) in cut {
        out = out
            .into_iter()
            .flat_map(|(a, b)| {
                if c1 <= a || c0 >= b {
                    vec![(a, b)]
                } else {
                    [(a, c0), (c1, b)]
                        .into_iter()
                        .filter(|r| r.1 > r.0)
                        .collect()
                }
            })
            .collect();
    }
    out
}

/// What a gap between two worked stretches of one pass is.
enum Gap {
    /// Around hole `i` of the outline.
    Obstacle(usize),
    /// Outside the boundary: a concave edge crosses the pass.
    Concave,
}

/// Plans a boundary field: passes across `rings` (exterior then holes, local metres) inside
/// the headland, bypasses around the holes, headland turns between passes.
pub fn plan(
    rings: &[Vec<[f64; 2]>],
    field: &FieldConfig,
    robot: &RobotConfig,
    margin: f64,
) -> Result<FieldPlan, Error> {
    // A panic inside geo on a near-degenerate shape is a refusal, never a crash.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        plan_checked(rings, field, robot, margin)
    }))
    .unwrap_or_else(|_| {
        Err(Error::invalid(
            "field.boundary: the geometry library failed on this boundary (a near-degenerate \
             shape): simplify it or move its vertices apart",
        ))
    })
}

fn plan_checked(
    rings: &[Vec<[f64; 2]>],
    field: &FieldConfig,
    robot: &RobotConfig,
    margin: f64,
) -> Result<FieldPlan, Error> {
    let outline = outline(rings).map_err(|e| e.within("field.boundary"))?;
    let radius = turn_radius(field, robot, margin)?;
    let (decel, rate) = super::ab::braking(field, robot, margin);
    let w = field.implement_width_m;
    let spacing = w - field.overlap_m;
    let half_width = 0.5 * robot.track_width_m.max(w);
    let worked = outline.buffer(-field.headland_m);
    if worked.unsigned_area() <= 1e-6 {
        return Err(Error::invalid(format!(
            "field.headland_m = {} m leaves nothing of the field to work: lower it",
            field.headland_m
        )));
    }
    let heading = direction(field, &outline, &worked);
    let axis = Axis::new(heading);
    let (l_lo, l_hi) = lateral_extent(&worked, heading);
    if l_hi - l_lo < w {
        return Err(Error::invalid(format!(
            "field.implement_width_m = {w} m is wider than the field inside the headland across \
             the passes ({:.3} m): a narrower implement, a narrower headland, or another pass \
             direction (field.direction_deg)",
            l_hi - l_lo
        )));
    }
    let clear = Clearance {
        outline: &outline,
        need: half_width,
        headland: field.headland_m,
    };
    // The worked area's extent along the passes; each strip spans it and a metre more.
    let (along_lo, along_hi) = lateral_extent(&worked, heading - std::f64::consts::FRAC_PI_2);
    let (s_lo, s_hi) = (along_lo - 1.0, along_hi + 1.0);
    let extent = (along_hi - along_lo).max(l_hi - l_lo);
    if extent > MAX_LENGTH_M {
        return Err(Error::invalid(format!(
            "the field is {extent:.0} m across, more than {MAX_LENGTH_M} m: split it into parts"
        )));
    }
    // Swaths: the implement's strip of each pass, clipped to the worked area.
    let count = ((l_hi - l_lo - w) / spacing - 1e-9).ceil().max(0.0) + 1.0;
    if count > MAX_PASSES as f64 {
        return Err(Error::invalid(format!(
            "{count:.0} passes of {spacing} m (field.implement_width_m − field.overlap_m) across \
             {:.1} m: more than {MAX_PASSES}; a wider spacing or a smaller field",
            l_hi - l_lo
        )));
    }
    let count = count as usize;
    // The obstacles: what a pass's body must not cross, even where it leaves the implement's
    // strip in one piece (an obstacle beside the line, closer than the half width).
    let blockers: Vec<Polygon<f64>> = outline
        .interiors()
        .iter()
        .map(|r| Polygon::new(r.clone(), vec![]))
        .collect();
    let along = |m: &MultiPolygon<f64>| -> Vec<(f64, f64)> {
        m.iter()
            .filter(|p| p.unsigned_area() > 1e-6)
            .map(|p| {
                p.exterior()
                    .coords()
                    .map(|c| axis.sl(c.x, c.y).0)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                        (a.min(s), b.max(s))
                    })
            })
            .collect()
    };
    let band = |l: f64, half: f64| {
        Polygon::new(
            LineString::from(vec![
                axis.xy(s_lo, l - half),
                axis.xy(s_hi, l - half),
                axis.xy(s_hi, l + half),
                axis.xy(s_lo, l + half),
                axis.xy(s_lo, l - half),
            ]),
            vec![],
        )
    };
    let mut swaths: Vec<Swath> = Vec::new();
    for k in 0..count {
        let l = l_lo + 0.5 * w + k as f64 * spacing + field.offset_m;
        let mut parts = along(&band(l, 0.5 * w).intersection(&worked));
        if parts.is_empty() {
            continue;
        }
        parts.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Parts whose s-ranges overlap are one stretch of the pass.
        let mut merged: Vec<(f64, f64)> = Vec::new();
        for p in parts {
            match merged.last_mut() {
                Some(m) if p.0 <= m.1 => m.1 = m.1.max(p.1),
                _ => merged.push(p),
            }
        }
        let body = band(l, half_width);
        let blocked: Vec<(f64, f64)> = blockers
            .iter()
            .flat_map(|h| along(&body.intersection(h)))
            .collect();
        swaths.push((k, l, subtract(merged, &blocked)));
    }
    if swaths.is_empty() {
        return Err(Error::invalid(
            "no pass crosses the field inside the headland: check field.direction_deg and \
             field.offset_m",
        ));
    }
    let order = pass_order(swaths.len(), field.order, field.skip);
    let mut stretches = Vec::new();
    let mut passes = Vec::new();
    let mut offsets = vec![f64::NAN; count];
    let mut last_end: Option<(usize, f64, f64, f64)> = None; // (pass, s, l, direction ±1)
    for (n, &i) in order.iter().enumerate() {
        let (k, l, parts) = &swaths[i];
        let (k, l) = (*k, *l);
        offsets[k] = l - (l_lo + 0.5 * w);
        let d = if n % 2 == 0 { 1.0 } else { -1.0 };
        // In driving order, s measured along the driving direction.
        let mut runs: Vec<(f64, f64)> = parts.iter().map(|&(a, b)| (a * d, b * d)).collect();
        if d < 0.0 {
            runs = runs.into_iter().rev().map(|(a, b)| (b, a)).collect();
        }
        let h = if d > 0.0 {
            heading
        } else {
            heading + std::f64::consts::PI
        };
        let start = runs[0].0;
        if let Some((k_e, s_e, l_e, d_e)) = last_end {
            // The turn from the last pass's end to this pass's start, in the last pass's frame.
            let lat = (l - l_e).abs();
            let shape = turn_shape(field.turn, lat, radius, rate, k_e)?;
            let ext = start * d * d_e - s_e; // beyond the last end (+) or short of it (−)
            let p0 = axis.xy(s_e * d_e, l_e);
            let mut t = Turtle::new(
                p0[0],
                p0[1],
                if d_e > 0.0 {
                    heading
                } else {
                    heading + std::f64::consts::PI
                },
            );
            t.line(ext);
            let left = (l - l_e) * d_e > 0.0;
            shape.append(&mut t, lat, radius, rate, left);
            t.line(-ext);
            clear.check(
                &t.pieces,
                &format!("the {} turn after pass {k_e}", shape.name()),
            )?;
            stretches.push((SegmentKind::Turn(shape), k_e, t.pieces));
        }
        let p0 = axis.xy(start * d, l);
        let first = p0;
        let mut t = Turtle::new(p0[0], p0[1], h);
        let mut at = start;
        for (r, &(_, b)) in runs.iter().enumerate() {
            // The gap after this run, if any: a bypass around the obstacle in it (implement
            // up), which may start before the run ends (the run is cut short there).
            let next = runs.get(r + 1).map(|&(a, _)| a);
            let by = match next {
                Some(a) => {
                    let mid = axis.xy(0.5 * (b + a) * d, l);
                    match gap_kind(&outline, mid) {
                        Gap::Obstacle(j) => Some((
                            j,
                            Bypass::of(
                                &outline.interiors()[j],
                                &axis,
                                (l, d),
                                (b, a),
                                radius,
                                half_width,
                            ),
                        )),
                        Gap::Concave => {
                            return Err(Error::invalid(format!(
                                "pass {k}: the field's boundary cuts it in two near ({:.2}, \
                                 {:.2}) (a concave edge across the passes); such a field needs \
                                 splitting into parts, or another pass direction \
                                 (field.direction_deg)",
                                mid[0], mid[1]
                            )))
                        }
                    }
                }
                None => None,
            };
            let end = by.as_ref().map_or(b, |(_, y)| b.min(y.lo));
            if end > at {
                t.line(end - at);
                at = end;
            }
            if let Some((j, y)) = by {
                if !t.pieces.is_empty() {
                    clear.check(&t.pieces, &format!("pass {k}"))?;
                    stretches.push((SegmentKind::Pass, k, std::mem::take(&mut t.pieces)));
                }
                at = y.append(&mut t, at);
                clear.check(
                    &t.pieces,
                    &format!("the bypass of obstacle {} on pass {k}", j + 1),
                )?;
                stretches.push((SegmentKind::Bypass, k, std::mem::take(&mut t.pieces)));
            }
        }
        if !t.pieces.is_empty() {
            clear.check(&t.pieces, &format!("pass {k}"))?;
            stretches.push((SegmentKind::Pass, k, t.pieces));
        }
        passes.push((first, axis.xy(at * d, l)));
        last_end = Some((k, at, l, d));
    }
    if let (Some((k, at, l, d)), true) = (last_end, field.headland_passes > 0) {
        let e = axis.xy(at * d, l);
        let from = super::headland::From {
            x: e[0],
            y: e[1],
            heading: if d > 0.0 {
                heading
            } else {
                heading + std::f64::consts::PI
            },
            pass: k,
        };
        let exterior = Polygon::new(outline.exterior().clone(), vec![]);
        stretches.extend(super::headland::plan(
            &exterior,
            field,
            half_width,
            from,
            &|p, what| clear.check(p, what),
        )?);
    }
    let ring = |ls: &LineString<f64>| ls.coords().map(|c| [c.x, c.y]).collect::<Vec<_>>();
    Ok(FieldPlan {
        route: super::ab::route(stretches, field, robot, decel)?,
        spacing,
        radius,
        curvature_rate: rate,
        passes,
        offsets,
        heading,
        origin: axis.xy(along_lo, l_lo + 0.5 * w),
        lateral: axis.n,
        along: along_hi - along_lo,
        outline: std::iter::once(ring(outline.exterior()))
            .chain(outline.interiors().iter().map(ring))
            .collect(),
        worked: worked
            .iter()
            .map(|p| {
                std::iter::once(ring(p.exterior()))
                    .chain(p.interiors().iter().map(ring))
                    .collect()
            })
            .collect(),
    })
}

/// Whether the gap of a pass at `mid` is an obstacle's (the hole nearest to it, `mid` inside
/// the boundary) or the outside's.
fn gap_kind(outline: &Polygon<f64>, mid: [f64; 2]) -> Gap {
    let p = Point::new(mid[0], mid[1]);
    let in_hole = outline
        .interiors()
        .iter()
        .position(|h| Polygon::new(h.clone(), vec![]).contains(&p));
    if let Some(j) = in_hole {
        return Gap::Obstacle(j);
    }
    if !outline.contains(&p) {
        return Gap::Concave;
    }
    let to_exterior = Euclidean.distance(&p, outline.exterior());
    let nearest_hole = outline
        .interiors()
        .iter()
        .enumerate()
        .map(|(j, h)| (j, Euclidean.distance(&p, h)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match nearest_hole {
        Some((j, dh)) if dh < to_exterior => Gap::Obstacle(j),
        _ => Gap::Concave,
    }
}

/// The way around one obstacle on one pass: a straight transit when the pass clears the
/// obstacle's bounding circle (grown by the half width), else the closed-form bypass of the
/// module doc, on the side of the pass away from the circle's centre. `lo..hi` is its span
/// along the pass, in driving coordinates.
struct Bypass {
    lo: f64,
    hi: f64,
    /// Where the pass's next worked stretch begins: the implement goes down there.
    resume: f64,
    /// Fillet turn (rad, signed: positive left), the circle's radius, the fillets' radius.
    arcs: Option<(f64, f64, f64)>,
}

impl Bypass {
    /// Around `hole` for the pass at lateral `l` driven in direction `d` (±1), across the
    /// pass's gap `gap` (driving coordinates).
    fn of(
        hole: &LineString<f64>,
        axis: &Axis,
        (l, d): (f64, f64),
        gap: (f64, f64),
        r: f64,
        half_width: f64,
    ) -> Bypass {
        let poly = Polygon::new(hole.clone(), vec![]);
        let c = poly
            .centroid()
            .map(|p| p.0)
            .unwrap_or(Coord { x: 0.0, y: 0.0 });
        let big = hole
            .coords()
            .map(|p| (p.x - c.x).hypot(p.y - c.y))
            .fold(0.0, f64::max)
            + half_width;
        // Never tighter than the turn radius the wheels allow.
        let big = big.max(r);
        let (cs, cl) = axis.sl(c.x, c.y);
        let x_o = cs * d;
        // The centre's offset to the robot's left.
        let y_o = (cl - l) * d;
        let q = y_o.abs();
        if q >= big {
            return Bypass {
                lo: gap.0,
                hi: gap.1,
                resume: gap.1,
                arcs: None,
            };
        }
        let dd = ((big + r).powi(2) - (r + q).powi(2)).sqrt();
        let phi = dd.atan2(r + q);
        // Left around a centre on the right, and the other way.
        let side = if y_o <= 0.0 { 1.0 } else { -1.0 };
        Bypass {
            lo: x_o - dd,
            hi: x_o + dd,
            resume: gap.1,
            arcs: Some((side * phi, big, r)),
        }
    }

    /// Drives `t` from `at` (driving coordinates) around the obstacle and on to where the
    /// next worked stretch begins; returns where it is then.
    fn append(&self, t: &mut Turtle, at: f64) -> f64 {
        let from = self.lo.max(at);
        t.line(self.lo - at);
        let back = match self.arcs {
            Some((phi, big, r)) => {
                t.arc(r, phi);
                t.arc(big, -2.0 * phi);
                t.arc(r, phi);
                from + (self.hi - self.lo)
            }
            None => from,
        };
        t.line(self.resume - back);
        back.max(self.resume)
    }
}

/// The room a turn or bypass must keep: inside the boundary, out of every hole, the robot's
/// (or the implement's) half width from both.
struct Clearance<'a> {
    outline: &'a Polygon<f64>,
    need: f64,
    headland: f64,
}

impl Clearance<'_> {
    /// Checks every point of `t`'s pieces; `what` names the manoeuvre in the error.
    fn check(&self, pieces: &[super::piece::Piece], what: &str) -> Result<(), Error> {
        let mut worst: Option<(f64, [f64; 2])> = None;
        for p in pieces {
            // A line is checked exactly (its distance to each ring and its ends inside); an
            // arc at points SAMPLE_M apart.
            let n = if p.is_line() {
                1
            } else {
                ((p.len / SAMPLE_M).ceil() as usize).clamp(1, 10_000)
            };
            if p.is_line() {
                let e = p.end();
                let seg = geo::Line::new(Coord { x: p.x0, y: p.y0 }, Coord { x: e.x, y: e.y });
                let room = std::iter::once(self.outline.exterior())
                    .chain(self.outline.interiors())
                    .map(|r| Euclidean.distance(&seg, r))
                    .fold(f64::INFINITY, f64::min);
                if worst.is_none_or(|w| room < w.0) {
                    worst = Some((room, [p.x0, p.y0]));
                }
            }
            for i in 0..=n {
                let q = p.at(p.len * i as f64 / n as f64);
                let pt = Point::new(q.x, q.y);
                let inside =
                    self.outline.contains(&pt) || Euclidean.distance(&pt, self.outline) == 0.0;
                let room = if inside {
                    std::iter::once(self.outline.exterior())
                        .chain(self.outline.interiors())
                        .map(|r| Euclidean.distance(&pt, r))
                        .fold(f64::INFINITY, f64::min)
                } else {
                    -Euclidean.distance(&pt, self.outline)
                };
                if worst.is_none_or(|w| room < w.0) {
                    worst = Some((room, [q.x, q.y]));
                }
            }
        }
        match worst {
            Some((room, at)) if room < self.need - 1e-9 => Err(Error::invalid(format!(
                "{what} leaves the field: at ({:.2}, {:.2}) it is {room:.3} m from the boundary \
                 or an obstacle, where half the robot's or the implement's width, {:.3} m, is \
                 needed; set field.headland_m >= {:.3}, or a smaller turn radius \
                 (field.turn_speed_mps, field.turn_radius_m)",
                at[0],
                at[1],
                self.need,
                self.headland + self.need - room
            ))),
            _ => Ok(()),
        }
    }
}

/// The worked area across the passes at each of `stations` (m along the plan's frame from
/// its origin): the lateral intervals (m from pass 0's line, towards the plan's `lateral`)
/// where a line across the passes there meets the worked area, lowest first (geo's clip).
pub fn cross_sections(plan: &FieldPlan, stations: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let worked = worked_area(plan);
    let (o, n) = (plan.origin, plan.lateral);
    let u = [plan.heading.cos(), plan.heading.sin()];
    let (l_lo, l_hi) = plan.worked.iter().flatten().flatten().fold(
        (f64::INFINITY, f64::NEG_INFINITY),
        |(lo, hi), p| {
            let l = (p[0] - o[0]) * n[0] + (p[1] - o[1]) * n[1];
            (lo.min(l), hi.max(l))
        },
    );
    let at = |s: f64, l: f64| [o[0] + s * u[0] + l * n[0], o[1] + s * u[1] + l * n[1]];
    stations
        .iter()
        .map(|&s| {
            let line = geo::MultiLineString::new(vec![LineString::from(vec![
                at(s, l_lo - 1.0),
                at(s, l_hi + 1.0),
            ])]);
            let mut out: Vec<(f64, f64)> = worked
                .clip(&line, false)
                .iter()
                .filter_map(|ls| {
                    let ls: Vec<f64> = ls
                        .coords()
                        .map(|c| (c.x - o[0]) * n[0] + (c.y - o[1]) * n[1])
                        .collect();
                    let lo = ls.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = ls.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    (hi > lo).then_some((lo, hi))
                })
                .collect();
            out.sort_by(|a, b| a.0.total_cmp(&b.0));
            out
        })
        .collect()
}

/// The worked area's rings as `geo` polygons.
pub fn worked_area(plan: &FieldPlan) -> MultiPolygon<f64> {
    MultiPolygon::new(
        plan.worked
            .iter()
            .map(|rings| {
                let ls = |r: &Vec<[f64; 2]>| LineString::from(r.clone());
                Polygon::new(ls(&rings[0]), rings[1..].iter().map(ls).collect())
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{PassOrder, Side, TurnKind};
    use crate::reference::Path;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    use super::super::test_robot as robot;

    fn field(rings: Vec<Vec<[f64; 2]>>, width: f64, headland: f64, radius: f64) -> FieldConfig {
        FieldConfig {
            a_m: None,
            b_m: None,
            passes: None,
            boundary: None,
            boundary_m: Some(rings),
            direction_deg: None,
            direction: FieldDirection::LongestEdge,
            implement_width_m: width,
            overlap_m: 0.0,
            offset_m: 0.0,
            side: Side::Left,
            headland_m: headland,
            turn_speed_mps: 0.3,
            turn_radius_m: Some(radius),
            turn: TurnKind::Auto,
            order: PassOrder::Boustrophedon,
            skip: 1,
            headland_passes: 0,
        }
    }

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
    }

    /// A 20 × 40 m rectangle, 4 m headland, 1.5 m implement along the long (north) edges: a
    /// 12 × 32 m worked area, ⌈(12 − 1.5)/1.5⌉ + 1 = 8 passes of 32 m, 7 U turns of
    /// πr + d − 2r (r = 0.7 m); the same route as the A-B plan of that rectangle.
    #[test]
    fn a_rectangle_gives_the_closed_form_boustrophedon() {
        let mut f = field(vec![rect(0.0, 0.0, 20.0, 40.0)], 1.5, 4.0, 0.7);
        f.direction_deg = Some(90.0);
        let p = plan(f.boundary_m.as_ref().unwrap(), &f, &robot(), 0.1).unwrap();
        let want = 8.0 * 32.0 + 7.0 * (PI * 0.7 + 1.5 - 1.4);
        assert!(
            (p.route.length() - want).abs() < 1e-6,
            "{}",
            p.route.length()
        );
        assert_eq!(p.passes.len(), 8);
        // Pass 0 lies on the east edge of the worked area (the lowest lateral coordinate,
        // the left of north being west): the A-B line x = 16 − 0.75, passes to its left.
        let ab = FieldConfig {
            a_m: Some([15.25, 4.0]),
            b_m: Some([15.25, 36.0]),
            passes: Some(8),
            boundary_m: None,
            side: Side::Left,
            ..f.clone()
        };
        let q = super::super::ab::plan(&ab, &robot(), 0.1).unwrap();
        assert!((q.route.length() - p.route.length()).abs() < 1e-6);
        for (a, b) in p.passes.iter().zip(&q.passes) {
            for k in 0..2 {
                assert!(
                    (a.0[k] - b.0[k]).abs() < 1e-6 && (a.1[k] - b.1[k]).abs() < 1e-6,
                    "{a:?} {b:?}"
                );
            }
        }
    }

    /// The longest edge sets the direction; `fewest_turns` takes the edge across which the
    /// field is narrowest (a 20 × 40 m rectangle: along the 40 m edges either way).
    #[test]
    fn the_direction_follows_the_longest_edge_or_the_fewest_passes() {
        let mut f = field(vec![rect(0.0, 0.0, 40.0, 20.0)], 1.5, 4.0, 0.7);
        let p = plan(f.boundary_m.as_ref().unwrap(), &f, &robot(), 0.1).unwrap();
        assert!(p.heading.sin().abs() < 1e-12, "{}", p.heading);
        f.direction = FieldDirection::FewestTurns;
        let q = plan(f.boundary_m.as_ref().unwrap(), &f, &robot(), 0.1).unwrap();
        assert_eq!(q.passes.len(), p.passes.len());
        f.direction_deg = Some(90.0);
        let n = plan(f.boundary_m.as_ref().unwrap(), &f, &robot(), 0.1).unwrap();
        // Across the 40 m: ⌈(32 − 1.5)/1.5⌉ + 1 = 22 passes against 8.
        assert_eq!((n.passes.len(), p.passes.len()), (22, 8));
    }

    /// What every plan must satisfy, checked independently of the planner: passes straight,
    /// parallel to the heading and `spacing` apart (1 mm); every arc within the turn radius;
    /// every turn and bypass inside the boundary and out of the obstacles by the half width;
    /// the implement's strips cover at least `coverage` of the worked area.
    fn assert_plan_properties(
        p: &FieldPlan,
        f: &FieldConfig,
        rings: &[Vec<[f64; 2]>],
        coverage: Option<f64>,
    ) {
        let outline = outline(rings).unwrap();
        let half = 0.5 * robot().track_width_m.max(f.implement_width_m);
        let r = f.turn_radius_m.unwrap();
        for g in p.route.segments() {
            for (_, piece) in p.route.pieces_of(g) {
                match g.kind {
                    SegmentKind::Pass => {
                        assert_eq!(piece.curvature, 0.0);
                        // The body along the pass clears the boundary and every obstacle.
                        let e = piece.end();
                        let seg = geo::Line::new(
                            Coord {
                                x: piece.x0,
                                y: piece.y0,
                            },
                            Coord { x: e.x, y: e.y },
                        );
                        for ring in std::iter::once(outline.exterior()).chain(outline.interiors()) {
                            let d = Euclidean.distance(&seg, ring);
                            assert!(d >= half - 1e-6, "pass {}: {d} m from a ring", g.index);
                        }
                        assert!(
                            (piece.h0 - p.heading).sin().abs() < 1e-9,
                            "pass {} heading {} against {}",
                            g.index,
                            piece.h0,
                            p.heading
                        );
                    }
                    _ => {
                        assert!(piece.max_curvature() <= 1.0 / r + 1e-9, "{piece:?}");
                        let n = (piece.len / 0.1).ceil() as usize + 1;
                        for i in 0..=n {
                            let q = piece.at(piece.len * i as f64 / n as f64);
                            let pt = Point::new(q.x, q.y);
                            assert!(
                                outline.contains(&pt),
                                "{:?} at {q:?} leaves the field",
                                g.kind
                            );
                            for ring in
                                std::iter::once(outline.exterior()).chain(outline.interiors())
                            {
                                let d = Euclidean.distance(&pt, ring);
                                assert!(
                                    d >= half - 1e-6,
                                    "{:?} at {q:?}: {d} m from a ring",
                                    g.kind
                                );
                            }
                        }
                    }
                }
            }
        }
        let mut offs: Vec<f64> = p
            .offsets
            .iter()
            .copied()
            .filter(|o| o.is_finite())
            .collect();
        offs.sort_by(f64::total_cmp);
        for w in offs.windows(2) {
            assert!((w[1] - w[0] - p.spacing).abs() < 1e-3, "{offs:?}");
        }
        // The lateral position of each pass piece agrees with its offset.
        let axis = Axis::new(p.heading);
        let l0 = {
            let g = p
                .route
                .segments()
                .iter()
                .find(|g| g.kind == SegmentKind::Pass)
                .unwrap();
            let q = p.route.at(g.s_start);
            axis.sl(q.x, q.y).1 - p.offsets[g.index]
        };
        for g in p
            .route
            .segments()
            .iter()
            .filter(|g| g.kind == SegmentKind::Pass)
        {
            let q = p.route.at(0.5 * (g.s_start + g.s_end));
            let l = axis.sl(q.x, q.y).1;
            assert!(
                (l - l0 - p.offsets[g.index]).abs() < 1e-6,
                "pass {}",
                g.index
            );
        }
        let worked = worked_area(p);
        let covered = swept(p, f.implement_width_m)
            .intersection(&worked)
            .unsigned_area();
        let area = worked.unsigned_area();
        if let Some(c) = coverage {
            assert!(covered >= c * area, "covered {covered} of {area} m²");
        }
    }

    /// A 30 × 50 m field with a 3 × 2 m obstacle in the middle: the passes across it go
    /// around it (bypasses), the rest are straight, and every property holds.
    #[test]
    fn an_obstacle_is_bypassed_and_the_field_still_covered() {
        let mut hole = rect(13.5, 24.0, 16.5, 26.0);
        hole.reverse();
        let rings = vec![rect(0.0, 0.0, 30.0, 50.0), hole];
        let f = field(rings.clone(), 1.5, 4.0, 0.7);
        let p = plan(&rings, &f, &robot(), 0.1).unwrap();
        let bypasses = p
            .route
            .segments()
            .iter()
            .filter(|g| g.kind == SegmentKind::Bypass)
            .count();
        // The hole grown by the 4 m headland spans x 9.5–20.5; the passes' lines are at
        // x = 4.75 + 1.5k, and those whose strip (0.75 m either side) it cuts in two,
        // x = 10.75 … 19.75 (7 of them), go around it; x = 9.25 keeps its strip beside it.
        assert_eq!(bypasses, 7, "{:?}", p.route.segments());
        assert_plan_properties(&p, &f, &rings, Some(0.99));
    }

    /// An obstacle beside a pass's line, which leaves the implement's strip in one piece but
    /// lies within the body's half width (3 m: a 6 m implement) of it: the pass goes around it
    /// all the same (here pass 1, its line x = 17 m, 2.5 m from the pole at x 19.5–20.5 m,
    /// and pass 0, its line at x = 23 m, 2.5 m from it on the other side).
    #[test]
    fn an_obstacle_beside_the_line_is_bypassed_too() {
        let mut pole = rect(19.5, 24.0, 20.5, 25.0);
        pole.reverse();
        let rings = vec![rect(0.0, 0.0, 30.0, 50.0), pole];
        let mut f = field(rings.clone(), 6.0, 4.0, 0.7);
        f.direction_deg = Some(90.0);
        let p = plan(&rings, &f, &robot(), 0.1).unwrap();
        let bypassed: Vec<usize> = p
            .route
            .segments()
            .iter()
            .filter(|g| g.kind == SegmentKind::Bypass)
            .map(|g| g.index)
            .collect();
        assert_eq!(bypassed, [0, 1], "{:?}", p.route.segments());
        // Going around, the two passes leave their strips beside the pole unworked (the cost
        // of a bypass, which a report shows as a gap): coverage is not the point here.
        assert_plan_properties(&p, &f, &rings, None);
    }

    /// A pole far smaller than the turn radius (0.2 m against 5 m): the way around it is no
    /// tighter than the radius the wheels allow.
    #[test]
    fn a_small_obstacle_is_bypassed_at_the_turn_radius() {
        let mut pole = rect(29.9, 49.9, 30.1, 50.1);
        pole.reverse();
        let rings = vec![rect(0.0, 0.0, 60.0, 100.0), pole];
        let mut f = field(rings.clone(), 1.5, 16.0, 5.0);
        f.direction_deg = Some(90.0);
        let p = plan(&rings, &f, &robot(), 0.1).unwrap();
        assert!(p
            .route
            .segments()
            .iter()
            .any(|g| g.kind == SegmentKind::Bypass));
        assert_plan_properties(&p, &f, &rings, Some(0.99));
    }

    /// A headland too narrow for the turns fails before anything runs, naming the turn and
    /// the width it needs.
    #[test]
    fn a_narrow_headland_names_the_turn_and_the_width_it_needs() {
        let f = field(vec![rect(0.0, 0.0, 20.0, 40.0)], 1.5, 1.0, 0.7);
        let e = plan(f.boundary_m.as_ref().unwrap(), &f, &robot(), 0.1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("turn after pass 0") && e.contains("field.headland_m >="),
            "{e}"
        );
    }

    #[test]
    fn an_implement_wider_than_the_field_and_passes_off_the_field_are_refused() {
        let f = field(vec![rect(0.0, 0.0, 10.0, 40.0)], 3.0, 4.0, 0.7);
        let e = plan(f.boundary_m.as_ref().unwrap(), &f, &robot(), 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("field.implement_width_m = 3 m is wider"), "{e}");
        let mut f = field(vec![rect(0.0, 0.0, 20.0, 40.0)], 1.5, 4.0, 0.7);
        f.offset_m = 100.0;
        let e = plan(f.boundary_m.as_ref().unwrap(), &f, &robot(), 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no pass crosses the field"), "{e}");
    }

    /// A concave edge across the passes is refused, naming the pass.
    #[test]
    fn a_concave_notch_across_the_passes_is_refused_naming_the_pass() {
        let rings = vec![vec![
            [0.0, 0.0],
            [30.0, 0.0],
            [30.0, 40.0],
            [16.0, 40.0],
            [15.0, 15.0],
            [14.0, 40.0],
            [0.0, 40.0],
            [0.0, 0.0],
        ]];
        let mut f = field(rings.clone(), 1.5, 3.0, 0.7);
        f.direction_deg = Some(0.0);
        let e = plan(&rings, &f, &robot(), 0.1).unwrap_err().to_string();
        assert!(e.contains("pass ") && e.contains("concave"), "{e}");
    }

    /// The implement's swept strip of every pass stretch of `plan`, `width` wide.
    fn swept(plan: &FieldPlan, width: f64) -> MultiPolygon<f64> {
        let mut all = MultiPolygon::new(vec![]);
        for g in plan.route.segments() {
            if g.kind != SegmentKind::Pass {
                continue;
            }
            let (a, b) = (plan.route.at(g.s_start), plan.route.at(g.s_end));
            let (a, b) = ([a.x, a.y], [b.x, b.y]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            if len <= 0.0 {
                continue;
            }
            let (nx, ny) = (-dy / len * 0.5 * width, dx / len * 0.5 * width);
            let strip = Polygon::new(
                LineString::from(vec![
                    [a[0] + nx, a[1] + ny],
                    [b[0] + nx, b[1] + ny],
                    [b[0] - nx, b[1] - ny],
                    [a[0] - nx, a[1] - ny],
                    [a[0] + nx, a[1] + ny],
                ]),
                vec![],
            );
            all = all.union(&strip);
        }
        all
    }

    fn frame() -> LocalFrame {
        LocalFrame::new(32.0201, 118.8503, 0.0)
    }

    /// Malformed, self-intersecting and degenerate boundaries each name the file, the feature
    /// and the fix.
    #[test]
    fn bad_geojson_names_the_file_the_feature_and_the_fix() {
        let poly = |c: &str| {
            format!(
                r#"{{"type":"Feature","properties":{{"frame":"local_m"}},"geometry":{{"type":"Polygon","coordinates":{c}}}}}"#
            )
        };
        let cases = [
            ("{\"type\": \"Feature\"", "not GeoJSON"),
            (
                r#"{"type":"Feature","properties":{},"geometry":{"type":"LineString","coordinates":[[0,0],[1,1]]}}"#,
                "feature 0 is a LineString, not a Polygon",
            ),
            (&poly("[[[0,0],[10,10],[10,0],[0,10],[0,0]]]"), "not valid"),
            (&poly("[[[0,0],[10,0],[0,0],[10,0]]]"), "2 distinct points"),
            (&poly("[[[0,0],[1e9,0],[0,10],[0,0]]]"), "within 1000000 m"),
            (
                r#"{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[0,0],[200,0],[0,1],[0,0]]]}}"#,
                "not a WGS84 longitude, latitude",
            ),
        ];
        for (text, want) in cases {
            let e = read_geojson(text, "f.geojson", &frame())
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("f.geojson"), "{e}");
            assert!(e.contains(want), "{want}: {e}");
        }
        let ok = read_geojson(
            &poly("[[[0,0],[10,0],[10,10],[0,10],[0,0]]]"),
            "f",
            &frame(),
        )
        .unwrap();
        assert_eq!(ok[0][2], [10.0, 10.0]);
    }

    /// The shipped field reads, and its rings come back in metres where the WGS84 positions
    /// put them (the file was written from these local corners, 1 cm).
    #[test]
    fn the_shipped_field_reads_in_local_metres() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/fields/irregular-with-well.geojson");
        let rings = read_geojson(&std::fs::read_to_string(&p).unwrap(), "f", &frame()).unwrap();
        assert_eq!(rings.len(), 2);
        for (got, want) in
            rings[0]
                .iter()
                .zip([[0.0, 0.0], [32.0, 3.0], [30.0, 48.0], [-4.0, 44.0]])
        {
            assert!(
                (got[0] - want[0]).abs() < 0.01 && (got[1] - want[1]).abs() < 0.01,
                "{got:?}"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// Random convex fields (4–8 corners, 40–120 m across) with an 8 m headland, which
        /// holds a 0.7 m turn with the implement across it at any corner angle these make:
        /// planned, with every property of [`assert_plan_properties`].
        #[test]
        fn random_convex_fields_are_planned_with_every_property(
            n in 4usize..=8,
            a in 20.0..60.0f64,
            b in 20.0..60.0f64,
            turn in 0.0..PI,
            jitter in proptest::collection::vec(-1.0..1.0f64, 8),
            width in 1.0..3.0f64,
        ) {
            let rings = vec![super::super::test_convex(n, a, b, turn, &jitter)];
            let f = field(rings.clone(), width, 8.0, 0.7);
            let p = plan(&rings, &f, &robot(), 0.1);
            prop_assert!(p.is_ok(), "{:?}", p.err());
            assert_plan_properties(&p.unwrap(), &f, &rings, Some(0.99));
        }

        /// Random rectangular fields with a random obstacle well inside (0.5–3 m square, in
        /// the middle fifth of each side, rotated passes): planned, and every property but
        /// coverage holds (going around costs the strips beside the obstacle): no piece
        /// within the half width of the boundary or the obstacle, arcs within the radius.
        #[test]
        fn random_fields_with_an_obstacle_are_planned_around_it(
            a in 40.0..80.0f64,
            b in 40.0..80.0f64,
            side in 0.5..3.0f64,
            fx in 0.4..0.6f64,
            fy in 0.4..0.6f64,
            width in 1.0..3.0f64,
            dir in 0.0..180.0f64,
        ) {
            let (cx, cy) = (fx * a, fy * b);
            let mut hole = rect(cx - side / 2.0, cy - side / 2.0, cx + side / 2.0, cy + side / 2.0);
            hole.reverse();
            let rings = vec![rect(0.0, 0.0, a, b), hole];
            let mut f = field(rings.clone(), width, 6.0, 0.7);
            f.direction_deg = Some(dir);
            let p = plan(&rings, &f, &robot(), 0.1);
            prop_assert!(p.is_ok(), "{:?}", p.err());
            let p = p.unwrap();
            prop_assert!(p.route.segments().iter().any(|g| g.kind == SegmentKind::Bypass));
            assert_plan_properties(&p, &f, &rings, None);
        }

        /// Random non-convex fields that no pass crosses twice: a rectangle whose north edge
        /// is dented in (1–10 m deep, anywhere in its middle), passes north-south, so each
        /// pass meets the dented edge once: always planned, with every property and the
        /// coverage of the convex fields.
        #[test]
        fn random_dented_fields_are_planned_with_every_property(
            a in 40.0..80.0f64,
            b in 40.0..80.0f64,
            fx in 0.3..0.7f64,
            depth in 1.0..10.0f64,
            width in 1.0..3.0f64,
        ) {
            let rings = vec![vec![[0.0, 0.0], [a, 0.0], [a, b], [fx * a, b - depth], [0.0, b], [0.0, 0.0]]];
            let mut f = field(rings.clone(), width, 6.0, 0.7);
            f.direction_deg = Some(90.0);
            let p = plan(&rings, &f, &robot(), 0.1);
            prop_assert!(p.is_ok(), "{:?}", p.err());
            assert_plan_properties(&p.unwrap(), &f, &rings, Some(0.99));
        }

        /// Random non-convex (star-shaped) fields: planned with every property, or refused
        /// with the error of a pass cut by a concave edge, or of a manoeuvre leaving the field.
        #[test]
        fn random_non_convex_fields_are_planned_or_refused_by_name(
            n in 5usize..=10,
            radii in proptest::collection::vec(18.0..40.0f64, 10),
            dir in 0.0..180.0f64,
        ) {
            let mut pts: Vec<[f64; 2]> = (0..n)
                .map(|i| {
                    let t = 2.0 * PI * i as f64 / n as f64;
                    [radii[i] * t.cos(), radii[i] * t.sin()]
                })
                .collect();
            pts.push(pts[0]);
            let rings = vec![pts];
            let mut f = field(rings.clone(), 1.5, 6.0, 0.7);
            f.direction_deg = Some(dir);
            match plan(&rings, &f, &robot(), 0.1) {
                Ok(p) => assert_plan_properties(&p, &f, &rings, Some(0.99)),
                Err(e) => {
                    let m = e.to_string();
                    prop_assert!(m.contains("concave") || m.contains("leaves the field"), "{m}");
                }
            }
        }

        /// Random text and mutated boundaries never panic: a polygon or an error naming the
        /// file.
        #[test]
        fn random_and_mutated_geojson_never_panics(
            cut in 0usize..400,
            flips in proptest::collection::vec((0usize..400, any::<u8>()), 0..6),
            junk in ".{0,64}",
        ) {
            let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../configs/fields/irregular-with-well.geojson");
            let mut text = std::fs::read(&p).unwrap();
            for (i, b) in flips {
                let i = i % text.len();
                text[i] = b;
            }
            text.truncate(text.len() - cut.min(text.len()));
            text.extend_from_slice(junk.as_bytes());
            let text = String::from_utf8_lossy(&text);
            if let Err(e) = read_geojson(&text, "f.geojson", &frame()) {
                prop_assert!(e.to_string().starts_with("f.geojson"));
            }
        }
    }
}

/// Fuzz campaign of the GeoJSON field reader, seeded from the shipped field and variants of
/// it (local metres, a bare geometry, a collection). Ignored in CI; `docs/fuzz.sh` runs it.
#[cfg(test)]
mod fuzz_geojson {
    use super::*;
    use crate::fuzz::{self, Mutator};

    const TOKENS: &[&[u8]] = &[
        b"\"type\"",
        b"\"Polygon\"",
        b"\"MultiPolygon\"",
        b"\"Feature\"",
        b"\"FeatureCollection\"",
        b"\"coordinates\"",
        b"\"geometry\"",
        b"\"properties\"",
        b"\"frame\": \"local_m\"",
        b"null",
        b"[0, 0]",
        b"[180.0000001, 90]",
        b"[[0,0],[1,0],[0,1],[0,0]]",
        b"1e400",
    ];

    fn seeds() -> Vec<Vec<u8>> {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../configs/fields/irregular-with-well.geojson");
        let shipped = std::fs::read(p).unwrap();
        vec![
            shipped,
            br#"{"type":"Feature","properties":{"frame":"local_m"},"geometry":{"type":"Polygon","coordinates":[[[0,0],[30,0],[30,40],[0,40],[0,0]],[[10,10],[10,12],[12,12],[12,10],[10,10]]]}}"#.to_vec(),
            br#"{"type":"Polygon","coordinates":[[[118.85,32.02],[118.851,32.02],[118.851,32.021],[118.85,32.02]]]}"#.to_vec(),
            br#"{"type":"FeatureCollection","features":[]}"#.to_vec(),
        ]
    }

    #[test]
    #[ignore = "fuzz campaign: docs/fuzz.sh"]
    fn fuzz_campaign_geojson() {
        let wanted = fuzz::inputs_wanted();
        let frame = LocalFrame::new(32.0201, 118.8503, 0.0);
        let mut m = Mutator::new(0x6E0_15011, seeds(), TOKENS, 8192);
        let r = fuzz::run("GeoJSON field", wanted, &mut m, |b| {
            let text = String::from_utf8_lossy(b);
            match read_geojson(&text, "f.geojson", &frame) {
                // What is read must pass the polygon checks again (it is what the config keeps).
                Ok(rings) => {
                    outline(&rings).expect("a field read is a valid field");
                    true
                }
                Err(e) => {
                    assert!(e.to_string().starts_with("f.geojson"), "{e}");
                    false
                }
            }
        });
        fuzz::check(&r, wanted);
    }
}
