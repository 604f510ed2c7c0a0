//! `[field]`: the field job a `reference.kind = "route"` drives (`control/src/route`).

use serde::{Deserialize, Serialize};

use crate::error::{check, finite, positive, Error};

/// Which side of the A-B line the passes are laid on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    #[default]
    Left,
    Right,
}

/// The headland turn's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnKind {
    /// `u` where the spacing allows it (≥ twice the turn radius), else `omega`.
    #[default]
    Auto,
    U,
    Omega,
    /// Stop, turn on the spot, drive across to the next pass, turn on the spot again.
    Pivot,
    /// `u` with clothoids into and out of its arcs: curvature-continuous.
    Cc,
}

/// The order the passes are driven in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PassOrder {
    /// 0, 1, 2, …: each pass beside the last.
    #[default]
    Boustrophedon,
    /// 0, 2, 4, …, 5, 3, 1: every other pass out, the skipped ones on the way back.
    Snake,
    /// AgOpenGPS's skip mode: `field.skip` passes left out between two driven in a row, the
    /// field crossed `skip + 1` times, out and back in turn (skip 1 is `snake`).
    Skip,
}

/// The most passes a field may have (each is a few pieces of the route).
pub const MAX_PASSES: u32 = 10_000;
/// Bounds that keep a plan, its drawings and its report's coverage stations finite and small:
/// A and B within 1000 km of the origin (the local frame's flat-earth reach is far less), an
/// A-B line, headland or turn radius of at most 10 km, an implement of at most 100 m, a turn
/// radius of at least 1 cm.
pub const MAX_COORD_M: f64 = 1e6;
pub const MAX_LENGTH_M: f64 = 1e4;
pub const MAX_WIDTH_M: f64 = 100.0;
pub const MIN_TURN_RADIUS_M: f64 = 0.01;

/// How a boundary field's pass direction is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FieldDirection {
    /// Along the boundary's longest edge.
    #[default]
    LongestEdge,
    /// Along the edge direction that needs the fewest passes (so the fewest turns).
    FewestTurns,
}

/// `[field]`: passes parallel to an A-B line (`a_m`, `b_m`, `passes`), or across a boundary
/// polygon (`boundary`, a GeoJSON file, or `boundary_m`, its rings inline).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldConfig {
    /// Point A of the A-B line (m, local frame): where the first pass starts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_m: Option<[f64; 2]>,
    /// Point B: where the first pass ends; the headland lies beyond A and B.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_m: Option<[f64; 2]>,
    /// Number of passes of an A-B field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub passes: Option<u32>,
    /// The field's boundary as a GeoJSON file (a Polygon, its holes obstacles; relative to
    /// the config file). Read when the config is loaded into `boundary_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary: Option<String>,
    /// The boundary's rings in local metres (exterior, then holes), from `boundary` or inline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary_m: Option<Vec<Vec<[f64; 2]>>>,
    /// A boundary field's pass direction (degrees, east = 0, counter-clockwise), instead of
    /// `direction`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction_deg: Option<f64>,
    /// How a boundary field's pass direction is chosen when `direction_deg` is not given.
    #[serde(default)]
    pub direction: FieldDirection,
    /// The implement's working width (m).
    pub implement_width_m: f64,
    /// Overlap of adjacent passes (m, < the width).
    #[serde(default)]
    pub overlap_m: f64,
    /// Offset of every pass from the A-B line, towards `side` (m; the implement's offset).
    #[serde(default)]
    pub offset_m: f64,
    /// Side of the A-B line the passes go to, seen from A towards B.
    #[serde(default)]
    pub side: Side,
    /// Headland width beyond A and B, or inset from a boundary (m): every turn must stay
    /// inside it. Missing (NaN) with `headland_passes`: their `n·(w − overlap)`.
    #[serde(default = "headland_from_passes")]
    pub headland_m: f64,
    /// Speed the turn radius is planned for (m/s): the radius at which the outer wheel has
    /// the reference's correction margin left at this speed.
    #[serde(default = "default_turn_speed")]
    pub turn_speed_mps: f64,
    /// The turn radius (m), instead of the one from `turn_speed_mps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_radius_m: Option<f64>,
    /// Turn shape.
    #[serde(default)]
    pub turn: TurnKind,
    /// Pass order.
    #[serde(default)]
    pub order: PassOrder,
    /// Passes left out between two driven in a row, for `order = "skip"`.
    #[serde(default = "default_skip")]
    pub skip: u32,
    /// A boundary field's passes around its headland, driven after the field's passes: the
    /// first with the implement's edge on the boundary, each next one a spacing further in.
    #[serde(default)]
    pub headland_passes: u32,
}

/// `headland_m` not given: filled from `headland_passes` when the config is loaded
/// ([`FieldConfig::resolve_files`]), else refused by the validation.
fn headland_from_passes() -> f64 {
    f64::NAN
}

fn default_skip() -> u32 {
    1
}

fn default_turn_speed() -> f64 {
    0.5
}

impl FieldConfig {
    /// Whether the plan turns on the spot anywhere (which needs path timing): pivot turns,
    /// and the corners of headland passes.
    pub fn pivots(&self) -> bool {
        self.turn == TurnKind::Pivot || self.headland_passes > 0
    }

