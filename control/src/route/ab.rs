//! Passes parallel to an A-B line, as AgOpenGPS lays them: pass `i` (0 = the A-B line itself,
//! shifted by the offset) lies at `o_i = i·(w − overlap) + offset` to the chosen side of the
//! line, `w` the implement's width; each runs the length of A-B, the headland beyond A and B
//! holds the turns. Driven in `field.order` ([`pass_order`]), alternately A→B and B→A.
//!
//! ```text
//!   side          pass 2  ───────────►  ┐
//!    ▲                                   │ turn (in the headland beyond B)
//!    │            pass 1  ◄───────────  ┘
//!    │       ┌ ─ ─ ─ ─ ─ ─ ─ ─ ─ ─ ─ ─ ─
//!    │       └ pass 0  A ───────────► B
//! ```

use super::piece::Turtle;
use super::turn::{min_radius, TurnShape};
use super::{Route, SegmentKind};
use crate::config::{FieldConfig, PassOrder, RobotConfig, Side, TurnKind};
use crate::error::Error;

/// Lateral offset of pass `i` from the A-B line (m): `i·(width − overlap) + offset`.
pub fn pass_offset(i: usize, width: f64, overlap: f64, offset: f64) -> f64 {
    i as f64 * (width - overlap) + offset
}

/// A planned field job (A-B or boundary): the route and what it was planned with.
#[derive(Debug, Clone)]
pub struct FieldPlan {
    pub route: Route,
    /// Distance between adjacent passes (m).
    pub spacing: f64,
    /// The turn radius (m).
    pub radius: f64,
    /// The curvature rate of `cc` turns (1/m², [`super::turn::curvature_rate`]).
    pub curvature_rate: f64,
    /// Each pass's start and end, in driving order.
    pub passes: Vec<([f64; 2], [f64; 2])>,
    /// Lateral offset of each pass by number from pass 0's line (m; NaN: no such pass).
    pub offsets: Vec<f64>,
    /// The heading of pass 0 (rad, east = 0, counter-clockwise).
    pub heading: f64,
    /// The field's frame: the point of pass 0's line (before its offset) where the field
    /// begins along the passes, the unit vector across them in which the offsets grow, and
    /// the field's length along them (m).
    pub origin: [f64; 2],
    pub lateral: [f64; 2],
    pub along: f64,
    /// The field's rings (local m, closed): boundary, then obstacles.
    pub outline: Vec<Vec<[f64; 2]>>,
    /// The area the passes work, inside the headland: per part, its rings (local m, closed).
    pub worked: Vec<Vec<Vec<[f64; 2]>>>,
}

/// The turn radius for `field`: `turn_radius_m`, or the one the wheels allow at the turn
/// speed with the correction margin `margin` left.
pub fn turn_radius(field: &FieldConfig, robot: &RobotConfig, margin: f64) -> Result<f64, Error> {
    match field.turn_radius_m {
        Some(r) => Ok(r),
        None => min_radius(
            robot.track_width_m,
            robot.max_wheel_speed_mps,
            margin,
            field.turn_speed_mps,
        )
        .ok_or_else(|| {
            Error::invalid(format!(
                "field.turn_speed_mps = {} leaves the wheels ({} m/s, less the reference's \
                 correction margin {margin}) nothing to turn with: lower it",
                field.turn_speed_mps,
                robot.max_wheel_speed_mps.unwrap_or(f64::INFINITY)
            ))
        }),
    }
}

