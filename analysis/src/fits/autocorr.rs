//! Autocorrelation time of an evenly sampled error.
//!
//! `ρ_k = Σ_i (e_i − ē)(e_{i+k} − ē) / Σ_i (e_i − ē)²`. Two figures:
//! - `decorrelation_time_s`: the first lag where `ρ` falls below `1/e`, interpolated linearly
//!   between lags (for an AR(1)/Ornstein–Uhlenbeck error this is its time constant);
//! - `integrated_time_s = dt·(1 + 2·Σ_{k=1}^{K} ρ_k)` up to the first negative `ρ_K` (the initial
//!   positive sequence): the time between effectively independent samples, so the number of
//!   independent samples is `n·dt/integrated_time`.
//!
//! Lags are searched up to `min(n/2, 20 000)`. The lag sums are computed by FFT in blocks of
//! `B ≥ max lag + 1` samples: the circular cross-correlation (size `2B`) of a block with itself
//! and its successor, `IFFT(conj(FFT(block))·FFT(block + next))`, holds
//! `Σ_{i ∈ block} d_i·d_{i+k}` at lag `k < B` without wrap-around; the blocks' sums add up to
//! the lag sum, in `O(n log B)` and `O(B)` memory.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use serde::Serialize;

/// `fits.cross_track_autocorrelation` in `summary.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Autocorrelation {
    pub dt_s: f64,
    pub decorrelation_time_s: Option<f64>,
    pub integrated_time_s: f64,
    pub effective_samples: f64,
}

/// The autocorrelation time of `e` sampled every `dt` seconds; `None` without spread.
pub fn autocorrelation(e: &[f64], dt: f64) -> Option<Autocorrelation> {
    let n = e.len();
    if n < 4 || !(dt > 0.0) {
        return None;
    }
    let mean = e.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = e.iter().map(|v| v - mean).collect();
    let c0: f64 = d.iter().map(|v| v * v).sum();
    if !(c0 > 0.0) || !c0.is_finite() {
        return None;
    }
    let max_lag = (n / 2).min(20_000);
    let sums = lag_sums(&d, max_lag);
    let thresh = (-1.0f64).exp();
    let mut decor = None;
    let mut integ = 1.0;
    let mut integrating = true;
    let mut prev = 1.0;
    for (k, sum) in sums.iter().enumerate().skip(1) {
        let rho = sum / c0;
        if decor.is_none() && rho < thresh {
            let frac = (prev - thresh) / (prev - rho);
            decor = Some(((k - 1) as f64 + frac) * dt);
        }
        if integrating {
            if rho < 0.0 {
                integrating = false;
            } else {
                integ += 2.0 * rho;
            }
        }
        if decor.is_some() && !integrating {
            break;
        }
        prev = rho;
    }
    let integrated = integ * dt;
    Some(Autocorrelation {
        dt_s: dt,
        decorrelation_time_s: decor,
        integrated_time_s: integrated,
        effective_samples: n as f64 * dt / integrated,
    })
}

/// `Σ_i d_i·d_{i+k}` for `k = 0..=max_lag`, by blocks of FFTs (see the module's doc).
fn lag_sums(d: &[f64], max_lag: usize) -> Vec<f64> {
    let b = (max_lag + 1).next_power_of_two();
    let m = 2 * b;
    let mut planner = FftPlanner::<f64>::new();
    let (fwd, inv) = (planner.plan_fft_forward(m), planner.plan_fft_inverse(m));
    let zero = Complex::new(0.0, 0.0);
    let (mut a, mut c) = (vec![zero; m], vec![zero; m]);
    let mut sums = vec![0.0; max_lag + 1];
    for start in (0..d.len()).step_by(b) {
        let (end, next_end) = ((start + b).min(d.len()), (start + m).min(d.len()));
        a.fill(zero);
        c.fill(zero);
        for (x, &v) in a.iter_mut().zip(&d[start..end]) {
            x.re = v;
        }
        for (x, &v) in c.iter_mut().zip(&d[start..next_end]) {
            x.re = v;
        }
        fwd.process(&mut a);
        fwd.process(&mut c);
        for (x, y) in a.iter_mut().zip(&c) {
            *x = x.conj() * y;
        }
        inv.process(&mut a);
        // rustfft's inverse is unnormalised: a forward-inverse pair scales by m.
        for (s, x) in sums.iter_mut().zip(&a) {
            *s += x.re / m as f64;
        }
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;
    use furrow_control::rng::Rng;

    #[test]
    fn ar1_time_constant_is_recovered() {
        // e_k = a·e_{k−1} + w_k with a = exp(−dt/τ), τ = 0.5 s, dt = 0.01: ρ_k = a^k, so ρ
        // crosses 1/e at k = τ/dt = 50 lags (0.5 s); integrated time dt·(1 + a)/(1 − a) ≈ 1.0 s.
        let (dt, tau) = (0.01f64, 0.5f64);
        let a = (-dt / tau).exp();
        let mut rng = Rng::new(11);
        let mut e = vec![0.0f64; 200_000];
        for k in 1..e.len() {
            e[k] = a * e[k - 1] + rng.normal();
        }
        let r = autocorrelation(&e, dt).unwrap();
        let d = r.decorrelation_time_s.unwrap();
        assert!((d - 0.5).abs() < 0.05, "{r:?}");
        let expect = dt * (1.0 + a) / (1.0 - a);
        assert!(
            (r.integrated_time_s - expect).abs() < 0.15 * expect,
            "{r:?}"
        );
        assert!(autocorrelation(&[1.0; 10], dt).is_none());
    }

    #[test]
    fn lag_sums_are_the_direct_sums() {
        // Against `Σ_{i<n−k} d_i·d_{i+k}` summed directly, at lengths that end mid-block and
        // exactly on one, with a slow oscillation so the sums at long lags are not small.
        let mut rng = Rng::new(5);
        for n in [7usize, 64, 1000, 4099] {
            let d: Vec<f64> = (0..n)
                .map(|i| (i as f64 * 0.01).sin() + 0.3 * rng.normal())
                .collect();
            let max_lag = n / 2;
            let got = lag_sums(&d, max_lag);
            let scale: f64 = d.iter().map(|v| v * v).sum();
            for (k, g) in got.iter().enumerate() {
                let direct: f64 = d[..n - k].iter().zip(&d[k..]).map(|(a, b)| a * b).sum();
                assert!(
                    (g - direct).abs() < 1e-12 * scale,
                    "n {n} lag {k}: {g} against {direct}"
                );
            }
        }
    }
}
