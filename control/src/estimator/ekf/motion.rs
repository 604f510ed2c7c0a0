//! The filter's motion model with slip: ground twist from the wheel speeds (or the gyro), the
//! side-slip angle, the arc they drive, and the partial derivatives of all of it with respect
//! to the state and to the inputs (the module documentation of [`super`] gives the equations).

use super::arc::arc;
use nalgebra::{SMatrix, SVector};

/// State dimension: `[x, y, θ, s_l, s_r, k_β, b_g]`.
pub const N: usize = 7;
pub const X: usize = 0;
pub const Y: usize = 1;
pub const TH: usize = 2;
pub const SL: usize = 3;
pub const SR: usize = 4;
pub const KB: usize = 5;
pub const BG: usize = 6;

/// Inputs: `[v_l, v_r, ω_g]`.
pub const NU: usize = 3;

pub type State = SVector<f64, N>;
pub type Cov = SMatrix<f64, N, N>;

/// Largest side-slip angle the model produces (rad), as the plant's clamp.
pub const MAX_SIDE_SLIP_RAD: f64 = 0.5;

/// One encoder sample (and the gyro's, when there is one), held over `dt`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Input {
    pub v_left: f64,
    pub v_right: f64,
    /// Gyro yaw rate (rad/s); used instead of the wheels' yaw rate when `has_gyro`.
    pub gyro: f64,
    pub has_gyro: bool,
    pub dt: f64,
}

/// Ground twist and side slip of a state under an input, with their derivatives.
#[derive(Debug, Clone, Copy)]
pub struct Twist3 {
    pub v: f64,
    pub w: f64,
    pub beta: f64,
    /// ∂(v, ω, β)/∂state, rows v, ω, β.
    pub d_state: SMatrix<f64, 3, N>,
    /// ∂(v, ω, β)/∂input.
    pub d_input: SMatrix<f64, 3, NU>,
}

/// `v = ((1−s_l)·v_l + (1−s_r)·v_r)/2`, `ω = ((1−s_r)·v_r − (1−s_l)·v_l)/b` (or `ω_g − b_g`),
/// `β = −k_β·|v|·ω` clamped to ±[`MAX_SIDE_SLIP_RAD`].
pub fn twist(x: &State, u: &Input, b: f64) -> Twist3 {
    let (gl, gr) = (1.0 - x[SL], 1.0 - x[SR]);
    // The wheels' ground speeds, once slip is taken off.
    let ground = crate::kinematics::twist_from_wheels(gl * u.v_left, gr * u.v_right, b);
    let v = ground.v;
    let mut ds = SMatrix::<f64, 3, N>::zeros();
    let mut di = SMatrix::<f64, 3, NU>::zeros();
    ds[(0, SL)] = -0.5 * u.v_left;
    ds[(0, SR)] = -0.5 * u.v_right;
    di[(0, 0)] = 0.5 * gl;
    di[(0, 1)] = 0.5 * gr;
    let w = if u.has_gyro {
        ds[(1, BG)] = -1.0;
        di[(1, 2)] = 1.0;
        u.gyro - x[BG]
    } else {
        ds[(1, SL)] = u.v_left / b;
        ds[(1, SR)] = -u.v_right / b;
        di[(1, 0)] = -gl / b;
        di[(1, 1)] = gr / b;
        ground.omega
    };
    let raw = -x[KB] * v.abs() * w;
    let beta = raw.clamp(-MAX_SIDE_SLIP_RAD, MAX_SIDE_SLIP_RAD);
    if raw.abs() < MAX_SIDE_SLIP_RAD {
        // β = −k·|v|·ω: ∂β = −k·(sgn v·ω·∂v + |v|·∂ω), and ∂β/∂k = −|v|·ω.
        let (a, c) = (-x[KB] * v.signum() * w, -x[KB] * v.abs());
        for j in 0..N {
            ds[(2, j)] = a * ds[(0, j)] + c * ds[(1, j)];
        }
        ds[(2, KB)] = -v.abs() * w;
        for j in 0..NU {
            di[(2, j)] = a * di[(0, j)] + c * di[(1, j)];
        }
    }
    Twist3 {
        v,
        w,
        beta,
        d_state: ds,
        d_input: di,
    }
}

