//! The switching term of a sliding-mode law.

/// How `sgn(s)` of a reaching law is realised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Switching {
    /// The literal sign function of eq. (9)–(10), `sgn(0) = 0`. In discrete time it chatters
    /// with amplitude `k1·dt` (docs/paper.md, defect 3).
    Sign,
    /// A boundary layer `sat(s/φ)`: linear inside `|s| < φ`, so the discrete loop settles
    /// instead of chattering, at the price of a residual `|s| ≤ φ` under disturbance.
    Saturation { phi: f64 },
}

impl Switching {
    /// `sgn(s)` or `sat(s/φ)`.
    #[inline]
    pub fn eval(self, s: f64) -> f64 {
        match self {
            Switching::Sign => {
                if s > 0.0 {
                    1.0
                } else if s < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Switching::Saturation { phi } => (s / phi).clamp(-1.0, 1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_and_saturation() {
        assert_eq!(Switching::Sign.eval(0.3), 1.0);
        assert_eq!(Switching::Sign.eval(-1e-300), -1.0);
        assert_eq!(Switching::Sign.eval(0.0), 0.0);
        let sat = Switching::Saturation { phi: 0.1 };
        assert!((sat.eval(0.05) - 0.5).abs() < 1e-15);
        assert_eq!(sat.eval(2.0), 1.0);
        assert_eq!(sat.eval(-2.0), -1.0);
    }
}
