//! Foxglove views of Furrow's messages: well-known schemas that Foxglove's 3D and Map panels
//! display without configuration.

use foxglove::schemas::{
    line_primitive, location_fix, Color, LinePrimitive, LocationFix, Point3, Pose, PoseInFrame,
    Quaternion, SceneEntity, SceneUpdate, Timestamp, Vector3,
};
use furrow_control::msg::{GpsFixMsg, PoseMsg, ReferenceMsg};
use furrow_control::reference::Path;

/// The local east/north/up frame all poses are in.
pub const FRAME: &str = "map";

fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn planar_pose(x: f64, y: f64, theta: f64) -> Pose {
    let (s, c) = (0.5 * theta).sin_cos();
    Pose {
        position: Some(Vector3 { x, y, z: 0.0 }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }),
    }
}

/// `foxglove.PoseInFrame` of a pose message.
pub fn pose_in_frame(p: &PoseMsg) -> PoseInFrame {
    PoseInFrame {
        timestamp: Some(stamp(p.valid_ns)),
        frame_id: FRAME.into(),
        pose: Some(planar_pose(p.x, p.y, p.theta)),
    }
}

/// `foxglove.PoseInFrame` of the reference robot.
pub fn reference_in_frame(r: &ReferenceMsg) -> PoseInFrame {
    PoseInFrame {
        timestamp: Some(stamp(r.valid_ns)),
        frame_id: FRAME.into(),
        pose: Some(planar_pose(r.x, r.y, r.theta)),
    }
}

/// A fix's position covariance, row-major over east, north, up: diagonal, σ² east and north
/// and (2σ)² up (receivers' vertical error is about twice the horizontal).
pub fn fix_covariance(g: &GpsFixMsg) -> [f64; 9] {
    let h = g.sigma_m * g.sigma_m;
    [h, 0.0, 0.0, 0.0, h, 0.0, 0.0, 0.0, 4.0 * h]
}

/// `foxglove.LocationFix` of a GPS fix, with its covariance ([`fix_covariance`]).
pub fn location_fix(g: &GpsFixMsg) -> LocationFix {
    LocationFix {
        timestamp: Some(stamp(g.valid_ns)),
        frame_id: "gps".into(),
        latitude: g.latitude_deg,
        longitude: g.longitude_deg,
        altitude: g.altitude_m,
        position_covariance: fix_covariance(g).to_vec(),
        position_covariance_type: location_fix::PositionCovarianceType::DiagonalKnown as i32,
        heading: None,
        velocity: None,
        color: None,
        metadata: vec![],
    }
}

/// `foxglove.SceneUpdate` of a planned field job: the headland and the worked area as loops
/// (brown, green), each pass (blue) and turn (orange) as a line strip, one entity, `route`.
pub fn route_scene(plan: &furrow_control::route::ab::FieldPlan, ns: u64) -> SceneUpdate {
    use furrow_control::route::{export, SegmentKind};
    let color = |r: f64, g: f64, b: f64| Color { r, g, b, a: 1.0 };
    let line = |kind: line_primitive::Type, pts: Vec<(f64, f64)>, c: Color, thickness: f64| {
        LinePrimitive {
            r#type: kind as i32,
            pose: Some(planar_pose(0.0, 0.0, 0.0)),
            thickness,
            scale_invariant: false,
            points: pts
                .into_iter()
                .map(|(x, y)| Point3 { x, y, z: 0.0 })
                .collect(),
            color: Some(c),
            colors: vec![],
            indices: vec![],
        }
    };
    // Closed rings drawn as loops: the closing point is the loop's.
    let ring = |r: &[[f64; 2]]| {
        r[..r.len().saturating_sub(1)]
            .iter()
            .map(|p| (p[0], p[1]))
            .collect()
    };
    let mut lines: Vec<LinePrimitive> = plan
        .outline
        .iter()
        .map(|r| {
            line(
                line_primitive::Type::LineLoop,
                ring(r),
                color(0.54, 0.43, 0.23),
                0.05,
            )
        })
        .collect();
    for r in plan.worked.iter().flatten() {
        lines.push(line(
            line_primitive::Type::LineLoop,
            ring(r),
            color(0.3, 0.7, 0.3),
            0.05,
        ));
    }
    for g in plan.route.segments() {
        let c = match g.kind {
            SegmentKind::Pass => color(0.12, 0.37, 0.75),
            SegmentKind::Headland => color(0.18, 0.55, 0.34),
            SegmentKind::Turn(_) => color(0.88, 0.48, 0.0),
            SegmentKind::Bypass => color(0.56, 0.27, 0.68),
        };
        let pts = export::segment_points(&plan.route, g);
        lines.push(line(line_primitive::Type::LineStrip, pts, c, 0.08));
    }
    SceneUpdate {
        deletions: vec![],
        entities: vec![SceneEntity {
            timestamp: Some(stamp(ns)),
            frame_id: FRAME.into(),
            id: "route".into(),
            lifetime: None,
            frame_locked: true,
            lines,
            ..Default::default()
        }],
    }
}

/// Where [`write_route_scene`] puts the scene.
pub const ROUTE_TOPIC: &str = "/foxglove/route";

/// Writes an MCAP file at `path` with the [`route_scene`] on [`ROUTE_TOPIC`], at `ns`.
pub fn write_route_scene(
    path: &std::path::Path,
    plan: &furrow_control::route::ab::FieldPlan,
    ns: u64,
) -> Result<(), crate::Error> {
    let mut w = crate::LogWriter::create(path, true)?;
    let mut ch = w.channel::<SceneUpdate>(ROUTE_TOPIC)?;
    w.write(&mut ch, ns, ns, &route_scene(plan, ns))?;
    w.finish()
}

/// `foxglove.SceneUpdate` drawing the path as a line strip (a loop for closed paths), sampled
/// every 5 cm or 2000 points at most; open paths are drawn over `[s0, s1]`.
pub fn path_scene(path: &dyn Path, s0: f64, s1: f64, ns: u64) -> SceneUpdate {
    let len = (s1 - s0).max(0.0);
    let n = ((len / 0.05).ceil() as usize).clamp(2, 2000);
    let points = (0..n)
        .map(|i| {
            let p = path.at(s0 + len * i as f64 / (n - 1) as f64);
            Point3 {
                x: p.x,
                y: p.y,
                z: 0.0,
            }
        })
        .collect();
    let kind = if path.is_closed() {
        line_primitive::Type::LineLoop
    } else {
        line_primitive::Type::LineStrip
    };
    SceneUpdate {
        deletions: vec![],
        entities: vec![SceneEntity {
            timestamp: Some(stamp(ns)),
            frame_id: FRAME.into(),
            id: "path".into(),
            lifetime: None,
            frame_locked: true,
            lines: vec![LinePrimitive {
                r#type: kind as i32,
                pose: Some(planar_pose(0.0, 0.0, 0.0)),
                thickness: 0.05,
                scale_invariant: false,
                points,
                color: Some(Color {
                    r: 0.2,
                    g: 0.8,
                    b: 0.2,
                    a: 1.0,
                }),
                colors: vec![],
                indices: vec![],
            }],
            ..Default::default()
        }],
    }
}