/// Plans `field` for `robot`, the reference's correction margin `margin` applied to the
/// wheel limit at the turn speed: an A-B field here, a boundary one in
/// [`super::polygon::plan`]. Errors name the `field.` key to change.
pub fn plan(field: &FieldConfig, robot: &RobotConfig, margin: f64) -> Result<FieldPlan, Error> {
    if let Some(rings) = &field.boundary_m {
        return super::polygon::plan(rings, field, robot, margin);
    }
    let (Some([ax, ay]), Some([bx, by]), Some(n_passes)) = (field.a_m, field.b_m, field.passes)
    else {
        return Err(Error::invalid(
            "[field] needs field.a_m, field.b_m and field.passes, or a field.boundary",
        ));
    };
    let len = (bx - ax).hypot(by - ay);
    if !(len > 0.0 && len.is_finite()) {
        return Err(Error::invalid(
            "field.a_m and field.b_m are the same point: the A-B line needs two distinct points",
        ));
    }
    let (ux, uy) = ((bx - ax) / len, (by - ay) / len);
    let sg = match field.side {
        Side::Left => 1.0,
        Side::Right => -1.0,
    };
    let (nx, ny) = (-uy * sg, ux * sg);
    let spacing = field.implement_width_m - field.overlap_m;
    let radius = turn_radius(field, robot, margin)?;
    let (decel, rate) = braking(field, robot, margin);
    // At a turn's apex the robot is across the pass direction: its track, or the implement
    // across it, reaches this far beyond its centre.
    let half_width = 0.5 * robot.track_width_m.max(field.implement_width_m);
    let order = pass_order(n_passes as usize, field.order, field.skip);
    let o = |i: usize| pass_offset(i, field.implement_width_m, field.overlap_m, field.offset_m);
    let mut stretches = Vec::new();
    let mut passes = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        let (a, b) = (
            [ax + o(i) * nx, ay + o(i) * ny],
            [bx + o(i) * nx, by + o(i) * ny],
        );
        // Driving directions alternate, so every turn reverses the heading.
        let forward = k % 2 == 0;
        let (from, to) = if forward { (a, b) } else { (b, a) };
        let h = (to[1] - from[1]).atan2(to[0] - from[0]);
        let mut t = Turtle::new(from[0], from[1], h);
        t.line(len);
        stretches.push((SegmentKind::Pass, i, t.pieces));
        passes.push((from, to));
        let Some(&j) = order.get(k + 1) else { break };
        let d = (o(j) - o(i)).abs();
        let shape = turn_shape(field.turn, d, radius, rate, i)?;
        let reach = shape.reach(d, radius, rate) + half_width;
        if reach > field.headland_m {
            return Err(Error::invalid(format!(
                "field.headland_m = {} m is too narrow for the turn after pass {i}: the {} turn \
                 of radius {radius:.3} m to pass {j}, {d:.3} m away, reaches {reach:.3} m beyond \
                 the pass end (with half the robot's or the implement's width, whichever is \
                 wider); set field.headland_m >= {reach:.3}, or a smaller turn radius \
                 (field.turn_speed_mps, field.turn_radius_m)",
                field.headland_m,
                shape.name()
            )));
        }
        // Towards the next pass: to the left when driving A→B with it on the left side of A-B
        // (or B→A with it on the right).
        let towards_side = o(j) > o(i);
        let left = forward == towards_side;
        let left = if field.side == Side::Left {
            left
        } else {
            !left
        };
        let mut t = Turtle::new(to[0], to[1], h);
        shape.append(&mut t, d, radius, rate, left);
        stretches.push((SegmentKind::Turn(shape), i, t.pieces));
    }
    // The worked strip and, a headland beyond A and B, the field: counter-clockwise rings.
    let (first, last) = (
        o(0) - 0.5 * field.implement_width_m,
        o(n_passes as usize - 1) + 0.5 * field.implement_width_m,
    );
    let ring = |beyond: f64| {
        let p = |along: f64, lat: f64| [ax + along * ux + lat * nx, ay + along * uy + lat * ny];
        let mut r = vec![
            p(-beyond, first),
            p(len + beyond, first),
            p(len + beyond, last),
            p(-beyond, last),
            p(-beyond, first),
        ];
        if super::export::ring_area(&r) < 0.0 {
            r.reverse();
        }
        r
    };
    Ok(FieldPlan {
        route: route(stretches, field, robot, decel)?,
        spacing,
        radius,
        curvature_rate: rate,
        passes,
        offsets: (0..n_passes as usize).map(o).collect(),
        heading: uy.atan2(ux),
        origin: [ax, ay],
        lateral: [nx, ny],
        along: len,
        outline: vec![ring(field.headland_m)],
        worked: vec![vec![ring(0.0)]],
    })
}

