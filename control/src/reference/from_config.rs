//! The `[reference]` section of a scenario turned into a path and a generator.
//!
//! Errors name the config field (`reference.radius_m: …`) so the message points at the line
//! of the TOML to fix. Polyline files must already be resolved into `reference.waypoints`
//! (the config loader does that, relative to the config file).

use std::sync::Arc;

use super::{polyline, sine, Circle, Line, Path, ReferenceGenerator, SpeedLimit, Timing};
use crate::config::{Config, Direction, ReferenceConfig, ReferenceKind, TimingKind};
use crate::error::Error;
use crate::kinematics::Limits;

/// The path a scenario drives: its `[reference]`, or for `kind = "route"` the route planned
/// for its `[field]` and `[robot]`.
pub fn build_scenario_path(c: &Config) -> Result<Arc<dyn Path>, Error> {
    match (&c.field, c.reference.kind) {
        (Some(f), ReferenceKind::Route) => {
            let plan = crate::route::ab::plan(f, &c.robot, c.reference.correction_margin)?;
            Ok(Arc::new(plan.route))
        }
        _ => build_path(&c.reference),
    }
}

/// The path a `[reference]` section describes.
pub fn build_path(r: &ReferenceConfig) -> Result<Arc<dyn Path>, Error> {
    let kind = r.kind.name();
    let need = |v: Option<f64>, field: &str, what: &str| {
        v.ok_or_else(|| Error::Missing {
            needed_by: format!("reference.kind = \"{kind}\""),
            field: format!("reference.{field}"),
            what: what.to_string(),
        })
    };
    let need2 = |v: Option<[f64; 2]>, field: &str, what: &str| {
        v.ok_or_else(|| Error::Missing {
            needed_by: format!("reference.kind = \"{kind}\""),
            field: format!("reference.{field}"),
            what: what.to_string(),
        })
    };
    // The constructors' messages name the quantity (radius, wavelength, ...).
    let within = |e: Error| e.within("reference");
    Ok(match r.kind {
        ReferenceKind::Circle => {
            let radius = need(r.radius_m, "radius_m", "m, > 0")?;
            let [cx, cy] = r.center_m.unwrap_or([0.0, 0.0]);
            let a0 = r.start_angle_deg.unwrap_or(0.0).to_radians();
            let ccw = r.direction.unwrap_or(Direction::Ccw) == Direction::Ccw;
            Arc::new(Circle::new(cx, cy, radius, a0, ccw).map_err(within)?)
        }
        ReferenceKind::Sine => {
            let a = need(r.amplitude_m, "amplitude_m", "m")?;
            let lambda = need(r.wavelength_m, "wavelength_m", "m, > 0")?;
            let len = need(r.length_m, "length_m", "extent along x, m, > 0")?;
            let [ox, oy] = r.origin_m.unwrap_or([0.0, 0.0]);
            let h = r.heading_deg.unwrap_or(0.0).to_radians();
            Arc::new(sine(a, lambda, len, ox, oy, h).map_err(within)?)
        }
        ReferenceKind::Line => {
            let [ax, ay] = need2(r.a_m, "a_m", "[x, y] of point A, m")?;
            let [bx, by] = need2(r.b_m, "b_m", "[x, y] of point B, m")?;
            Arc::new(Line::new(ax, ay, bx, by).map_err(within)?)
        }
        ReferenceKind::Polyline => {
            let pts = r.waypoints.as_ref().ok_or_else(|| {
                Error::invalid(if r.file.is_some() {
                    "reference.file has not been read yet: load the config with its file path \
                     so waypoint files are resolved"
                } else {
                    "reference.kind = \"polyline\" needs reference.waypoints ([[x, y], ...]) or \
                     reference.file (a CSV of x,y)"
                })
            })?;
            let pts: Vec<(f64, f64)> = pts.iter().map(|&[x, y]| (x, y)).collect();
            let closed = r.closed.unwrap_or(false);
            Arc::new(polyline(&pts, closed).map_err(|e| e.within("reference.waypoints"))?)
        }
        ReferenceKind::Route => {
            return Err(Error::invalid(
                "reference.kind = \"route\" is planned from the scenario's [field] section \
                 (reference::build_scenario_path)",
            ))
        }
    })
}

