//! RTK GPS receiver model: fix rate, noise, latency and outages.
//!
//! At each epoch `t_k = k / rate_hz` the receiver measures the true antenna position (the
//! robot's reference point; no lever arm):
//!
//! ```text
//! east_k  = x(t_k) + σ·n_e,k        north_k = y(t_k) + σ·n_n,k        n ~ N(0, 1) independent
//! ```
//!
//! and the fix is delivered `latency_s` later, at the first [`tick`](GpsSensor::tick) with
//! `t ≥ t_k + latency_s`. Fixes whose epoch falls in an outage are never produced. Outages
//! start as a Poisson process of rate `λ = dropout_rate_per_min / 60` per second while the
//! receiver is up (a start during an outage would merely prolong it) and last
//! `dropout_duration_s`: up times are `Exp(λ)`, drawn as `−ln(1 − u)/λ`, the first one from
//! the first epoch measured (so a clock that starts at a large time costs nothing).
//!
//! Course and speed over ground come from the true positions of consecutive epochs,
//! `speed = |p_k − p_{k−1}|·rate`, `course = atan2(Δnorth, Δeast)`: the receiver's Doppler
//! solution is far more precise than its position, so it is modelled as noise-free.
//!
//! Random numbers are drawn per epoch, in epoch order, always in the same order: `n_e`, `n_n`
//! (even when σ = 0 or the epoch is in an outage, so that changing either does not shift the
//! stream), then the outage up-time draws that epoch needs (none when λ or the duration is 0).
//!
//! Scripted conditions (`[[events]]`) change the receiver between ticks through the setters
//! ([`set_quality`](GpsSensor::set_quality), [`set_noise_sigma`](GpsSensor::set_noise_sigma),
//! [`set_reported_sigma`](GpsSensor::set_reported_sigma), [`set_outage`](GpsSensor::set_outage),
//! [`set_latency`](GpsSensor::set_latency)); they apply to the epochs measured from the next
//! tick on and draw nothing, so the random stream is the same whatever they do. A latency change
//! applies to fixes measured after it: a fix in flight keeps the delivery time it was measured
//! with. Fixes are delivered in epoch order: after a drop in latency a newer fix waits until
//! every older one is due, and a tick that finds several due returns the newest (the older are
//! counted as [`superseded`](GpsSensor::superseded), as with ticks slower than the fix rate).

use super::epoch;
use crate::error::Error;
use furrow_control::geometry::Pose2;
use furrow_control::rng::Rng;

/// NMEA GGA fix quality "no fix".
pub const QUALITY_NONE: u8 = 0;
/// NMEA GGA fix quality "RTK fixed".
pub const QUALITY_RTK_FIXED: u8 = 4;
/// Most fixes that may be in flight (`latency_s · rate_hz`); the delay line is allocated once.
pub const MAX_FIXES_IN_FLIGHT: f64 = furrow_control::config::MAX_FIXES_IN_FLIGHT;
/// Speed below which the course is undefined (m/s).
pub const MIN_COURSE_SPEED_MPS: f64 = 1e-6;
/// Up-time draws per epoch after which the outage process is restarted at the epoch: only a
/// clock that jumps by hours can need that many, and it bounds the work of one tick.
const MAX_OUTAGE_DRAWS: u32 = 1000;

/// Parameters of [`GpsSensor`].
///
/// ```
/// use furrow_hw_io::sensors::gps::GpsParams;
/// let p = GpsParams { noise_sigma_m: 0.02, latency_s: 0.1, ..GpsParams::ideal(5.0) };
/// assert!(p.validate().is_ok());
/// let bad = GpsParams { rate_hz: 0.0, ..p };
/// assert_eq!(bad.validate().unwrap_err().to_string(), "gps.rate_hz must be > 0 and finite, got 0");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsParams {
    /// Fix rate (Hz), `> 0`.
    pub rate_hz: f64,
    /// Standard deviation of the position noise per axis (m), `>= 0`.
    pub noise_sigma_m: f64,
    /// Delay from a fix's epoch to its delivery (s), `>= 0`, at most 1024 periods.
    pub latency_s: f64,
    /// Mean number of outage starts per minute of up time, `>= 0`.
    pub dropout_rate_per_min: f64,
    /// Length of each outage (s), `>= 0`.
    pub dropout_duration_s: f64,
}