/// The deceleration the route brakes with for its turns (what the wheels give, less the
/// correction margin; m/s²), and the curvature rate of its `cc` turns (1/m²).
pub(super) fn braking(field: &FieldConfig, robot: &RobotConfig, margin: f64) -> (f64, f64) {
    let decel = robot.max_wheel_accel_mps2.unwrap_or(f64::INFINITY) * (1.0 - margin);
    let rate = super::turn::curvature_rate(robot.track_width_m, field.turn_speed_mps, decel);
    (decel, rate)
}

/// The route of `stretches`, with the turn speed, the deceleration and the pivot rate it
/// drives them at.
pub(super) fn route(
    stretches: Vec<super::Stretch>,
    field: &FieldConfig,
    robot: &RobotConfig,
    decel: f64,
) -> Result<Route, Error> {
    let (rate, accel) = super::turn::pivot_rate(robot.track_width_m, field.turn_speed_mps, decel);
    Ok(Route::new(stretches)?
        .with_turn_speed(field.turn_speed_mps, decel)
        .with_pivot_rate(rate, accel))
}

/// The passes in driving order: `boustrophedon` 0, 1, 2, …; `skip` with `k` left out between
/// two driven in a row, the field crossed `k + 1` times: out over 0, k+1, 2(k+1), …, back over
/// the passes ≡ 1 (mod k+1) from the far end, out over those ≡ 2, and so on (turns of `k + 1`
/// spacings, for spacings under twice the turn radius, and shorter ones where the field is
/// crossed again); `snake` is skip 1: 0, 2, 4, …, 5, 3, 1.
pub fn pass_order(n: usize, order: PassOrder, skip: u32) -> Vec<usize> {
    let k = match order {
        PassOrder::Boustrophedon => return (0..n).collect(),
        PassOrder::Snake => 1,
        PassOrder::Skip => (skip as usize).min(n.saturating_sub(1)).max(1),
    };
    let mut out = Vec::with_capacity(n);
    for b in 0..=k {
        let mut block: Vec<usize> = (b..n).step_by(k + 1).collect();
        if b % 2 == 1 {
            block.reverse();
        }
        out.extend(block);
    }
    out
}

