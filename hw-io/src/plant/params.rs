//! Physical parameters of the simulated plant and their validation.
//!
//! The paper's model is pure kinematics (eq. 2): `ẋ = v cosθ, ẏ = v sinθ, θ̇ = ω` with the
//! wheel mapping `v_l = v − ω·b/2`, `v_r = v + ω·b/2`. The field test it reports (wet ground,
//! wheels limited to 2 m/s, error 0.21 m) is not explained by that model; these parameters add
//! what is missing: actuator limits, motor lag and slip.
use crate::error::Error;
use furrow_control::config::MULTIPLIER_RANGE;

/// Wheel surface speed no motor in this simulation exceeds (m/s), with or without a configured
/// limit. It keeps every intermediate finite for any finite command (3600 km/h is far beyond
/// any ground robot, so it never binds in a meaningful scenario).
pub const WHEEL_SPEED_CEILING_MPS: f64 = 1.0e3;

/// Smallest accepted track width and wheel radius (m). Below a millimetre `ω = Δv/b` could
/// overflow for large commands, and nothing that small is a field robot.
pub const MIN_LENGTH_M: f64 = 1.0e-3;

/// Largest accepted `substeps`: each substep costs a few transcendental calls, and a value in
/// the millions would stall the control loop rather than make it more accurate (the
/// integration is exact per substep already; substeps only resolve the motor transient and the
/// coupling of slip with the changing speed).
pub const MAX_SUBSTEPS: u32 = 10_000;

/// Largest side-slip angle the model produces (rad): `β = clamp(…, ±0.5)`.
pub const MAX_SIDE_SLIP_RAD: f64 = 0.5;

/// Parameters of [`DiffDrivePlant`](super::DiffDrivePlant). Validate with
/// [`validate`](Self::validate) (the plant's constructor does).
///
/// ```
/// use furrow_hw_io::plant::PlantParams;
/// let mut p = PlantParams::ideal(0.6, 0.15);
/// p.max_wheel_speed_mps = Some(2.0); // the paper's field robot
/// assert!(p.validate().is_ok());
/// p.motor_time_constant_s = -1.0;
/// assert_eq!(
///     p.validate().unwrap_err().to_string(),
///     "plant.motor_time_constant_s must be >= 0 (0 = no lag), got -1"
/// );
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams {
    /// Distance `b` between the wheel contact points (m), `>= 0.001`.
    pub track_width_m: f64,
    /// Wheel radius `r` (m), `>= 0.001`.
    pub wheel_radius_m: f64,
    /// Largest wheel surface speed `|r·ω_w|` (m/s), in `(0, 1000]`; `None` = only the
    /// [`WHEEL_SPEED_CEILING_MPS`].
    pub max_wheel_speed_mps: Option<f64>,
    /// Largest wheel surface acceleration `|d(r·ω_w)/dt|` (m/s²), `> 0`; `None` = unlimited.
    pub max_wheel_accel_mps2: Option<f64>,
    /// Time constant `τ` of the first-order motor response (s), `>= 0`; 0 = no lag.
    pub motor_time_constant_s: f64,
    /// Substeps per [`step`](super::DiffDrivePlant::step), in `1..=10000`.
    pub substeps: u32,
    /// Longitudinal slip ratio `s_l` of the left wheel on dry ground, in `[0, 1)`: its ground
    /// speed is `(1 − s_l·g)·r·ω_l`.
    pub slip_ratio_left: f64,
    /// Longitudinal slip ratio `s_r` of the right wheel, in `[0, 1)`.
    pub slip_ratio_right: f64,
    /// Side-slip gain `k` (rad per m/s² of lateral acceleration), `>= 0`:
    /// `|β| = min(k·g·|v·ω|, 0.5)`, directed out of the turn.
    pub side_slip_gain_rad_per_mps2: f64,
    /// True rolling radius over `wheel_radius_m`, in `[0.5, 2]` (1 = as configured): the
    /// ground sees `r·m_r·ω_w` while the encoders, and the odometry, assume `r`.
    pub wheel_radius_multiplier: f64,
    /// True track width over `track_width_m`, in `[0.5, 2]` (1 = as configured): the body
    /// turns at `(v_gr − v_gl)/(b·m_b)` while the wheel mapping and the odometry use `b`.
    pub track_width_multiplier: f64,
    /// Ground factor `g >= 0` multiplying both slips (1 = dry; wet ground from the config);
    /// `s·g` must stay below 1 for both wheels.
    pub ground_factor: f64,
}

impl PlantParams {
    /// An ideal plant: exactly eq. (2), no limits, no lag, no slip, one substep.
    ///
    /// ```
    /// use furrow_hw_io::plant::PlantParams;
    /// let p = PlantParams::ideal(0.5, 0.1);
    /// assert_eq!((p.substeps, p.slip_ratio_left, p.ground_factor), (1, 0.0, 1.0));
    /// ```
    pub fn ideal(track_width_m: f64, wheel_radius_m: f64) -> Self {
        PlantParams {
            track_width_m,
            wheel_radius_m,
            max_wheel_speed_mps: None,
            max_wheel_accel_mps2: None,
            motor_time_constant_s: 0.0,
            substeps: 1,
            slip_ratio_left: 0.0,
            slip_ratio_right: 0.0,
            side_slip_gain_rad_per_mps2: 0.0,
            wheel_radius_multiplier: 1.0,
            track_width_multiplier: 1.0,
            ground_factor: 1.0,
        }
    }

