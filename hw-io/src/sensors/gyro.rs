//! Yaw-rate gyro model, sampled with the wheel encoders.
//!
//! Each sample `k`, taken `Δt_k` after the previous one:
//!
//! ```text
//! b_k = b_{k−1} + q·√Δt_k·w_k          b_0 = bias_radps       (random walk, q = bias walk)
//! g_k = ω̄_k + b_k + σ·n_k              w, n ~ N(0, 1) independent
//! ```
//!
//! with `ω̄_k` the true yaw rate averaged over the sample interval, `wrap(θ_k − θ_{k−1})/Δt_k`
//! (a MEMS rate gyro integrates between reads; the first sample, with no interval, takes the
//! instantaneous rate). Draws are per sample in fixed order, `n` then `w` (both even when σ or
//! q is 0), from the gyro's own generator, so enabling the gyro changes no other sensor's
//! stream.

use crate::error::Error;
use furrow_control::angle::wrap;
use furrow_control::config::GyroConfig;
use furrow_control::rng::Rng;

/// Mixed into the run's seed for the gyro's own generator ("gyro").
pub const SEED_SALT: u64 = 0x6779_726f;

/// The simulated gyro.
///
/// ```
/// use furrow_control::config::GyroConfig;
/// use furrow_hw_io::sensors::gyro::Gyro;
/// let cfg = GyroConfig { enabled: true, bias_radps: 0.01, ..Default::default() };
/// let mut g = Gyro::new(&cfg, 7).unwrap();
/// // No noise: the mean rate over the interval plus the bias.
/// assert!((g.sample(0.0, 0.0, 0.5) - 0.51).abs() < 1e-15);
/// assert!((g.sample(0.1, 0.05, 0.5) - 0.51).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Gyro {
    sigma: f64,
    walk: f64,
    bias: f64,
    rng: Rng,
    /// Time and heading of the previous sample.
    last: Option<(f64, f64)>,
}

impl Gyro {
    /// The gyro of `cfg` (whether enabled is the caller's business), seeded from the run's
    /// seed.
    pub fn new(cfg: &GyroConfig, seed: u64) -> Result<Self, Error> {
        cfg.validate()?;
        Ok(Gyro {
            sigma: cfg.noise_sigma_radps,
            walk: cfg.bias_walk_radps_per_sqrt_s,
            bias: cfg.bias_radps,
            rng: Rng::new(seed ^ SEED_SALT),
            last: None,
        })
    }

    /// The reading at time `t` (s) with the true heading `theta` (rad) and yaw rate `omega`
    /// (rad/s, used for the first sample or a zero interval). Does not allocate.
    pub fn sample(&mut self, t: f64, theta: f64, omega: f64) -> f64 {
        let n = self.rng.normal();
        let w = self.rng.normal();
        let (rate, dt) = match self.last {
            Some((t0, th0)) if t > t0 => (wrap(theta - th0) / (t - t0), t - t0),
            _ => (omega, 0.0),
        };
        self.last = Some((t, theta));
        self.bias += self.walk * dt.sqrt() * w;
        rate + self.bias + self.sigma * n
    }

    /// The bias now (rad/s).
    pub fn bias(&self) -> f64 {
        self.bias
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gyro(sigma: f64, bias: f64, walk: f64) -> Gyro {
        let cfg = GyroConfig {
            enabled: true,
            noise_sigma_radps: sigma,
            bias_radps: bias,
            bias_walk_radps_per_sqrt_s: walk,
        };
        Gyro::new(&cfg, 11).unwrap()
    }

    #[test]
    fn error_has_the_bias_as_mean_and_sigma_as_std() {
        // A robot turning at 0.3 rad/s sampled at 100 Hz. With n samples of N(b, σ²) the mean
        // is within 4σ/√n of b and the sample std within 4σ/√(2n) of σ (4 standard errors).
        let (sigma, bias, n) = (0.02, 0.005, 40_000usize);
        let mut g = gyro(sigma, bias, 0.0);
        let omega = 0.3;
        let e: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                g.sample(t, wrap(omega * t), omega) - omega
            })
            .collect();
        let mean = e.iter().sum::<f64>() / n as f64;
        let std = (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        let nf = n as f64;
        assert!((mean - bias).abs() < 4.0 * sigma / nf.sqrt(), "mean {mean}");
        assert!(
            (std - sigma).abs() < 4.0 * sigma / (2.0 * nf).sqrt(),
            "std {std}"
        );
    }

    #[test]
    fn the_bias_walks_with_variance_q_squared_t() {
        // After T s the bias is b0 + N(0, q²·T); over many seeds its spread is q·√T
        // (within 4 standard errors of a std, 4/√(2m) relative, for m seeds).
        let (q, t_end, m) = (0.01, 25.0_f64, 400);
        let finals: Vec<f64> = (0..m)
            .map(|seed| {
                let cfg = GyroConfig {
                    enabled: true,
                    bias_walk_radps_per_sqrt_s: q,
                    ..Default::default()
                };
                let mut g = Gyro::new(&cfg, seed).unwrap();
                for k in 0..=2500 {
                    g.sample(k as f64 * 0.01, 0.0, 0.0);
                }
                g.bias()
            })
            .collect();
        let spread = (finals.iter().map(|b| b * b).sum::<f64>() / m as f64).sqrt();
        let want = q * t_end.sqrt();
        assert!(
            (spread / want - 1.0).abs() < 4.0 / (2.0 * m as f64).sqrt(),
            "{spread} vs {want}"
        );
    }

    #[test]
    fn bad_parameters_are_refused() {
        let cfg = GyroConfig {
            noise_sigma_radps: -1.0,
            ..Default::default()
        };
        assert_eq!(
            Gyro::new(&cfg, 0).unwrap_err().to_string(),
            "gyro.noise_sigma_radps must be >= 0, got -1"
        );
    }
}