impl GpsParams {
    /// A perfect receiver at `rate_hz`: no noise, no latency, no outages.
    ///
    /// ```
    /// use furrow_hw_io::sensors::gps::GpsParams;
    /// assert_eq!(GpsParams::ideal(5.0).latency_s, 0.0);
    /// ```
    pub fn ideal(rate_hz: f64) -> Self {
        GpsParams {
            rate_hz,
            noise_sigma_m: 0.0,
            latency_s: 0.0,
            dropout_rate_per_min: 0.0,
            dropout_duration_s: 0.0,
        }
    }

    /// Checks every field; the error names the first bad one, its range and the value.
    ///
    /// ```
    /// use furrow_hw_io::sensors::gps::GpsParams;
    /// let p = GpsParams { latency_s: 1e6, ..GpsParams::ideal(5.0) };
    /// assert!(p.validate().unwrap_err().to_string().starts_with("gps.latency_s × gps.rate_hz must be <= 1024"));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        let r = self.rate_hz;
        if !(r > 0.0 && r.is_finite()) {
            return Err(Error::Param(format!(
                "gps.rate_hz must be > 0 and finite, got {r}"
            )));
        }
        non_negative("gps.noise_sigma_m", self.noise_sigma_m)?;
        non_negative("gps.latency_s", self.latency_s)?;
        non_negative("gps.dropout_rate_per_min", self.dropout_rate_per_min)?;
        non_negative("gps.dropout_duration_s", self.dropout_duration_s)?;
        let in_flight = self.latency_s * r;
        if in_flight > MAX_FIXES_IN_FLIGHT {
            return Err(Error::Param(format!(
                "gps.latency_s × gps.rate_hz must be <= {MAX_FIXES_IN_FLIGHT} (fixes in flight; \
                 lower the latency or the rate), got {} × {r} = {in_flight}",
                self.latency_s
            )));
        }
        Ok(())
    }
}

fn non_negative(field: &str, x: f64) -> Result<(), Error> {
    if x >= 0.0 && x.is_finite() {
        Ok(())
    } else {
        Err(Error::Param(format!(
            "{field} must be >= 0 and finite, got {x}"
        )))
    }
}

/// One position fix, as the receiver reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsFix {
    /// The epoch the fix is of (s, simulation time); delivered `latency_s` later.
    pub valid_t: f64,
    /// Measured east (m, local ENU, the plant's `x`).
    pub east: f64,
    /// Measured north (m, the plant's `y`).
    pub north: f64,
    /// The receiver's stated 1-σ horizontal accuracy per axis (m); 0 without GST.
    pub sigma_m: f64,
    /// The receiver states the σ (sends GST) with this fix.
    pub gst: bool,
    /// NMEA GGA quality: [`QUALITY_RTK_FIXED`] unless set otherwise
    /// ([`GpsSensor::set_quality`]); with [`QUALITY_NONE`] the position is not usable.
    pub quality: u8,
    /// Course over ground (rad, counter-clockwise from east like `Pose2::theta`, in
    /// `(−π, π]`; not NMEA's clockwise-from-north degrees). NaN when not moving or when the
    /// previous epoch's position is unknown (the first epoch).
    pub course_rad: f64,
    /// Speed over ground (m/s); NaN when the previous epoch's position is unknown.
    pub speed_mps: f64,
}

/// A fix waiting in the delay line, with its epoch index and the latency it was measured with.
#[derive(Debug, Clone, Copy)]
struct Pending {
    k: i64,
    latency_s: f64,
    fix: GpsFix,
}

