//! One wheel's motor: a first-order response with an acceleration limit, solved exactly. The
//! simulated plant drives its wheels with it, and the identification of a log fits its time
//! constant with the same model.
//!
//! The wheel angular speed `ω` follows the command `ω_c` as
//!
//! ```text
//! ω̇ = clamp((ω_c − ω)/τ, −α, α),     α = a_max / r
//! ```
//!
//! Without the limit this is the first-order lag `ω(h) = ω_c + (ω0 − ω_c)·e^{−h/τ}`; with
//! `τ = 0` it is immediate. With the limit the wheel first ramps at `α` while the error
//! `|ω_c − ω|` exceeds `τ·α`, then follows the exponential from error `τ·α` (the derivative is
//! continuous there). Both pieces have closed forms, so a substep of any length is integrated
//! exactly: the result does not depend on how a step is divided into substeps, and the change
//! over a substep never exceeds `α·h` (`|Δ(r·ω)| ≤ a_max·h`).
//!
//! The pose needs the distance the wheel rolled, so the time-mean speed over the substep is
//! returned too: `ω̄ = ω_c − sgn(e0)·(∫|ω_c − ω| dt)/h`, whose integrand is a trapezoid
//! (`(|e0| + τα)/2·t_ramp`) plus an exponential tail (`τα·τ·(1 − e^{−(h − t_ramp)/τ})`).

/// State of a wheel at the end of a substep and its mean over the substep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelResponse {
    /// `ω(h)` (rad/s).
    pub end: f64,
    /// `(1/h)·∫₀ʰ ω dt` (rad/s): the angle turned is `mean·h`.
    pub mean: f64,
}

/// Advances one wheel from `w0` towards the command `wc` for `h > 0` seconds with time
/// constant `tau >= 0` and acceleration limit `alpha > 0` (rad/s², `f64::INFINITY` = none).
///
/// ```
/// use furrow_control::motor::respond;
/// // One time constant of a step from rest: 1 − e^{−1} of the command.
/// let r = respond(0.0, 10.0, 0.5, f64::INFINITY, 0.5);
/// assert!((r.end - 10.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
/// // Rate limited without lag: a ramp of 2 rad/s² for 1 s.
/// let r = respond(0.0, 10.0, 0.0, 2.0, 1.0);
/// assert_eq!((r.end, r.mean), (2.0, 1.0));
/// ```
#[inline]
pub fn respond(w0: f64, wc: f64, tau: f64, alpha: f64, h: f64) -> WheelResponse {
    let e0 = wc - w0;
    let d = e0.abs();
    // `!(d > 0)` also catches NaN: settle on the command rather than propagate it.
    if !(d > 0.0) || !(h > 0.0) {
        return WheelResponse { end: wc, mean: wc };
    }
    let sg = e0.signum();
    // The error at which the lag, not the limit, bounds the acceleration. τ = 0 is checked
    // before multiplying so that 0·∞ never occurs.
    let d_lag = if tau > 0.0 { (tau * alpha).min(d) } else { 0.0 };
    let t_ramp = if alpha.is_finite() {
        (d - d_lag) / alpha
    } else {
        0.0
    };
    if t_ramp >= h {
        let dw = alpha * h;
        return WheelResponse {
            end: w0 + sg * dw,
            mean: w0 + sg * 0.5 * dw,
        };
    }
    let (d_end, tail) = if tau > 0.0 {
        let x = (h - t_ramp) / tau;
        // 1 − e^{−x} via exp_m1 keeps precision when h ≪ τ.
        (d_lag * (-x).exp(), d_lag * tau * -(-x).exp_m1())
    } else {
        (0.0, 0.0)
    };
    let area = 0.5 * (d + d_lag) * t_ramp + tail;
    WheelResponse {
        end: wc - sg * d_end,
        mean: wc - sg * area / h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates ω̇ = clamp((ω_c − ω)/τ, ±α) with tiny explicit Euler steps: an independent
    /// computation of the same model.
    fn euler(w0: f64, wc: f64, tau: f64, alpha: f64, h: f64) -> (f64, f64) {
        let n = 200_000;
        let dt = h / n as f64;
        let (mut w, mut angle) = (w0, 0.0);
        for _ in 0..n {
            let wdot = if tau > 0.0 {
                ((wc - w) / tau).max(-alpha).min(alpha)
            } else {
                ((wc - w) / dt).max(-alpha).min(alpha)
            };
            let w1 = w + wdot * dt;
            angle += 0.5 * (w + w1) * dt;
            w = w1;
        }
        (w, angle / h)
    }

    #[test]
    fn matches_fine_euler_integration_in_every_regime() {
        // Euler with 2·10⁵ steps has error O(dt) ≈ 1e-6 relative; 1e-4 bounds it.
        let cases = [
            (0.0, 10.0, 0.3, f64::INFINITY, 0.5), // pure lag
            (0.0, 10.0, 0.3, 5.0, 0.5),           // ramp that never ends
            (0.0, 10.0, 0.3, 50.0, 0.5),          // ramp, then lag
            (2.0, -4.0, 0.1, 30.0, 0.4),          // decelerating through zero
            (0.0, 3.0, 0.0, 10.0, 0.5),           // ramp to the target, then hold
        ];
        for (w0, wc, tau, alpha, h) in cases {
            let r = respond(w0, wc, tau, alpha, h);
            let (we, me) = euler(w0, wc, tau, alpha, h);
            assert!(
                (r.end - we).abs() < 1e-4,
                "{:?}: end {} vs {}",
                (w0, wc, tau, alpha),
                r.end,
                we
            );
            assert!(
                (r.mean - me).abs() < 1e-4,
                "{:?}: mean {} vs {}",
                (w0, wc, tau, alpha),
                r.mean,
                me
            );
        }
    }

    #[test]
    fn splitting_a_substep_changes_nothing() {
        // The solution is exact, so two half substeps compose to one whole (up to rounding).
        let (w0, wc, tau, alpha, h) = (0.5, 8.0, 0.2, 20.0, 0.3);
        let whole = respond(w0, wc, tau, alpha, h);
        let a = respond(w0, wc, tau, alpha, h / 2.0);
        let b = respond(a.end, wc, tau, alpha, h / 2.0);
        assert!((whole.end - b.end).abs() < 1e-12);
        assert!((whole.mean - 0.5 * (a.mean + b.mean)).abs() < 1e-12);
    }
}
