//! A planned field job as files others open: GeoJSON (RFC 7946: WGS84 longitude, latitude;
//! QGIS or any web map) and an SVG picture, both as text (the caller writes them).
//!
//! Features, each with a `kind` property: one `worked_area` per part of the area the passes
//! cover, inside the headland (with `area_m2`), `headland` (the whole field, its obstacles as
//! holes, with `area_m2`), one `pass` per pass stretch (`index`, `offset_m`, `length_m`), one
//! `turn` per turn (`after_pass`, `shape`, `radius_m`, `length_m`) and one `bypass` per way
//! around an obstacle (`pass`, `length_m`), in driving order; a report adds the coverage gaps
//! (`gap`, with `area_m2`). Areas are computed in the local metric frame; exterior rings are
//! counter-clockwise, holes clockwise (RFC 7946 §3.1.6).

use super::ab::FieldPlan;
use super::{SegmentKind, TurnShape};
use crate::geodesy::LocalFrame;
use crate::reference::Path;
use nalgebra::Vector3;
use serde_json::{json, Value};

/// Arcs are drawn as polylines turning this much per point (rad): 5°.
const ARC_STEP_RAD: f64 = 0.087;

/// Signed area of a closed ring (shoelace; positive counter-clockwise).
pub fn ring_area(r: &[[f64; 2]]) -> f64 {
    0.5 * r
        .windows(2)
        .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
        .sum::<f64>()
}

/// The plan as a GeoJSON FeatureCollection, local coordinates placed at `frame`'s origin.
pub fn geojson(plan: &FieldPlan, frame: &LocalFrame) -> Value {
    let ll = |p: [f64; 2]| lon_lat(frame, p);
    // RFC 7946: exterior rings counter-clockwise, holes clockwise.
    let ring = |r: &[[f64; 2]], hole: bool| {
        let mut r = r.to_vec();
        if (ring_area(&r) < 0.0) != hole {
            r.reverse();
        }
        Value::Array(r.iter().map(|&p| ll(p)).collect())
    };
    let polygon = |rings: &[Vec<[f64; 2]>]| {
        let coords: Vec<Value> = rings
            .iter()
            .enumerate()
            .map(|(i, r)| ring(r, i > 0))
            .collect();
        json!({"type": "Polygon", "coordinates": coords})
    };
    let area = |rings: &[Vec<[f64; 2]>]| {
        rings
            .iter()
            .enumerate()
            .map(|(i, r)| ring_area(r).abs() * if i == 0 { 1.0 } else { -1.0 })
            .sum::<f64>()
    };
    let mut features: Vec<Value> = plan
        .worked
        .iter()
        .map(|rings| {
            feature(
                polygon(rings),
                json!({"kind": "worked_area", "area_m2": area(rings)}),
            )
        })
        .collect();
    features.push(feature(
        polygon(&plan.outline),
        json!({"kind": "headland", "area_m2": area(&plan.outline)}),
    ));
    let route = &plan.route;
    let mut after_headland = false;
    for g in route.segments() {
        let props = match g.kind {
            SegmentKind::Pass => json!({
                "kind": "pass",
                "index": g.index,
                "offset_m": plan.offsets.get(g.index).copied().unwrap_or(f64::NAN),
                "length_m": g.s_end - g.s_start,
            }),
            SegmentKind::Bypass => json!({
                "kind": "bypass",
                "pass": g.index,
                "length_m": g.s_end - g.s_start,
            }),
            // A turn after a headland pass leaves that headland pass, numbered from the
            // boundary.
            SegmentKind::Turn(shape) => json!({
                "kind": "turn",
                (if after_headland { "after_headland_pass" } else { "after_pass" }): g.index,
                "shape": TurnShape::name(shape),
                "radius_m": plan.radius,
                "length_m": g.s_end - g.s_start,
            }),
            SegmentKind::Headland => json!({
                "kind": "headland_pass",
                "index": g.index,
                "length_m": g.s_end - g.s_start,
            }),
        };
        after_headland = g.kind == SegmentKind::Headland;
        let pts: Vec<Value> = segment_points(route, g)
            .into_iter()
            .map(|(x, y)| ll([x, y]))
            .collect();
        features.push(feature(
            json!({"type": "LineString", "coordinates": pts}),
            props,
        ));
    }
    json!({"type": "FeatureCollection", "features": features})
}

/// The points that draw `g`: each line's ends, each arc every [`ARC_STEP_RAD`] (so a drawing
/// has a few points per piece, whatever the field's size).
pub fn segment_points(route: &super::Route, g: &super::Segment) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    // A pivot adds no point: it turns on the spot where the last piece ended.
    for (_, p) in route.pieces_of(g).filter(|(_, p)| !p.is_pivot()) {
        let n = if p.is_line() {
            1
        } else {
            ((p.len * p.max_curvature() / ARC_STEP_RAD).ceil() as usize).clamp(1, 64)
        };
        let first = usize::from(!out.is_empty());
        for k in first..=n {
            let q = p.at(p.len * k as f64 / n as f64);
            out.push((q.x, q.y));
        }
    }
    out
}

