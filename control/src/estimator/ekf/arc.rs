//! The exact arc of constant `(v, ω)` over a step and its derivatives (the prediction of
//! the module documentation), with the Taylor series near `ω·Δ = 0`.

/// Below this `|ω·Δ|` the arc functions come from their Taylor series.
const SMALL_PHI: f64 = 1e-3;

/// Displacement over `dt` along the arc of constant `(v, ω)` from heading `theta`, and its
/// derivatives with respect to `v` and `ω`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Arc {
    pub dx: f64,
    pub dy: f64,
    pub dx_dv: f64,
    pub dy_dv: f64,
    pub dx_dw: f64,
    pub dy_dw: f64,
}

pub(super) fn arc(theta: f64, v: f64, w: f64, dt: f64) -> Arc {
    let phi = w * dt;
    let (s0, c0) = theta.sin_cos();
    let (f, g, fp, gp) = if phi.abs() < SMALL_PHI {
        let p2 = phi * phi;
        (
            c0 * (1.0 - p2 / 6.0) + s0 * (-phi / 2.0 + p2 * phi / 24.0),
            c0 * (phi / 2.0 - p2 * phi / 24.0) + s0 * (1.0 - p2 / 6.0),
            -c0 * phi / 3.0 + s0 * (-0.5 + p2 / 8.0),
            c0 * (0.5 - p2 / 8.0) - s0 * phi / 3.0,
        )
    } else {
        let (s1, c1) = (theta + phi).sin_cos();
        let p2 = phi * phi;
        (
            (s1 - s0) / phi,
            -(c1 - c0) / phi,
            (c1 * phi - (s1 - s0)) / p2,
            (s1 * phi + (c1 - c0)) / p2,
        )
    };
    Arc {
        dx: v * dt * f,
        dy: v * dt * g,
        dx_dv: dt * f,
        dy_dv: dt * g,
        dx_dw: v * dt * dt * fp,
        dy_dw: v * dt * dt * gp,
    }
}
