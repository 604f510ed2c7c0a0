//! Exponential backoff between attempts to reopen a device.

use crate::error::Error;
use std::time::Duration;

/// Delay before reopen attempt `n` (1-based, counting consecutive failures):
/// `min(initial · factor^(n−1), max)`.
///
/// A device that is unplugged is retried quickly at first (a USB reset takes a fraction of a
/// second) and then at most every `max`, so that a receiver left unplugged costs one `open`
/// per `max` rather than a busy loop.
///
/// ```
/// use furrow_hw_io::serial::Backoff;
/// use std::time::Duration;
/// let b = Backoff::new(Duration::from_millis(50), 2.0, Duration::from_millis(400)).unwrap();
/// let ms: Vec<u128> = (1..=6).map(|n| b.delay(n).as_millis()).collect();
/// assert_eq!(ms, [50, 100, 200, 400, 400, 400]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backoff {
    initial: Duration,
    factor: f64,
    max: Duration,
}

impl Default for Backoff {
    /// 100 ms doubling to 2 s.
    fn default() -> Self {
        Backoff {
            initial: Duration::from_millis(100),
            factor: 2.0,
            max: Duration::from_secs(2),
        }
    }
}

impl Backoff {
    /// Checks `initial > 0`, `factor >= 1` (finite) and `max >= initial`.
    ///
    /// ```
    /// use furrow_hw_io::serial::Backoff;
    /// use std::time::Duration;
    /// let e = Backoff::new(Duration::ZERO, 2.0, Duration::from_secs(1)).unwrap_err();
    /// assert!(e.to_string().contains("initial"));
    /// ```
    pub fn new(initial: Duration, factor: f64, max: Duration) -> Result<Self, Error> {
        if initial.is_zero() {
            return Err(Error::Param(
                "backoff: initial delay must be > 0 (a zero delay is a busy loop)".into(),
            ));
        }
        if !(factor >= 1.0 && factor.is_finite()) {
            return Err(Error::Param(format!(
                "backoff: factor must be >= 1 and finite, got {factor}"
            )));
        }
        if max < initial {
            return Err(Error::Param(format!(
                "backoff: max delay {max:?} must be >= initial delay {initial:?}"
            )));
        }
        Ok(Backoff {
            initial,
            factor,
            max,
        })
    }

    /// Delay before attempt `n` after `n` consecutive failures (`n = 0` is treated as 1).
    pub fn delay(&self, n: u32) -> Duration {
        let exp = n.saturating_sub(1).min(1000) as i32;
        let s = self.initial.as_secs_f64() * self.factor.powi(exp);
        let max = self.max.as_secs_f64();
        Duration::from_secs_f64(if s.is_finite() { s.min(max) } else { max })
    }

    /// The longest delay.
    pub fn max(&self) -> Duration {
        self.max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grows_geometrically_then_caps() {
        let b = Backoff::new(Duration::from_millis(10), 3.0, Duration::from_secs(1)).unwrap();
        // 10, 30, 90, 270, 810, then the 1000 ms cap.
        let ms: Vec<u128> = (1..=7).map(|n| b.delay(n).as_millis()).collect();
        assert_eq!(ms, [10, 30, 90, 270, 810, 1000, 1000]);
        // Huge n neither overflows nor panics.
        assert_eq!(b.delay(u32::MAX), Duration::from_secs(1));
        assert_eq!(b.delay(0), Duration::from_millis(10));
    }

    #[test]
    fn rejects_bad_parameters() {
        let ms = Duration::from_millis;
        assert!(Backoff::new(ms(10), 0.5, ms(100)).is_err());
        assert!(Backoff::new(ms(10), f64::NAN, ms(100)).is_err());
        assert!(Backoff::new(ms(100), 2.0, ms(10)).is_err());
    }
}