/// The simulated receiver. Call [`tick`](Self::tick) once per control step.
///
/// ```
/// use furrow_hw_io::sensors::gps::{GpsParams, GpsSensor};
/// use furrow_control::geometry::Pose2;
/// use furrow_control::rng::Rng;
/// let mut gps = GpsSensor::new(GpsParams { latency_s: 0.1, ..GpsParams::ideal(5.0) }).unwrap();
/// let mut rng = Rng::new(7);
/// let pose = Pose2 { x: 1.0, y: 2.0, theta: 0.0 };
/// assert!(gps.tick(0.0, pose, &mut rng).is_none()); // epoch 0 measured, still in flight
/// let fix = gps.tick(0.1, pose, &mut rng).unwrap(); // delivered 0.1 s later
/// assert_eq!((fix.valid_t, fix.east, fix.north), (0.0, 1.0, 2.0));
/// ```
#[derive(Debug, Clone)]
pub struct GpsSensor {
    params: GpsParams,
    /// Ring buffer of fixes in flight, allocated once.
    queue: Box<[Pending]>,
    head: usize,
    len: usize,
    /// Next epoch to measure; `None` before the first tick.
    next_k: Option<i64>,
    /// Time and true pose of the previous tick, to interpolate epochs between ticks.
    last_tick: Option<(f64, Pose2)>,
    /// True position at the last measured epoch, for course and speed.
    prev_epoch: Option<(i64, f64, f64)>,
    /// Start of the next Poisson outage; NaN until the process starts at the first epoch.
    next_outage_start: f64,
    /// End of the current or last Poisson outage.
    outage_end: f64,
    /// An outage injected by the scenario: `[start, end)`.
    injected: Option<(f64, f64)>,
    /// Fixes delivered in the same tick as a newer one and therefore never returned.
    superseded: u64,
    /// Quality and stated σ of the fixes measured from now on.
    quality: u8,
    /// `None`: no GST.
    reported_sigma_m: Option<f64>,
    /// Scripted outage: nothing is measured into the delay line.
    silent: bool,
    /// Largest latency the delay line was sized for (s).
    max_latency_s: f64,
}

impl GpsSensor {
    /// A receiver with nothing measured yet; the first epoch is the first at or after the
    /// first tick's time.
    pub fn new(params: GpsParams) -> Result<Self, Error> {
        Self::with_max_latency(params, params.latency_s)
    }

    /// As [`new`](Self::new), with the delay line sized for latencies up to `max_latency_s`
    /// (for [`set_latency`](Self::set_latency)).
    pub fn with_max_latency(params: GpsParams, max_latency_s: f64) -> Result<Self, Error> {
        params.validate()?;
        let max_latency_s = max_latency_s.max(params.latency_s);
        GpsParams {
            latency_s: max_latency_s,
            ..params
        }
        .validate()?;
        // Epochs in flight at a tick: those in (t − latency, t], plus the one being delivered;
        // in order, every fix in flight is newer than the oldest, which is not yet due.
        let cap = (max_latency_s * params.rate_hz).floor() as usize + 2;
        let empty = Pending {
            k: 0,
            latency_s: 0.0,
            fix: GpsFix {
                valid_t: 0.0,
                east: 0.0,
                north: 0.0,
                sigma_m: 0.0,
                gst: false,
                quality: QUALITY_NONE,
                course_rad: f64::NAN,
                speed_mps: f64::NAN,
            },
        };
        Ok(GpsSensor {
            params,
            queue: vec![empty; cap].into_boxed_slice(),
            head: 0,
            len: 0,
            next_k: None,
            last_tick: None,
            prev_epoch: None,
            next_outage_start: f64::NAN,
            outage_end: f64::NEG_INFINITY,
            injected: None,
            superseded: 0,
            quality: QUALITY_RTK_FIXED,
            reported_sigma_m: Some(params.noise_sigma_m),
            silent: false,
            max_latency_s,
        })
    }

    /// The NMEA GGA quality of the fixes measured from the next tick on.
    pub fn set_quality(&mut self, quality: u8) {
        self.quality = quality;
    }