    /// Checks each number alone; whether the turns fit is checked when the route is planned.
    pub fn validate(&self) -> Result<(), Error> {
        match (self.a_m, self.b_m, self.passes, &self.boundary_m) {
            (Some(a), Some(b), Some(passes), None) => Self::validate_ab(a, b, passes)?,
            (None, None, None, Some(rings)) => {
                crate::route::polygon::outline(rings).map_err(|e| {
                    e.within(match &self.boundary {
                        Some(f) => format!("field.boundary ({f})"),
                        None => "field.boundary_m".to_string(),
                    })
                })?;
            }
            _ => {
                return Err(Error::invalid(
                    "[field] is either an A-B line (field.a_m, field.b_m and field.passes) or a \
                     boundary (field.boundary, a GeoJSON file, or field.boundary_m): give one \
                     of the two, whole",
                ))
            }
        }
        if let Some(d) = self.direction_deg {
            finite("field.direction_deg", d)?;
        }
        check(
            (1..=MAX_PASSES).contains(&self.skip),
            "field.skip",
            &format!("an integer in [1, {MAX_PASSES}]"),
            self.skip as f64,
        )?;
        check(
            self.implement_width_m > 0.0 && self.implement_width_m <= MAX_WIDTH_M,
            "field.implement_width_m",
            &format!("in (0, {MAX_WIDTH_M}] m"),
            self.implement_width_m,
        )?;
        check(
            self.overlap_m.is_finite()
                && self.overlap_m >= 0.0
                && self.overlap_m < self.implement_width_m,
            "field.overlap_m",
            "in [0, field.implement_width_m)",
            self.overlap_m,
        )?;
        finite("field.offset_m", self.offset_m)?;
        if self.headland_m.is_nan() {
            return Err(Error::invalid(
                "field.headland_m is missing: give the headland's width (m), or, for a \
                 boundary field, field.headland_passes (the headland is then their width)",
            ));
        }
        check(
            self.headland_m > 0.0 && self.headland_m <= MAX_LENGTH_M,
            "field.headland_m",
            &format!("in (0, {MAX_LENGTH_M}] m"),
            self.headland_m,
        )?;
        positive("field.turn_speed_mps", self.turn_speed_mps)?;
        if self.headland_passes > 0 {
            if self.boundary.is_none() && self.boundary_m.is_none() {
                return Err(Error::invalid(
                    "field.headland_passes needs a boundary field (field.boundary): an A-B \
                     field has no boundary to drive around",
                ));
            }
            check(
                self.headland_passes <= MAX_PASSES,
                "field.headland_passes",
                &format!("an integer in [0, {MAX_PASSES}]"),
                self.headland_passes as f64,
            )?;
        }
        if let Some(r) = self.turn_radius_m {
            check(
                (MIN_TURN_RADIUS_M..=MAX_LENGTH_M).contains(&r),
                "field.turn_radius_m",
                &format!("in [{MIN_TURN_RADIUS_M}, {MAX_LENGTH_M}] m"),
                r,
            )?;
        }
        Ok(())
    }

    fn validate_ab(a: [f64; 2], b: [f64; 2], passes: u32) -> Result<(), Error> {
        for (k, v) in [("field.a_m", a), ("field.b_m", b)] {
            for c in v {
                check(
                    c.is_finite() && c.abs() <= MAX_COORD_M,
                    k,
                    &format!("within ±{MAX_COORD_M} m of the local origin"),
                    c,
                )?;
            }
        }
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        check(
            len <= MAX_LENGTH_M,
            "the A-B line (field.a_m to field.b_m)",
            &format!("at most {MAX_LENGTH_M} m long"),
            len,
        )?;
        check(
            (1..=MAX_PASSES).contains(&passes),
            "field.passes",
            &format!("an integer in [1, {MAX_PASSES}]"),
            passes as f64,
        )
    }

    /// Reads `boundary` (relative to `base_dir`) into `boundary_m`, placed in `frame`; a
    /// `boundary_m` already given (a logged config) is kept. A missing `headland_m` with
    /// `headland_passes` becomes their width, `n·(w − overlap)`.
    pub fn resolve_files(
        &mut self,
        base_dir: &std::path::Path,
        frame: &crate::geodesy::LocalFrame,
    ) -> Result<(), Error> {
        if self.headland_m.is_nan() && self.headland_passes > 0 {
            self.headland_m =
                self.headland_passes as f64 * (self.implement_width_m - self.overlap_m);
        }
        let Some(f) = &self.boundary else {
            return Ok(());
        };
        if self.boundary_m.is_some() {
            return Ok(());
        }
        let p = base_dir.join(f);
        let text = super::read_text_capped(&p, super::MAX_FILE_BYTES, "a field boundary").map_err(
            |e| {
                Error::invalid(format!(
                    "field.boundary: cannot read {}: {e} (paths are relative to the config file)",
                    p.display()
                ))
            },
        )?;
        let rings = crate::route::polygon::read_geojson(&text, &p.display().to_string(), frame)?;
        self.boundary_m = Some(rings);
        Ok(())
    }
}