/// Appends `gaps` (closed rings, local m) to a FeatureCollection as `gap` polygons with their
/// areas, counter-clockwise.
pub fn add_gaps(doc: &mut Value, gaps: &[Vec<[f64; 2]>], frame: &LocalFrame) {
    let polygons: Vec<Vec<Vec<[f64; 2]>>> = gaps.iter().map(|g| vec![g.clone()]).collect();
    add_gap_polygons(doc, &polygons, frame);
}

/// As [`add_gaps`], for gaps with holes: each an exterior ring and its holes (the area is the
/// exterior's less the holes').
pub fn add_gap_polygons(doc: &mut Value, gaps: &[Vec<Vec<[f64; 2]>>], frame: &LocalFrame) {
    let Some(features) = doc.get_mut("features").and_then(Value::as_array_mut) else {
        return;
    };
    for g in gaps.iter().filter(|g| !g.is_empty()) {
        // RFC 7946: the exterior counter-clockwise, holes clockwise.
        let rings: Vec<Value> = g
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let ccw = ring_area(r) >= 0.0;
                let pts: Vec<Value> = if ccw == (i == 0) {
                    r.iter().map(|&p| lon_lat(frame, p)).collect()
                } else {
                    r.iter().rev().map(|&p| lon_lat(frame, p)).collect()
                };
                Value::Array(pts)
            })
            .collect();
        let area = ring_area(&g[0]).abs() - g[1..].iter().map(|r| ring_area(r).abs()).sum::<f64>();
        features.push(feature(
            json!({"type": "Polygon", "coordinates": rings}),
            json!({"kind": "gap", "area_m2": area}),
        ));
    }
}

/// `[longitude, latitude]` of a local point.
fn lon_lat(frame: &LocalFrame, p: [f64; 2]) -> Value {
    let (lat, lon, _) = frame.from_enu(&Vector3::new(p[0], p[1], 0.0));
    json!([lon, lat])
}

fn feature(geometry: Value, properties: Value) -> Value {
    json!({"type": "Feature", "geometry": geometry, "properties": properties})
}

/// The plan as an SVG picture in local metres (north up): headland, worked area, passes
/// (blue) and turns (orange), the start marked.
pub fn svg(plan: &FieldPlan) -> String {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for &p in &plan.outline[0] {
        (x0, y0, x1, y1) = (x0.min(p[0]), y0.min(p[1]), x1.max(p[0]), y1.max(p[1]));
    }
    let pad = 1.0;
    let (w, h) = (x1 - x0 + 2.0 * pad, y1 - y0 + 2.0 * pad);
    // y flipped: SVG's y grows downwards.
    let pt = |x: f64, y: f64| format!("{:.3},{:.3}", x - x0 + pad, y1 - y + pad);
    let poly = |r: &[[f64; 2]], style: &str| {
        let pts: Vec<String> = r.iter().map(|p| pt(p[0], p[1])).collect();
        format!("<polygon points=\"{}\" {style}/>\n", pts.join(" "))
    };
    let scale = (1000.0 / w.max(h)).max(1.0);
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"0 0 {w:.3} {h:.3}\">\n",
        w * scale,
        h * scale
    );
    out += &poly(
        &plan.outline[0],
        "fill=\"#f3ead6\" stroke=\"#8a6d3b\" stroke-width=\"0.05\"",
    );
    for rings in &plan.worked {
        out += &poly(&rings[0], "fill=\"#dcefd2\" stroke=\"none\"");
        for hole in &rings[1..] {
            out += &poly(hole, "fill=\"#f3ead6\" stroke=\"none\"");
        }
    }
    for hole in &plan.outline[1..] {
        out += &poly(
            hole,
            "fill=\"#7a7a7a\" stroke=\"#333333\" stroke-width=\"0.05\"",
        );
    }
    let route = &plan.route;
    for g in route.segments() {
        let colour = match g.kind {
            SegmentKind::Pass => "#1f5fbf",
            SegmentKind::Headland => "#2e8b57",
            SegmentKind::Turn(_) => "#e07b00",
            SegmentKind::Bypass => "#8e44ad",
        };
        let pts: Vec<String> = segment_points(route, g)
            .into_iter()
            .map(|(x, y)| pt(x, y))
            .collect();
        out += &format!(
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"0.08\"/>\n",
            pts.join(" ")
        );
    }
    let s = route.at(0.0);
    out += &format!(
        "<circle cx=\"{:.3}\" cy=\"{:.3}\" r=\"0.3\" fill=\"#c0392b\"/>\n</svg>\n",
        s.x - x0 + pad,
        y1 - s.y + pad
    );
    out
}