/// The turn's shape for `field.turn` at spacing `d`; `after` names the pass in the error.
pub(super) fn turn_shape(
    kind: TurnKind,
    d: f64,
    radius: f64,
    rate: f64,
    after: usize,
) -> Result<TurnShape, Error> {
    Ok(match kind {
        TurnKind::Cc => {
            let x = TurnShape::Cc.reach(d, radius, rate);
            if d < 2.0 * x {
                return Err(Error::invalid(format!(
                    "field.turn = \"cc\" needs a pass spacing of at least twice its quarter \
                     turn's reach (2 × {x:.3} m, at radius {radius:.3} m and curvature rate \
                     {rate:.3} 1/m²), got {d:.3} m after pass {after}: use \"omega\", \
                     \"pivot\" or \"auto\", or a lower field.turn_speed_mps"
                )));
            }
            TurnShape::Cc
        }
        TurnKind::Auto => TurnShape::for_spacing(d, radius),
        TurnKind::U if d < 2.0 * radius => {
            return Err(Error::invalid(format!(
                "field.turn = \"u\" needs a pass spacing of at least twice the turn radius \
                 (2 × {radius:.3} m), got {d:.3} m after pass {after}: use \"omega\" or \"auto\""
            )))
        }
        TurnKind::U => TurnShape::U,
        TurnKind::Omega if d >= 2.0 * radius => {
            return Err(Error::invalid(format!(
                "field.turn = \"omega\" needs a pass spacing under twice the turn radius \
                 (2 × {radius:.3} m), got {d:.3} m after pass {after}: use \"u\" or \"auto\""
            )))
        }
        TurnKind::Omega => TurnShape::Omega,
        TurnKind::Pivot => TurnShape::Pivot,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{cross_track, Path};
    use proptest::prelude::*;
    use std::f64::consts::PI;

    use super::super::test_robot as robot;

    fn field(passes: u32, width: f64, headland: f64) -> FieldConfig {
        FieldConfig {
            a_m: Some([0.0, 0.0]),
            b_m: Some([0.0, 60.0]),
            passes: Some(passes),
            boundary: None,
            boundary_m: None,
            direction_deg: None,
            direction: Default::default(),
            implement_width_m: width,
            overlap_m: 0.0,
            offset_m: 0.0,
            side: Side::Right,
            headland_m: headland,
            turn_speed_mps: 0.5,
            turn_radius_m: None,
            turn: TurnKind::Auto,
            order: PassOrder::Boustrophedon,
            skip: 1,
            headland_passes: 0,
        }
    }

    /// AgOpenGPS lays pass n at n·(width − overlap) + offset: 3 m implement, 0.2 m overlap,
    /// 0.1 m offset gives 0.1, 2.9, 5.7, 8.5 m.
    #[test]
    fn pass_offsets_are_agopengps_s() {
        let o: Vec<f64> = (0..4).map(|i| pass_offset(i, 3.0, 0.2, 0.1)).collect();
        for (a, b) in o.iter().zip([0.1, 2.9, 5.7, 8.5]) {
            assert!((a - b).abs() < 1e-12, "{o:?}");
        }
    }

    /// A rectangle's boustrophedon route: n passes of L, n − 1 U turns of πr + d − 2r.
    #[test]
    fn a_boustrophedon_route_has_the_closed_form_length() {
        let mut f = field(12, 1.5, 4.0);
        f.turn_radius_m = Some(0.7);
        let p = plan(&f, &robot(), 0.1).unwrap();
        assert!(p
            .route
            .segments()
            .iter()
            .all(|g| matches!(g.kind, SegmentKind::Pass | SegmentKind::Turn(TurnShape::U))));
        let want = 12.0 * 60.0 + 11.0 * (PI * 0.7 + 1.5 - 1.4);
        assert!(
            (p.route.length() - want).abs() < 1e-9,
            "{}",
            p.route.length()
        );
        assert_eq!(p.route.segments().len(), 23);
        // Passes to the right of A→B (east of a northbound line), alternately north and south.
        assert_eq!(p.passes[1], ([1.5, 60.0], [1.5, 0.0]));
        assert_eq!(p.passes[11].1[0], 16.5);
    }

    /// Skip 2 on 12 passes (0, 3, 6, 9, 10, 7, 4, 1, 2, 5, 8, 11): nine U turns over three
    /// spacings and two over one (where the field is crossed again), at r = 0.3 m.
    #[test]
    fn a_skip_route_has_the_closed_form_length() {
        let mut f = field(12, 1.5, 6.0);
        f.turn_radius_m = Some(0.3);
        f.order = PassOrder::Skip;
        f.skip = 2;
        let p = plan(&f, &robot(), 0.1).unwrap();
        let u = |d: f64| PI * 0.3 + d - 0.6;
        let want = 12.0 * 60.0 + 9.0 * u(4.5) + 2.0 * u(1.5);
        assert!(
            (p.route.length() - want).abs() < 1e-9,
            "{}",
            p.route.length()
        );
    }

    /// Snake order: evens out, odds back; 2d turns are U turns at r = 1 m (3 m ≥ 2 m), the one
    /// d turn between the two ends is an omega (1.5 m < 2 m), of length r(π + 4α) with
    /// cos α = (d/2 + r)/(2r).
    #[test]
    fn a_snake_route_visits_every_pass_once_with_the_closed_form_length() {
        assert_eq!(pass_order(5, PassOrder::Snake, 1), [0, 2, 4, 3, 1]);
        assert_eq!(pass_order(4, PassOrder::Snake, 1), [0, 2, 3, 1]);
        // Skip 2 on 10 passes: out over 0, 3, 6, 9, back over 7, 4, 1, out over 2, 5, 8.
        assert_eq!(
            pass_order(10, PassOrder::Skip, 2),
            [0, 3, 6, 9, 7, 4, 1, 2, 5, 8]
        );
        for n in 1..40 {
            assert_eq!(
                pass_order(n, PassOrder::Skip, 1),
                pass_order(n, PassOrder::Snake, 1),
                "skip 1 is snake"
            );
            for k in 1..8 {
                let mut o = pass_order(n, PassOrder::Skip, k);
                // Within a crossing, passes k + 1 apart.
                let jumps = o
                    .windows(2)
                    .filter(|w| w[0].abs_diff(w[1]) == k as usize + 1);
                assert!(
                    jumps.count() + k as usize >= n.saturating_sub(1),
                    "{n} {k} {o:?}"
                );
                o.sort();
                assert_eq!(o, (0..n).collect::<Vec<_>>(), "every pass once: {n} {k}");
            }
        }
        let mut f = field(12, 1.5, 4.0);
        f.turn_radius_m = Some(1.0);
        f.order = PassOrder::Snake;
        let p = plan(&f, &robot(), 0.1).unwrap();
        let alpha = (0.875f64).acos();
        let want = 12.0 * 60.0 + 10.0 * (PI + 3.0 - 2.0) + (PI + 4.0 * alpha);
        assert!(
            (p.route.length() - want).abs() < 1e-9,
            "{}",
            p.route.length()
        );
        let omegas: Vec<usize> = p
            .route
            .segments()
            .iter()
            .filter(|g| g.kind == SegmentKind::Turn(TurnShape::Omega))
            .map(|g| g.index)
            .collect();
        assert_eq!(omegas, [10], "the omega leaves pass 10 for pass 11");
        // With half the 1.5 m implement its U turns reach r + 0.75 = 1.75 m, the omega
        // r(1 + 2 sin α) + 0.75 = 2.72 m: a 2.2 m headland takes the U turns and refuses the
        // omega, by name.
        f.headland_m = 2.2;
        let e = plan(&f, &robot(), 0.1).unwrap_err().to_string();
        assert!(
            e.contains("too narrow for the turn after pass 10: the omega turn"),
            "{e}"
        );
    }

    #[test]
    fn a_headland_too_narrow_for_the_turn_is_refused_with_the_width_it_needs() {
        // 1.5 m spacing at r = 0.3·0.5/(1.8 − 0.5) = 0.115 → b/2 = 0.3 m: a U turn reaching
        // 0.3 m, 1.05 m with half the 1.5 m implement across it at the apex.
        let e = plan(&field(3, 1.5, 0.5), &robot(), 0.1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("field.headland_m = 0.5 m is too narrow for the turn after pass 0")
                && e.contains("reaches 1.050 m")
                && e.contains("set field.headland_m >= 1.050"),
            "{e}"
        );
        let mut f = field(3, 3.0, 4.0);
        f.turn_radius_m = Some(1.0);
        f.turn = TurnKind::Omega;
        let e = plan(&f, &robot(), 0.1).unwrap_err().to_string();
        assert!(
            e.contains("field.turn = \"omega\" needs a pass spacing under twice"),
            "{e}"
        );
        let mut f = field(3, 1.0, 4.0);
        f.turn_radius_m = Some(1.0);
        f.turn = TurnKind::U;
        let e = plan(&f, &robot(), 0.1).unwrap_err().to_string();
        assert!(
            e.contains("field.turn = \"u\" needs a pass spacing of at least"),
            "{e}"
        );
        let mut f = field(3, 1.0, 4.0);
        f.turn_speed_mps = 1.9;
        let e = plan(&f, &robot(), 0.1).unwrap_err().to_string();
        assert!(e.contains("field.turn_speed_mps = 1.9"), "{e}");
    }

    proptest! {
        /// On any A-B line, for any spacing and radius: each pass is straight, parallel to
        /// A-B and at its AgOpenGPS offset to 1 mm (measured by projecting its points on the
        /// first pass); every piece within the turn radius's curvature; every turn inside
        /// the headland (no point farther than the headland beyond the A or B end, less half
        /// the track).
        #[test]
        fn passes_are_parallel_at_their_spacing_and_turns_stay_in_the_headland(
            ax in -100.0f64..100.0, ay in -100.0f64..100.0, ang in -3.1f64..3.1,
            len in 5.0f64..200.0, passes in 2u32..12, width in 0.3f64..12.0,
            overlap_frac in 0.0f64..0.3, offset in -2.0f64..2.0, r in 0.3f64..6.0,
            left: bool, skip in 0u32..4,
        ) {
            let f = FieldConfig {
                a_m: Some([ax, ay]),
                b_m: Some([ax + len * ang.cos(), ay + len * ang.sin()]),
                passes: Some(passes),
                boundary: None,
                boundary_m: None,
                direction_deg: None,
                direction: Default::default(),
                implement_width_m: width,
                overlap_m: overlap_frac * width,
                offset_m: offset,
                side: if left { Side::Left } else { Side::Right },
                headland_m: 100.0,
                turn_speed_mps: 0.5,
                turn_radius_m: Some(r),
                turn: TurnKind::Auto,
                order: if skip == 0 { PassOrder::Boustrophedon } else { PassOrder::Skip },
                skip: skip.max(1),
                headland_passes: 0,
            };
            let p = plan(&f, &robot(), 0.1).unwrap();
            let b = f.b_m.unwrap();
            let ab = crate::reference::Line::new(ax, ay, b[0], b[1]).unwrap();
            let side = if left { 1.0 } else { -1.0 };
            for g in p.route.segments() {
                let n = 20;
                for k in 0..n {
                    let s = g.s_start + (g.s_end - g.s_start) * (k as f64 + 0.5) / n as f64;
                    let q = p.route.at(s);
                    let along = ab.project(q.x, q.y, None);
                    match g.kind {
                        SegmentKind::Pass => {
                            let want = pass_offset(g.index, width, f.overlap_m, offset);
                            let lat = side * cross_track(&ab, q.x, q.y, along);
                            prop_assert!((lat - want).abs() < 1e-3, "pass {} at {lat}", g.index);
                            prop_assert!(q.curvature == 0.0);
                        }
                        SegmentKind::Turn(shape) => {
                            let beyond = (-along).max(along - len);
                            // Skip turns span up to skip + 1 spacings.
                            let reach = (1..=skip.max(1) + 1)
                                .map(|m| shape.reach(m as f64 * p.spacing, r, p.curvature_rate))
                                .fold(0.0, f64::max);
                            prop_assert!(beyond <= reach + 1e-9, "turn {} {beyond}", g.index);
                            prop_assert!(q.curvature.abs() <= 1.0 / r + 1e-12);
                        }
                        SegmentKind::Bypass | SegmentKind::Headland => {
                            prop_assert!(false, "an A-B field has no obstacle and no headland passes")
                        }
                    }
                }
            }
            // The headland check: the widest turn's reach (its spacing from the passes either
            // side of it) plus half the wider of robot and implement is exactly what it takes.
            let segs = p.route.segments();
            let need = segs
                .windows(3)
                .filter_map(|w| match w[1].kind {
                    SegmentKind::Turn(shape) => {
                        let o = |i| pass_offset(i, width, f.overlap_m, offset);
                        Some(shape.reach((o(w[2].index) - o(w[0].index)).abs(), r, p.curvature_rate))
                    }
                    SegmentKind::Pass | SegmentKind::Bypass | SegmentKind::Headland => None,
                })
                .fold(0.0, f64::max)
                + 0.5 * width.max(0.6);
            let with = |h: f64| plan(&FieldConfig { headland_m: h, ..f.clone() }, &robot(), 0.1);
            prop_assert!(with(need + 1e-9).is_ok());
            prop_assert!(with(need - 1e-6).is_err());
            // Continuous: points 0.25 m apart along the route are at most 0.25 m apart.
            let mut prev = p.route.at(0.0);
            let mut s = 0.0;
            while s < p.route.length() {
                s += 0.25;
                let q = p.route.at(s);
                prop_assert!((q.x - prev.x).hypot(q.y - prev.y) <= 0.25 + 1e-9);
                prev = q;
            }
        }

        /// A hinted projection of the route's own points returns their arc length, all along.
        #[test]
        fn projecting_along_the_route_follows_it(
            width in 0.3f64..6.0, r in 0.3f64..3.0, lat in -0.1f64..0.1,
        ) {
            let mut f = field(4, width, 100.0);
            f.turn_radius_m = Some(r);
            let p = plan(&f, &robot(), 0.1).unwrap();
            let mut hint = Some(0.0);
            let mut s = 0.0;
            while s < p.route.length() {
                let q = p.route.at(s);
                let (x, y) = (q.x - lat * q.heading.sin(), q.y + lat * q.heading.cos());
                let got = p.route.project(x, y, hint);
                // Exact: an offset along the normal projects back to its point (|lat| < r).
                prop_assert!((got - s).abs() < 1e-6, "at {s}: {got}");
                hint = Some(got);
                s += 0.05;
            }
        }
    }
}
