//! Quadrature wheel encoders and the wheel speeds odometry derives from them.
//!
//! At each encoder epoch `t_k = k / rate_hz` both wheel angles `φ` are sampled and quantised,
//!
//! ```text
//! ticks_k = ⌊φ(t_k) / 2π · N⌋                      (N = ticks_per_rev)
//! v_k     = (ticks_k − ticks_{k−1}) / N · 2πr / (t_k − t_{k−1})
//! ```
//!
//! so the speed carries the quantisation a real odometry sees: at most one tick of distance,
//! `2πr/N`, per period off the true mean surface speed. Encoders measure the wheel, not the
//! ground: longitudinal slip is invisible to them, which is why slip has to be estimated.

use super::epoch;
use crate::error::Error;
use crate::plant::WheelPair;
use std::f64::consts::TAU;

/// Parameters of [`Encoders`].
///
/// ```
/// use furrow_hw_io::sensors::encoder::EncoderParams;
/// assert!(EncoderParams { rate_hz: 50.0, ticks_per_rev: 4096 }.validate().is_ok());
/// assert_eq!(
///     EncoderParams { rate_hz: 50.0, ticks_per_rev: 0 }.validate().unwrap_err().to_string(),
///     "encoder.ticks_per_rev must be > 0, got 0"
/// );
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderParams {
    /// Sampling rate (Hz), `> 0`.
    pub rate_hz: f64,
    /// Counts per wheel revolution (after quadrature decoding), `> 0`.
    pub ticks_per_rev: u32,
}

impl EncoderParams {
    /// Checks every field; the error names the first bad one, its range and the value.
    pub fn validate(&self) -> Result<(), Error> {
        let r = self.rate_hz;
        if !(r > 0.0 && r.is_finite()) {
            return Err(Error::Param(format!(
                "encoder.rate_hz must be > 0 and finite, got {r}"
            )));
        }
        if self.ticks_per_rev == 0 {
            return Err(Error::Param(
                "encoder.ticks_per_rev must be > 0, got 0".into(),
            ));
        }
        Ok(())
    }
}

/// One sample of both encoders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelReading {
    /// The epoch sampled (s).
    pub t: f64,
    /// Cumulative counts, negative when the wheel has turned backwards.
    pub left_ticks: i64,
    pub right_ticks: i64,
    /// Surface speeds from the count differences since the previous reading (m/s); 0 for the
    /// first reading, which has no previous one.
    pub left_speed_mps: f64,
    pub right_speed_mps: f64,
}

/// Both wheels' encoders. Call [`tick`](Self::tick) once per control step.
///
/// ```
/// use furrow_hw_io::plant::WheelPair;
/// use furrow_hw_io::sensors::encoder::{EncoderParams, Encoders};
/// let mut enc = Encoders::new(EncoderParams { rate_hz: 10.0, ticks_per_rev: 100 }, 0.1).unwrap();
/// enc.tick(0.0, WheelPair { left: 0.0, right: 0.0 });
/// // A quarter revolution in 0.1 s: 25 ticks, 2π·0.1/4 m in 0.1 s.
/// let q = std::f64::consts::FRAC_PI_2;
/// let r = enc.tick(0.1, WheelPair { left: q, right: -q }).unwrap();
/// assert_eq!((r.left_ticks, r.right_ticks), (25, -25));
/// assert!((r.left_speed_mps - std::f64::consts::PI / 2.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Encoders {
    params: EncoderParams,
    /// Distance per tick, `2πr/N` (m).
    metres_per_tick: f64,
    /// Next epoch to sample; `None` before the first tick.
    next_k: Option<i64>,
    /// Time and wheel angles at the previous tick, to interpolate epochs between ticks.
    last_tick: Option<(f64, WheelPair)>,
    /// Epoch and counts of the previous reading.
    prev: Option<(i64, i64, i64)>,
}

impl Encoders {
    /// Encoders on wheels of radius `wheel_radius_m` (> 0), nothing sampled yet.
    pub fn new(params: EncoderParams, wheel_radius_m: f64) -> Result<Self, Error> {
        params.validate()?;
        if !(wheel_radius_m > 0.0 && wheel_radius_m.is_finite()) {
            return Err(Error::Param(format!(
                "encoder wheel radius (plant.wheel_radius_m) must be > 0 and finite, got \
                 {wheel_radius_m}"
            )));
        }
        Ok(Encoders {
            params,
            metres_per_tick: TAU * wheel_radius_m / params.ticks_per_rev as f64,
            next_k: None,
            last_tick: None,
            prev: None,
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &EncoderParams {
        &self.params
    }

    /// Advances to time `t` with the true cumulative wheel angles at `t` (rad, as
    /// [`DiffDrivePlant::wheel_angles`](crate::plant::DiffDrivePlant::wheel_angles)); returns
    /// a reading of the newest epoch in `(t_prev, t]`, if any. A tick earlier than the
    /// previous one, or at a non-finite time, returns `None` and changes nothing.
    pub fn tick(&mut self, t: f64, wheel_angles_rad: WheelPair) -> Option<WheelReading> {
        if !t.is_finite() || self.last_tick.is_some_and(|(tp, _)| t < tp) {
            return None;
        }
        let rate = self.params.rate_hz;
        let next_k = *self
            .next_k
            .get_or_insert_with(|| epoch::first_at_or_after(t, rate));
        let k = epoch::last_at_or_before(t, rate);
        let last = self.last_tick.replace((t, wheel_angles_rad));
        if k < next_k {
            return None;
        }
        self.next_k = Some(k.saturating_add(1));
        let e = epoch::time_of(k, rate);
        let phi = match last {
            Some((t0, a0)) => {
                let w = epoch::weight(e, t0, t);
                WheelPair {
                    left: a0.left + w * (wheel_angles_rad.left - a0.left),
                    right: a0.right + w * (wheel_angles_rad.right - a0.right),
                }
            }
            None => wheel_angles_rad,
        };
        let n = self.params.ticks_per_rev as f64;
        // `as` saturates (and maps NaN to 0): no panic for absurd angles.
        let left = (phi.left / TAU * n).floor() as i64;
        let right = (phi.right / TAU * n).floor() as i64;
        let (left_speed_mps, right_speed_mps) = match self.prev {
            Some((kp, lp, rp)) => {
                let dt = k.saturating_sub(kp) as f64 / rate;
                let speed = |now: i64, before: i64| {
                    now.saturating_sub(before) as f64 * self.metres_per_tick / dt
                };
                (speed(left, lp), speed(right, rp))
            }
            None => (0.0, 0.0),
        };
        self.prev = Some((k, left, right));
        Some(WheelReading {
            t: e,
            left_ticks: left,
            right_ticks: right,
            left_speed_mps,
            right_speed_mps,
        })
    }
}

#[cfg(test)]
mod tests;