    /// The position noise σ per axis (m) of the epochs measured from the next tick on; the
    /// stated σ is [`set_reported_sigma`](Self::set_reported_sigma)'s.
    pub fn set_noise_sigma(&mut self, sigma_m: f64) -> Result<(), Error> {
        non_negative("gps noise σ", sigma_m)?;
        self.params.noise_sigma_m = sigma_m;
        Ok(())
    }

    /// The σ the receiver states with each fix (GST); `None`: no GST. At the start it is
    /// the noise σ (also when that is 0).
    pub fn set_reported_sigma(&mut self, sigma_m: Option<f64>) -> Result<(), Error> {
        if let Some(s) = sigma_m {
            non_negative("gps reported σ", s)?;
        }
        self.reported_sigma_m = sigma_m;
        Ok(())
    }

    /// `true`: the receiver measures nothing (fixes in flight are still delivered).
    pub fn set_outage(&mut self, silent: bool) {
        self.silent = silent;
    }

    /// The latency of the fixes measured from the next tick on (s), at most the one the
    /// delay line was sized for ([`with_max_latency`](Self::with_max_latency)).
    pub fn set_latency(&mut self, latency_s: f64) -> Result<(), Error> {
        non_negative("gps latency", latency_s)?;
        if latency_s > self.max_latency_s {
            return Err(Error::Param(format!(
                "gps latency {latency_s} s is over the {} s the receiver was built for",
                self.max_latency_s
            )));
        }
        self.params.latency_s = latency_s;
        Ok(())
    }

    /// The parameters in use.
    pub fn params(&self) -> &GpsParams {
        &self.params
    }

    /// Injects an outage: no fix is produced for epochs in `[start_s, start_s + duration_s)`
    /// (fault injection for scenarios and tests; replaces a previous injection).
    ///
    /// ```
    /// use furrow_hw_io::sensors::gps::{GpsParams, GpsSensor};
    /// let mut gps = GpsSensor::new(GpsParams::ideal(5.0)).unwrap();
    /// assert!(gps.inject_outage(3.0, 2.0).is_ok());
    /// assert!(gps.inject_outage(3.0, -2.0).is_err());
    /// ```
    pub fn inject_outage(&mut self, start_s: f64, duration_s: f64) -> Result<(), Error> {
        if !start_s.is_finite() {
            return Err(Error::Param(format!(
                "gps outage start must be finite, got {start_s}"
            )));
        }
        non_negative("gps outage duration", duration_s)?;
        self.injected = Some((start_s, start_s + duration_s));
        Ok(())
    }

    /// Fixes that became due in the same tick as a newer one and were dropped (only when
    /// ticks are slower than the fix rate).
    pub fn superseded(&self) -> u64 {
        self.superseded
    }

    /// Advances the receiver to time `t` with the robot's true pose at `t`; returns the newest
    /// fix that became due, if any. Call every control step with non-decreasing `t`; a tick
    /// earlier than the previous one, or at a non-finite time, returns `None` and changes
    /// nothing. Does not allocate.
    pub fn tick(&mut self, t: f64, true_pose: Pose2, rng: &mut Rng) -> Option<GpsFix> {
        if !t.is_finite() || self.last_tick.is_some_and(|(tp, _)| t < tp) {
            return None;
        }
        let rate = self.params.rate_hz;
        let next_k = *self
            .next_k
            .get_or_insert_with(|| epoch::first_at_or_after(t, rate));
        let k_last = epoch::last_at_or_before(t, rate);
        let k_due = epoch::last_at_or_before(t - self.params.latency_s, rate);
        // Epochs before `k_due` that have not been measured would be superseded in this very
        // tick: skip them (only after a long gap between ticks) so a tick's work is bounded.
        let k_first = next_k.max(k_due);
        if k_first > next_k {
            self.superseded = self.superseded.saturating_add((k_first - next_k) as u64);
        }
        let mut k = k_first;
        while k <= k_last {
            self.measure(k, t, true_pose, rng);
            if k == i64::MAX {
                break;
            }
            k += 1;
        }
        self.next_k = Some(next_k.max(k_last.saturating_add(1)));
        self.last_tick = Some((t, true_pose));
        self.deliver(t)
    }

