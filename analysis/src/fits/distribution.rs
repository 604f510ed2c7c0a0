//! The distribution of the cross-track error: normal, or Student-t where the tails are heavy,
//! chosen by likelihood (AIC, which charges the t its extra parameter).
//!
//! - Normal, maximum likelihood: `μ = mean`, `σ = population std`,
//!   `ln L = −n/2·ln(2πσ²) − n/2`.
//! - Student-t with location `μ`, scale `s`, `ν` degrees of freedom: for fixed `ν` the EM
//!   iteration `w_i = (ν + 1)/(ν + z_i²)`, `z_i = (x_i − μ)/s`, `μ = Σw_i·x_i/Σw_i`,
//!   `s² = Σw_i(x_i − μ)²/n` converges to the maximum; `ν` is found by golden-section search on
//!   `ln ν ∈ [ln 0.5, ln 1000]`. `ln L = Σ[lnΓ((ν+1)/2) − lnΓ(ν/2) − ½ln(νπ) − ln s
//!   − (ν+1)/2·ln(1 + z_i²/ν)]`.
//! - `AIC = 2k − 2 ln L` with `k = 2` (normal) or 3 (t); the smaller wins.

use serde::Serialize;

/// The normal fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NormalFit {
    pub mean: f64,
    pub std: f64,
    pub log_likelihood: f64,
    pub aic: f64,
}

/// The Student-t fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StudentTFit {
    pub location: f64,
    pub scale: f64,
    pub dof: f64,
    pub log_likelihood: f64,
    pub aic: f64,
}

/// `fits.cross_track_distribution` in `summary.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Distribution {
    pub n: u64,
    pub normal: NormalFit,
    pub student_t: StudentTFit,
    /// `normal` or `student_t`.
    pub chosen: &'static str,
}

impl Distribution {
    /// The chosen density at `x`.
    pub fn density(&self, x: f64) -> f64 {
        if self.chosen == "normal" {
            let z = (x - self.normal.mean) / self.normal.std;
            (-0.5 * z * z).exp() / (self.normal.std * (2.0 * std::f64::consts::PI).sqrt())
        } else {
            let t = &self.student_t;
            let z = (x - t.location) / t.scale;
            (ln_gamma(0.5 * (t.dof + 1.0))
                - ln_gamma(0.5 * t.dof)
                - 0.5 * (t.dof * std::f64::consts::PI).ln()
                - t.scale.ln()
                - 0.5 * (t.dof + 1.0) * (z * z / t.dof).ln_1p())
            .exp()
        }
    }
}

/// `ln Γ(x)` for `x > 0` (Lanczos, g = 7, 9 terms; relative error below 1e−13).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

fn t_loglik(x: &[f64], mu: f64, s: f64, nu: f64) -> f64 {
    let n = x.len() as f64;
    let c = ln_gamma(0.5 * (nu + 1.0))
        - ln_gamma(0.5 * nu)
        - 0.5 * (nu * std::f64::consts::PI).ln()
        - s.ln();
    n * c
        - 0.5
            * (nu + 1.0)
            * x.iter()
                .map(|v| {
                    let z = (v - mu) / s;
                    (z * z / nu).ln_1p()
                })
                .sum::<f64>()
}

/// EM for location and scale at fixed `nu`, from `(mu, s)`.
///
/// One pass per iteration: with `d_i = x_i − μ` and `δ = Σw_i·d_i/Σw_i` (so `μ' = μ + δ`),
/// `Σw_i(x_i − μ')² = Σw_i·d_i² − δ²·Σw_i`, exactly; the sums are of deviations from the current
/// location, so nothing cancels when the location is far from zero.
fn t_em(x: &[f64], nu: f64, mut mu: f64, mut s: f64) -> (f64, f64) {
    let n = x.len() as f64;
    for _ in 0..60 {
        let [sw, swd, swdd] = weighted_sums(x, nu, mu, s);
        let delta = swd / sw;
        let mu_new = mu + delta;
        let s2 = (swdd - delta * delta * sw).max(0.0);
        let s_new = (s2 / n).sqrt().max(f64::MIN_POSITIVE);
        let done = delta.abs() <= 1e-12 * s && (s_new - s).abs() <= 1e-12 * s;
        mu = mu_new;
        s = s_new;
        if done {
            break;
        }
    }
    (mu, s)
}

/// `[Σw_i, Σw_i·d_i, Σw_i·d_i²]` with `d_i = x_i − μ`, `w_i = (ν + 1)/(ν + (d_i/s)²)`.
///
/// Summed in a fixed order whatever the machine: halves of long inputs on two threads, and
/// within each, four lanes (so the loop vectorises), added at the end.
fn weighted_sums(x: &[f64], nu: f64, mu: f64, s: f64) -> [f64; 3] {
    const SPLIT: usize = 1 << 16;
    if x.len() > SPLIT {
        let (a, b) = x.split_at(x.len() / 2);
        let (p, q) = rayon::join(
            || weighted_sums(a, nu, mu, s),
            || weighted_sums(b, nu, mu, s),
        );
        return [p[0] + q[0], p[1] + q[1], p[2] + q[2]];
    }
    let inv_s = 1.0 / s;
    let (mut sw, mut swd, mut swdd) = ([0.0f64; 4], [0.0f64; 4], [0.0f64; 4]);
    let lanes = x.chunks_exact(4);
    let tail = lanes.remainder();
    for c in lanes {
        for k in 0..4 {
            let d = c[k] - mu;
            let z = d * inv_s;
            let w = (nu + 1.0) / (nu + z * z);
            sw[k] += w;
            swd[k] += w * d;
            swdd[k] += w * d * d;
        }
    }
    for (k, &v) in tail.iter().enumerate() {
        let d = v - mu;
        let z = d * inv_s;
        let w = (nu + 1.0) / (nu + z * z);
        sw[k] += w;
        swd[k] += w * d;
        swdd[k] += w * d * d;
    }
    let total = |a: [f64; 4]| (a[0] + a[1]) + (a[2] + a[3]);
    [total(sw), total(swd), total(swdd)]
}

