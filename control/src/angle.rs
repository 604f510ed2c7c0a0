//! Angle helpers.

use std::f64::consts::{PI, TAU};

/// Wraps an angle to the half-open interval `(-π, π]`.
///
/// Used for `θ_e = wrap(θ_r − θ)` in eq. (5): a heading error of 359° is an error of −1°.
///
/// ```
/// use furrow_control::angle::wrap;
/// assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
/// assert!((wrap(-0.1) + 0.1).abs() < 1e-15);
/// ```
#[inline]
pub fn wrap(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let r = (a + PI).rem_euclid(TAU) - PI;
    // rem_euclid maps to [-π, π); move the lower end to the upper one.
    if r <= -PI {
        r + TAU
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_into_half_open_interval() {
        for k in -5..=5 {
            let a = 0.3 + k as f64 * TAU;
            assert!((wrap(a) - 0.3).abs() < 1e-12, "k={k}");
        }
        assert_eq!(wrap(PI), PI);
        assert!((wrap(-PI) - PI).abs() < 1e-15);
        assert!((wrap(1.5 * PI) + 0.5 * PI).abs() < 1e-12);
    }
}