    /// Measures epoch `k` and puts the fix in the delay line unless it is in an outage.
    fn measure(&mut self, k: i64, t: f64, pose: Pose2, rng: &mut Rng) {
        let e = epoch::time_of(k, self.params.rate_hz);
        let (x, y) = match self.last_tick {
            Some((t0, p0)) => {
                let w = epoch::weight(e, t0, t);
                (p0.x + w * (pose.x - p0.x), p0.y + w * (pose.y - p0.y))
            }
            None => (pose.x, pose.y),
        };
        let (course_rad, speed_mps) = match self.prev_epoch {
            Some((kp, xp, yp)) if k.checked_sub(1) == Some(kp) => {
                let (dx, dy) = (x - xp, y - yp);
                let speed = dx.hypot(dy) * self.params.rate_hz;
                let course = if speed >= MIN_COURSE_SPEED_MPS {
                    dy.atan2(dx)
                } else {
                    f64::NAN
                };
                (course, speed)
            }
            _ => (f64::NAN, f64::NAN),
        };
        self.prev_epoch = Some((k, x, y));
        let sigma = self.params.noise_sigma_m;
        let n_e = rng.normal();
        let n_n = rng.normal();
        let poisson = self.poisson_outage(e, rng);
        let injected = self.injected.is_some_and(|(a, b)| e >= a && e < b);
        if poisson || injected || self.silent {
            return;
        }
        self.push(Pending {
            k,
            latency_s: self.params.latency_s,
            fix: GpsFix {
                valid_t: e,
                east: x + sigma * n_e,
                north: y + sigma * n_n,
                sigma_m: self.reported_sigma_m.unwrap_or(0.0),
                gst: self.reported_sigma_m.is_some(),
                quality: self.quality,
                course_rad,
                speed_mps,
            },
        });
    }

    /// Whether epoch time `e` is in a Poisson outage, advancing the alternating up/down
    /// process to `e`.
    fn poisson_outage(&mut self, e: f64, rng: &mut Rng) -> bool {
        let lambda = self.params.dropout_rate_per_min / 60.0;
        let dur = self.params.dropout_duration_s;
        if !(lambda > 0.0 && dur > 0.0) {
            return false;
        }
        let mut up_time = || -(-rng.uniform()).ln_1p() / lambda;
        if self.next_outage_start.is_nan() {
            self.next_outage_start = e + up_time();
        }
        let mut draws = 0;
        while self.next_outage_start <= e {
            self.outage_end = self.next_outage_start + dur;
            self.next_outage_start = self.outage_end + up_time();
            draws += 1;
            if draws >= MAX_OUTAGE_DRAWS {
                // Restart, memoryless, with the receiver up at `e`.
                self.outage_end = f64::NEG_INFINITY;
                self.next_outage_start = e + up_time();
                break;
            }
        }
        e < self.outage_end
    }

    fn push(&mut self, p: Pending) {
        let cap = self.queue.len();
        if self.len == cap {
            // Cannot happen with the capacity from `new`; drop the oldest rather than panic.
            self.head = (self.head + 1) % cap;
            self.len -= 1;
            self.superseded = self.superseded.saturating_add(1);
        }
        self.queue[(self.head + self.len) % cap] = p;
        self.len += 1;
    }

    /// Pops, oldest first, every fix due at `t` (its epoch at or before `t − its latency`)
    /// up to the first that is not, and returns the newest of them.
    fn deliver(&mut self, t: f64) -> Option<GpsFix> {
        let rate = self.params.rate_hz;
        let mut out = None;
        while self.len > 0 && {
            let p = &self.queue[self.head];
            p.k <= epoch::last_at_or_before(t - p.latency_s, rate)
        } {
            if out.is_some() {
                self.superseded = self.superseded.saturating_add(1);
            }
            out = Some(self.queue[self.head].fix);
            self.head = (self.head + 1) % self.queue.len();
            self.len -= 1;
        }
        out
    }
}

#[cfg(test)]
mod tests;
