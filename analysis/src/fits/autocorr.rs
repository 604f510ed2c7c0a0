//! Autocorrelation time of an evenly sampled error.
//!
//! `ρ_k = Σ_i (e_i − ē)(e_{i+k} − ē) / Σ_i (e_i − ē)²`. Two figures:
//! - `decorrelation_time_s`: the first lag where `ρ` falls below `1/e`, interpolated linearly
//!   between lags (for an AR(1)/Ornstein–Uhlenbeck error this is its time constant);
//! - `integrated_time_s = dt·(1 + 2·Σ_{k=1}^{K} ρ_k)` up to the first negative `ρ_K` (the initial
//!   positive sequence): the time between effectively independent samples, so the number of
//!   independent samples is `n·dt/integrated_time`.
//!
//! Lags are searched up to `min(n/2, 20 000)`.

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
    let thresh = (-1.0f64).exp();
    let mut decor = None;
    let mut integ = 1.0;
    let mut integrating = true;
    let mut prev = 1.0;
    for k in 1..=max_lag {
        let rho = d[..n - k]
            .iter()
            .zip(&d[k..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / c0;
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
}