/// Motion over `dt` from state `x` under input `u`: `(Δx, Δy, Δθ)` and its Jacobians with
/// respect to the state (3×N) and the input (3×NU). The displacement is the exact arc of
/// constant `(v, ω)` driven along `θ + β`.
pub fn motion(
    x: &State,
    u: &Input,
    dt: f64,
    b: f64,
) -> (SVector<f64, 3>, SMatrix<f64, 3, N>, SMatrix<f64, 3, NU>) {
    let t = twist(x, u, b);
    let a = arc(x[TH] + t.beta, t.v, t.w, dt);
    // Rows of ∂(Δx, Δy, Δθ)/∂(v, ω, β).
    let m = SMatrix::<f64, 3, 3>::new(
        a.dx_dv, a.dx_dw, -a.dy, //
        a.dy_dv, a.dy_dw, a.dx, //
        0.0, dt, 0.0,
    );
    let mut js = m * t.d_state;
    js[(0, TH)] += -a.dy;
    js[(1, TH)] += a.dx;
    let ji = m * t.d_input;
    (SVector::<f64, 3>::new(a.dx, a.dy, t.w * dt), js, ji)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(x: &State, u: &Input) -> SVector<f64, 3> {
        motion(x, u, u.dt, 0.6).0
    }

    /// Central differences of the model against the hand-derived Jacobians, with slip, side
    /// slip and each yaw source, on an arc and in the series branch.
    #[test]
    fn motion_jacobians_match_finite_differences() {
        let h = 1e-6;
        for &(vl, vr, has_gyro) in &[
            (0.9, 1.1, false),
            (1.0, 1.0001, false),
            (0.9, 1.1, true),
            (1.2, 0.7, true),
        ] {
            let x = State::from_column_slice(&[1.0, -2.0, 0.7, 0.05, 0.08, 0.04, 0.01]);
            let u = Input {
                v_left: vl,
                v_right: vr,
                gyro: 0.35,
                has_gyro,
                dt: 0.1,
            };
            let (_, js, ji) = motion(&x, &u, u.dt, 0.6);
            for j in 0..N {
                let (mut p, mut m) = (x, x);
                p[j] += h;
                m[j] -= h;
                let d = (step(&p, &u) - step(&m, &u)) / (2.0 * h);
                for r in 0..3 {
                    assert!(
                        (d[r] - js[(r, j)]).abs() < 1e-7,
                        "state {j} row {r}: {d} {js}"
                    );
                }
            }
            for j in 0..NU {
                let (mut p, mut m) = (u, u);
                match j {
                    0 => (p.v_left, m.v_left) = (vl + h, vl - h),
                    1 => (p.v_right, m.v_right) = (vr + h, vr - h),
                    _ => (p.gyro, m.gyro) = (u.gyro + h, u.gyro - h),
                }
                let d = (step(&x, &p) - step(&x, &m)) / (2.0 * h);
                for r in 0..3 {
                    assert!((d[r] - ji[(r, j)]).abs() < 1e-7, "input {j} row {r}");
                }
            }
        }
    }

    #[test]
    fn slip_scales_the_ground_twist() {
        // 10 % slip on both wheels: the ground moves at 0.9 of the wheel surface speed and
        // turns at 0.9 of the wheels' yaw rate; without k_β there is no side slip.
        let x = State::from_column_slice(&[0.0, 0.0, 0.0, 0.1, 0.1, 0.0, 0.0]);
        let u = Input {
            v_left: 0.9,
            v_right: 1.1,
            dt: 0.01,
            ..Input::default()
        };
        let t = twist(&x, &u, 0.5);
        assert!((t.v - 0.9).abs() < 1e-15 && (t.w - 0.36).abs() < 1e-15 && t.beta == 0.0);
    }
}