    /// Checks every field; the error names the first bad field, its range and the value.
    ///
    /// ```
    /// use furrow_hw_io::plant::PlantParams;
    /// let mut p = PlantParams::ideal(0.5, 0.1);
    /// p.slip_ratio_left = 0.6;
    /// p.ground_factor = 2.0;
    /// assert!(p.validate().unwrap_err().to_string().contains("slip_ratio_left × plant.ground_factor"));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        at_least("plant.track_width_m", self.track_width_m, MIN_LENGTH_M)?;
        at_least("plant.wheel_radius_m", self.wheel_radius_m, MIN_LENGTH_M)?;
        if let Some(vmax) = self.max_wheel_speed_mps {
            if !(vmax > 0.0 && vmax <= WHEEL_SPEED_CEILING_MPS) {
                return Err(Error::Param(format!(
                    "plant.max_wheel_speed_mps must be > 0 and <= {WHEEL_SPEED_CEILING_MPS} \
                     (leave it unset for no limit), got {vmax}"
                )));
            }
        }
        if let Some(amax) = self.max_wheel_accel_mps2 {
            if !(amax > 0.0 && amax.is_finite()) {
                return Err(Error::Param(format!(
                    "plant.max_wheel_accel_mps2 must be > 0 and finite \
                     (leave it unset for no limit), got {amax}"
                )));
            }
        }
        let tau = self.motor_time_constant_s;
        if !(tau >= 0.0 && tau.is_finite()) {
            return Err(Error::Param(format!(
                "plant.motor_time_constant_s must be >= 0 (0 = no lag), got {tau}"
            )));
        }
        if !(1..=MAX_SUBSTEPS).contains(&self.substeps) {
            return Err(Error::Param(format!(
                "plant.substeps must be in 1..={MAX_SUBSTEPS}, got {}",
                self.substeps
            )));
        }
        slip_ratio("plant.slip_ratio_left", self.slip_ratio_left)?;
        slip_ratio("plant.slip_ratio_right", self.slip_ratio_right)?;
        let k = self.side_slip_gain_rad_per_mps2;
        if !(k >= 0.0 && k.is_finite()) {
            return Err(Error::Param(format!(
                "plant.side_slip_gain_rad_per_mps2 must be >= 0 and finite \
                 (0 = no side slip), got {k}"
            )));
        }
        for (field, m) in [
            (
                "plant.wheel_radius_multiplier",
                self.wheel_radius_multiplier,
            ),
            ("plant.track_width_multiplier", self.track_width_multiplier),
        ] {
            if !(MULTIPLIER_RANGE.contains(&m)) {
                return Err(Error::Param(format!(
                    "{field} must be in [{}, {}] (1 = the robot as configured), got {m}",
                    MULTIPLIER_RANGE.start(),
                    MULTIPLIER_RANGE.end()
                )));
            }
        }
        let g = self.ground_factor;
        if !(g >= 0.0 && g.is_finite()) {
            return Err(Error::Param(format!(
                "plant.ground_factor must be >= 0 and finite (1 = dry), got {g}"
            )));
        }
        for (side, s) in [
            ("left", self.slip_ratio_left),
            ("right", self.slip_ratio_right),
        ] {
            if s * g >= 1.0 {
                return Err(Error::Param(format!(
                    "plant.slip_ratio_{side} × plant.ground_factor must be < 1 (a slipping \
                     wheel still drives forwards), got {s} × {g} = {}",
                    s * g
                )));
            }
        }
        Ok(())
    }
}

fn at_least(field: &str, x: f64, min: f64) -> Result<(), Error> {
    if x >= min && x.is_finite() {
        Ok(())
    } else {
        Err(Error::Param(format!(
            "{field} must be >= {min} m and finite, got {x}"
        )))
    }
}

fn slip_ratio(field: &str, s: f64) -> Result<(), Error> {
    if (0.0..1.0).contains(&s) {
        Ok(())
    } else {
        Err(Error::Param(format!(
            "{field} must be in [0, 1) (0 = no slip), got {s}"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_field_range_and_value() {
        let ok = PlantParams::ideal(0.5, 0.1);
        assert_eq!(ok.validate(), Ok(()));
        let cases: [(PlantParams, &str); 8] = [
            (
                PlantParams {
                    track_width_m: 0.0,
                    ..ok
                },
                "plant.track_width_m must be >= 0.001 m and finite, got 0",
            ),
            (
                PlantParams {
                    wheel_radius_m: f64::NAN,
                    ..ok
                },
                "plant.wheel_radius_m must be >= 0.001 m and finite, got NaN",
            ),
            (
                PlantParams {
                    max_wheel_speed_mps: Some(-2.0),
                    ..ok
                },
                "plant.max_wheel_speed_mps must be > 0 and <= 1000 (leave it unset for no \
                 limit), got -2",
            ),
            (
                PlantParams {
                    max_wheel_accel_mps2: Some(f64::INFINITY),
                    ..ok
                },
                "plant.max_wheel_accel_mps2 must be > 0 and finite (leave it unset for no \
                 limit), got inf",
            ),
            (
                PlantParams { substeps: 0, ..ok },
                "plant.substeps must be in 1..=10000, got 0",
            ),
            (
                PlantParams {
                    slip_ratio_right: 1.0,
                    ..ok
                },
                "plant.slip_ratio_right must be in [0, 1) (0 = no slip), got 1",
            ),
            (
                PlantParams {
                    side_slip_gain_rad_per_mps2: -0.1,
                    ..ok
                },
                "plant.side_slip_gain_rad_per_mps2 must be >= 0 and finite (0 = no side \
                 slip), got -0.1",
            ),
            (
                PlantParams {
                    ground_factor: -1.0,
                    ..ok
                },
                "plant.ground_factor must be >= 0 and finite (1 = dry), got -1",
            ),
        ];
        for (p, msg) in cases {
            assert_eq!(p.validate().unwrap_err().to_string(), msg);
        }
    }
}