/// The reference generator a `[reference]` section describes, on `path` (built once by
/// [`build_path`]).
pub fn build_generator(
    r: &ReferenceConfig,
    path: Arc<dyn Path>,
) -> Result<ReferenceGenerator, Error> {
    let timing = match r.timing {
        TimingKind::Time => Timing::Time,
        TimingKind::Path => Timing::Path,
    };
    ReferenceGenerator::try_new(path, timing, r.speed_mps, r.start_s_m)
        .map_err(|e| e.within("reference"))
}

/// As [`build_generator`], with the speed capped for a robot of `limits` with the section's
/// `correction_margin` (the reference the reference node runs; see [`SpeedLimit`]).
pub fn build_limited_generator(
    r: &ReferenceConfig,
    path: Arc<dyn Path>,
    limits: Limits,
) -> Result<ReferenceGenerator, Error> {
    Ok(build_generator(r, path)?.with_speed_limit(SpeedLimit {
        limits,
        margin: r.correction_margin,
    }))
}
#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(kind: ReferenceKind) -> ReferenceConfig {
        ReferenceConfig {
            kind,
            timing: TimingKind::Time,
            speed_mps: 0.5,
            start_s_m: 0.0,
            correction_margin: 0.1,
            center_m: None,
            radius_m: None,
            start_angle_deg: None,
            direction: None,
            amplitude_m: None,
            wavelength_m: None,
            length_m: None,
            origin_m: None,
            heading_deg: None,
            a_m: None,
            b_m: None,
            file: None,
            waypoints: None,
            closed: None,
        }
    }

    /// Each kind builds the path its fields describe (lengths in closed form).
    #[test]
    fn builds_each_kind() {
        let mut c = cfg(ReferenceKind::Circle);
        c.radius_m = Some(2.0);
        c.direction = Some(Direction::Cw);
        let p = build_path(&c).unwrap();
        assert!((p.length() - 4.0 * std::f64::consts::PI).abs() < 1e-12);
        assert!((p.at(0.0).curvature + 0.5).abs() < 1e-15, "cw turns right");

        let mut l = cfg(ReferenceKind::Line);
        l.a_m = Some([0.0, 0.0]);
        l.b_m = Some([3.0, 4.0]);
        assert_eq!(build_path(&l).unwrap().length(), 5.0);

        let mut s = cfg(ReferenceKind::Sine);
        (s.amplitude_m, s.wavelength_m, s.length_m) = (Some(0.0), Some(4.0), Some(12.0));
        assert!((build_path(&s).unwrap().length() - 12.0).abs() < 1e-12);

        let mut w = cfg(ReferenceKind::Polyline);
        w.waypoints = Some(vec![[0.0, 0.0], [6.0, 8.0]]);
        assert!((build_path(&w).unwrap().length() - 10.0).abs() < 1e-12);
        let g = build_generator(&w, build_path(&w).unwrap()).unwrap();
        assert_eq!(g.speed(), 0.5);
    }

    #[test]
    fn errors_name_the_field() {
        let e = build_path(&cfg(ReferenceKind::Circle))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("reference.radius_m"), "{e}");
        let mut c = cfg(ReferenceKind::Circle);
        c.radius_m = Some(-1.0);
        let e = build_path(&c).err().unwrap().to_string();
        assert!(e.starts_with("reference: circle radius must be"), "{e}");
        let mut w = cfg(ReferenceKind::Polyline);
        w.waypoints = Some(vec![[0.0, 0.0], [0.0, 0.0]]);
        let e = build_path(&w).err().unwrap().to_string();
        assert!(e.contains("reference.waypoints: waypoint 2 repeats"), "{e}");
        let mut l = cfg(ReferenceKind::Line);
        (l.a_m, l.b_m) = (Some([0.0, 0.0]), Some([1.0, 0.0]));
        l.speed_mps = f64::NAN;
        let e = build_generator(&l, build_path(&l).unwrap())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("speed"), "{e}");
    }
}
