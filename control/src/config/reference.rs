//! `[reference]`: the path and how the reference robot moves along it.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::{check, finite, positive, Error};

/// Which path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceKind {
    Circle,
    Sine,
    Line,
    Polyline,
    /// The passes and headland turns of `[field]`.
    Route,
}

/// How the reference moves along the path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimingKind {
    /// On the clock, as in the paper: s = s0 + v·t.
    Time,
    /// The robot's projection on the path, advanced at the nominal speed.
    Path,
}

/// Turning direction of a circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Ccw,
    Cw,
}

/// `[reference]`: the path and how it is followed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceConfig {
    pub kind: ReferenceKind,
    pub timing: TimingKind,
    /// Nominal speed `v_r` along the path (m/s).
    pub speed_mps: f64,
    /// Arc length where the reference starts (m).
    #[serde(default)]
    pub start_s_m: f64,
    /// Fraction of the wheel speed and acceleration limits the reference leaves to the
    /// controller's corrections where it is slowed for the limits: the reference speed on
    /// curvature κ is at most `w_max·(1 − margin)/(1 + |κ|·b/2)` (docs/config.md). In
    /// [0, 0.5]; 0.1 covers wet-ground slip (5 %) with as much again for corrections.
    #[serde(default = "ReferenceConfig::default_correction_margin")]
    pub correction_margin: f64,
    /// circle: centre, radius, angle of the start point, direction.
    pub center_m: Option<[f64; 2]>,
    pub radius_m: Option<f64>,
    pub start_angle_deg: Option<f64>,
    pub direction: Option<Direction>,
    /// sine: y = A·sin(2π·x/λ) for x in [0, length], rotated by heading, moved to origin.
    pub amplitude_m: Option<f64>,
    pub wavelength_m: Option<f64>,
    pub length_m: Option<f64>,
    pub origin_m: Option<[f64; 2]>,
    pub heading_deg: Option<f64>,
    /// line: the A and B points of an A-B line.
    pub a_m: Option<[f64; 2]>,
    pub b_m: Option<[f64; 2]>,
    /// polyline: a CSV file of waypoints (x,y per line, relative to the config file), or the
    /// waypoints inline; the resolved config always holds them inline.
    pub file: Option<String>,
    pub waypoints: Option<Vec<[f64; 2]>>,
    pub closed: Option<bool>,
}

impl ReferenceKind {
    /// The name in `reference.kind`.
    pub fn name(self) -> &'static str {
        match self {
            ReferenceKind::Circle => "circle",
            ReferenceKind::Sine => "sine",
            ReferenceKind::Line => "line",
            ReferenceKind::Polyline => "polyline",
            ReferenceKind::Route => "route",
        }
    }
}

impl TimingKind {
    /// The name in `reference.timing`.
    pub fn name(self) -> &'static str {
        match self {
            TimingKind::Time => "time",
            TimingKind::Path => "path",
        }
    }
}

impl ReferenceConfig {
    /// Checks the speed and the start; the path's own fields are checked when it is built
    /// (`reference::build_path`), which is where their meaning lives.
    pub fn validate(&self) -> Result<(), Error> {
        positive("reference.speed_mps", self.speed_mps)?;
        finite("reference.start_s_m", self.start_s_m)?;
        check(
            (0.0..=0.5).contains(&self.correction_margin),
            "reference.correction_margin",
            "in [0, 0.5] (the fraction of the wheel limits kept for corrections; default 0.1)",
            self.correction_margin,
        )?;
        Ok(())
    }

    /// `correction_margin` when the config leaves it out.
    pub fn default_correction_margin() -> f64 {
        0.1
    }

    /// Reads a polyline's waypoint file (relative to `base_dir`) into `waypoints`, so the
    /// resolved config holds them inline.
    pub fn resolve_files(&mut self, base_dir: &Path) -> Result<(), Error> {
        if self.kind != ReferenceKind::Polyline {
            return Ok(());
        }
        match (&self.file, &self.waypoints) {
            (Some(_), Some(_)) => Err(Error::invalid(
                "reference.file and reference.waypoints are both given; keep one",
            )),
            (None, None) => Err(Error::invalid(
                "reference.kind = \"polyline\" needs reference.file (a CSV of x,y) or reference.waypoints",
            )),
            (None, Some(_)) => Ok(()),
            (Some(f), None) => {
                let p = base_dir.join(f);
                let text = super::read_capped(&p).map_err(|e| {
                    Error::invalid(format!(
                        "reference.file: cannot read {}: {e} (paths are relative to the config file)",
                        p.display()
                    ))
                })?;
                let pts = crate::reference::parse_waypoints_csv(&text, &p.display().to_string())?;
                self.waypoints = Some(pts.into_iter().map(|(x, y)| [x, y]).collect());
                self.file = None;
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file without end (a device) is refused at the cap, not read until memory runs out.
    #[cfg(unix)]
    #[test]
    fn waypoint_file_read_is_capped() {
        let text =
            "kind = \"polyline\"\ntiming = \"path\"\nspeed_mps = 1.0\nfile = \"/dev/zero\"\n";
        let mut r: ReferenceConfig = toml::from_str(text).unwrap();
        let e = r.resolve_files(Path::new(".")).unwrap_err().to_string();
        assert!(e.contains("/dev/zero") && e.contains("too large"), "{e}");
    }

    /// `correction_margin`: 0.1 when left out; outside [0, 0.5] an error that names the field
    /// and its range (above 0.5 the reference would be slowed by more than half for nothing;
    /// below 0 it would ask for more than the wheels).
    #[test]
    fn correction_margin_defaults_and_is_checked() {
        let text = "kind = \"line\"\ntiming = \"path\"\nspeed_mps = 1.0\n";
        let mut r: ReferenceConfig = toml::from_str(text).unwrap();
        assert_eq!(r.correction_margin, 0.1);
        assert!(r.validate().is_ok());
        for bad in [-0.01, 0.6, f64::NAN] {
            r.correction_margin = bad;
            let e = r.validate().unwrap_err().to_string();
            assert!(
                e.contains("reference.correction_margin") && e.contains("[0, 0.5]"),
                "{e}"
            );
        }
    }
}
