//! Epoch arithmetic shared by the sensors: epoch `k` is at `t_k = k / rate`.
//!
//! Times are computed as `k / rate`, never by accumulating a period, so they do not drift. A
//! caller's clock built as `n·dt` is off from the exact multiple by a few ulps; a tolerance of
//! a millionth of a period makes `t = 0.6` count as epoch 3 at 5 Hz even when it is
//! `0.5999999999999999`.

/// Fraction of a period by which a time may fall short of an epoch and still reach it.
const TOL: f64 = 1e-6;

/// Index of the last epoch at or before `t` (saturating for absurd times; NaN maps to 0).
#[inline]
pub(crate) fn last_at_or_before(t: f64, rate_hz: f64) -> i64 {
    (t * rate_hz + TOL).floor() as i64
}

/// Index of the first epoch at or after `t`.
#[inline]
pub(crate) fn first_at_or_after(t: f64, rate_hz: f64) -> i64 {
    (t * rate_hz - TOL).ceil() as i64
}

/// Time of epoch `k`.
#[inline]
pub(crate) fn time_of(k: i64, rate_hz: f64) -> f64 {
    k as f64 / rate_hz
}

/// Linear interpolation weight of `t` between `t0` and `t1` (clamped to `[0, 1]`; 1 when the
/// interval is empty, i.e. the newer sample is used).
#[inline]
pub(crate) fn weight(t: f64, t0: f64, t1: f64) -> f64 {
    let span = t1 - t0;
    if span > 0.0 {
        ((t - t0) / span).max(0.0).min(1.0)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerates_accumulated_clock_error() {
        // 0.3 − 0.1 = 0.19999999999999998 is epoch 1 at 5 Hz (0.2 s), and
        // 0.1 + 0.2 = 0.30000000000000004 is epoch 3 at 10 Hz, not epoch 4.
        assert_eq!(last_at_or_before(0.3 - 0.1, 5.0), 1);
        assert_eq!(first_at_or_after(0.1 + 0.2, 10.0), 3);
        assert_eq!(last_at_or_before(0.59, 5.0), 2);
        assert_eq!(first_at_or_after(0.61, 5.0), 4);
        assert_eq!(time_of(3, 5.0), 0.6);
    }
}