/// Fits both distributions to `x`; `None` with fewer than 3 samples or zero spread.
pub fn distribution(x: &[f64]) -> Option<Distribution> {
    let n = x.len();
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let mean = x.iter().sum::<f64>() / nf;
    let std = (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / nf).sqrt();
    if !(std > 0.0) || !std.is_finite() {
        return None;
    }
    let ll_n = -0.5 * nf * (2.0 * std::f64::consts::PI * std * std).ln() - 0.5 * nf;
    let normal = NormalFit {
        mean,
        std,
        log_likelihood: ll_n,
        aic: 4.0 - 2.0 * ll_n,
    };
    let eval = |lnu: f64| {
        let nu = lnu.exp();
        let (mu, s) = t_em(x, nu, mean, std);
        (t_loglik(x, mu, s, nu), mu, s, nu)
    };
    // Golden-section search for the maximum over ln ν.
    let (_, _, best) = super::golden::golden_min(
        |lnu| {
            let e = eval(lnu);
            (-e.0, e)
        },
        0.5f64.ln(),
        1000f64.ln(),
        30,
    );
    let student_t = StudentTFit {
        location: best.1,
        scale: best.2,
        dof: best.3,
        log_likelihood: best.0,
        aic: 6.0 - 2.0 * best.0,
    };
    Some(Distribution {
        n: n as u64,
        chosen: if student_t.aic < normal.aic {
            "student_t"
        } else {
            "normal"
        },
        normal,
        student_t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use furrow_control::rng::Rng;

    #[test]
    fn ln_gamma_matches_factorials() {
        // Γ(n) = (n − 1)!, Γ(1/2) = √π.
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
        assert!((ln_gamma(10.5) - 1_133_278.388_7_f64.ln()).abs() < 1e-9);
    }

    #[test]
    fn normal_data_choose_normal_and_t_data_choose_t() {
        // 20 000 N(0.1, 0.05²) draws: σ recovered to ~1 % (se of σ̂ is σ/√(2n) = 0.5 %).
        let mut rng = Rng::new(3);
        let x: Vec<f64> = (0..20_000).map(|_| 0.1 + 0.05 * rng.normal()).collect();
        let d = distribution(&x).unwrap();
        assert_eq!(d.chosen, "normal", "{d:?}");
        assert!((d.normal.std - 0.05).abs() < 0.0015 && (d.normal.mean - 0.1).abs() < 0.002);
        // t with 3 dof = z/√(χ²₃/3): heavy tails; the fit must pick the t and find ν ≈ 3.
        let y: Vec<f64> = (0..20_000)
            .map(|_| {
                let z = rng.normal();
                let c: f64 = (0..3).map(|_| rng.normal().powi(2)).sum();
                0.02 * z / (c / 3.0).sqrt()
            })
            .collect();
        let d = distribution(&y).unwrap();
        assert_eq!(d.chosen, "student_t", "{d:?}");
        assert!((d.student_t.dof - 3.0).abs() < 0.4, "{d:?}");
        assert!((d.student_t.scale - 0.02).abs() < 0.001, "{d:?}");
        assert!(distribution(&[1.0, 1.0, 1.0]).is_none());
    }

    #[test]
    fn one_pass_em_is_the_textbook_two_pass_em() {
        // The textbook iteration: weights, then μ' = Σw·x/Σw, then s'² = Σw(x − μ')²/n, with
        // the weights of the old (μ, s). On t draws 1000 m from zero with a 1 cm scale, where
        // a raw-moment pass would lose ~10 digits, the two agree to 1e-9 of the scale.
        fn two_pass(x: &[f64], nu: f64, mut mu: f64, mut s: f64) -> (f64, f64) {
            let n = x.len() as f64;
            for _ in 0..60 {
                let w: Vec<f64> = x
                    .iter()
                    .map(|v| (nu + 1.0) / (nu + ((v - mu) / s).powi(2)))
                    .collect();
                let sw: f64 = w.iter().sum();
                let mu_new = w.iter().zip(x).map(|(w, v)| w * v).sum::<f64>() / sw;
                let s2: f64 = w.iter().zip(x).map(|(w, v)| w * (v - mu_new).powi(2)).sum();
                (mu, s) = (mu_new, (s2 / n).sqrt());
            }
            (mu, s)
        }
        let mut rng = Rng::new(8);
        let mut draw = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|_| {
                    let c: f64 = (0..4).map(|_| rng.normal().powi(2)).sum();
                    1000.0 + 0.01 * rng.normal() / (c / 4.0).sqrt()
                })
                .collect()
        };
        // 5 003 samples: four lanes and a tail of 3; 150 001: split in halves on two threads.
        let (short, long) = (draw(5_003), draw(150_001));
        for (x, nu) in [(&short, 0.7), (&short, 4.0), (&short, 300.0), (&long, 4.0)] {
            let (m1, s1) = t_em(x, nu, 1000.003, 0.02);
            let (m2, s2) = two_pass(x, nu, 1000.003, 0.02);
            assert!(
                (m1 - m2).abs() < 1e-11 && (s1 - s2).abs() < 1e-11,
                "n {} ν {nu}: {m1} {s1} against {m2} {s2}",
                x.len()
            );
        }
    }
}
