//! The receiver's position noise and latency, from the fixes alone.
//!
//! **Noise.** Over a few fixes the track is smooth: for every fix with two neighbours of the
//! same quality on each side (no gap longer than 1.5 fix periods), a quadratic in time is fitted
//! to the five east and the five north positions, and the centre fix's residual `r` is scaled
//! by its leverage, `z = r/√(1 − h)` (`h` the centre's hat value, 0.486 for equally spaced
//! fixes), so that `E[z²] = σ²` for independent noise of σ per axis. Over five fixes at 5 Hz a
//! steady line or turn is a quadratic to far below a millimetre; the windows across a
//! curvature jump (a 1.2 m/s robot entering a 7 m turn) miss by a millimetre or two, few enough
//! to add nothing measurable to a centimetre of noise. Outliers are trimmed (|z| beyond 4
//! robust σ, the robust σ being 1.4826 × the median |z|). Then
//! `σ̂ = √mean(z²)`. Neighbouring residuals share fixes, so the standard error comes from batch
//! means: `z²` in consecutive batches of [`BATCH`], `se(mean z²) = sd(batch means)/√batches`,
//! `se(σ̂) = se(mean z²)/(2σ̂)`. Only fixes of the run's most frequent quality are used (the
//! noise of a float or DGPS spell is not that of RTK fixed).
//!
//! **Latency.** A fix is stamped with its epoch (`valid_ns`) and published when it reaches the
//! stack (`publish_ns`); the delivery delay `publish − valid` is the receiver's latency rounded
//! up to the next period of whatever polls it. The estimate is the median delay, its standard
//! error that of a uniform rounding over one control period, `dt/√12`.

use super::estimate::Estimate;
use crate::error::Error;
use serde::Serialize;

/// Residuals per batch for the standard error.
pub const BATCH: usize = 20;

/// The fixes the fits use (times in s from the first fix).
#[derive(Debug, Clone, Default)]
pub struct Fixes {
    pub t: Vec<f64>,
    pub east: Vec<f64>,
    pub north: Vec<f64>,
    pub quality: Vec<u32>,
    pub reported_sigma: Vec<f64>,
    /// `publish_ns − valid_ns` (s).
    pub delay: Vec<f64>,
}

/// `gnss` of the identification.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gnss {
    /// The quality (NMEA GGA code) whose fixes were used.
    pub quality: u32,
    /// Per-axis noise σ (m).
    pub noise_sigma_m: Estimate,
    /// Mean σ the receiver reported for those fixes (m), for comparison.
    pub reported_sigma_m: f64,
    /// Delivery latency (s).
    pub latency_s: Estimate,
}

/// Fits noise and latency; `dt` is the control period (s).
pub fn gnss(f: &Fixes, dt: f64) -> Result<Gnss, Error> {
    let quality = mode(f.quality.iter().copied().filter(|&q| q > 0))
        .ok_or_else(|| Error::Fit("GNSS: the log has no fix with a position".into()))?;
    let idx: Vec<usize> = (0..f.t.len())
        .filter(|&i| f.quality[i] == quality)
        .collect();
    let mut gaps: Vec<f64> = idx.windows(2).map(|w| f.t[w[1]] - f.t[w[0]]).collect();
    gaps.sort_by(f64::total_cmp);
    let period = gaps.get(gaps.len() / 2).copied().unwrap_or(0.0);
    let mut z = Vec::new();
    for c in 2..idx.len().saturating_sub(2) {
        let w = &idx[c - 2..=c + 2];
        if w.windows(2).any(|p| f.t[p[1]] - f.t[p[0]] > 1.5 * period) {
            continue;
        }
        let ts: Vec<f64> = w.iter().map(|&i| f.t[i] - f.t[idx[c]]).collect();
        for axis in [&f.east, &f.north] {
            let ys: Vec<f64> = w.iter().map(|&i| axis[i]).collect();
            if let Some(v) = centre_residual(&ts, &ys) {
                z.push(v);
            }
        }
    }
    if z.len() < 2 * BATCH {
        return Err(Error::Fit(format!(
            "GNSS noise: {} residuals from runs of five fixes of quality {quality}, need {}",
            z.len(),
            2 * BATCH
        )));
    }
    let mut abs: Vec<f64> = z.iter().map(|v| v.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let robust = 1.4826 * abs[abs.len() / 2];
    let z2: Vec<f64> = z
        .iter()
        .filter(|v| v.abs() <= 4.0 * robust)
        .map(|v| v * v)
        .collect();
    if z2.len() < 2 * BATCH {
        return Err(Error::Fit(format!(
            "GNSS noise: {} residuals left after trimming outliers, need {}",
            z2.len(),
            2 * BATCH
        )));
    }
    let mean = z2.iter().sum::<f64>() / z2.len() as f64;
    let sigma = mean.sqrt();
    let batches: Vec<f64> = z2
        .chunks_exact(BATCH)
        .map(|b| b.iter().sum::<f64>() / BATCH as f64)
        .collect();
    let nb = batches.len() as f64;
    let bm = batches.iter().sum::<f64>() / nb;
    let sd = (batches.iter().map(|b| (b - bm).powi(2)).sum::<f64>() / (nb - 1.0)).sqrt();
    let se = if sigma > 0.0 {
        sd / nb.sqrt() / (2.0 * sigma)
    } else {
        0.0
    };
    let mut delays: Vec<f64> = idx.iter().map(|&i| f.delay[i]).collect();
    delays.sort_by(f64::total_cmp);
    let reported = idx.iter().map(|&i| f.reported_sigma[i]).sum::<f64>() / idx.len() as f64;
    Ok(Gnss {
        quality,
        noise_sigma_m: Estimate::new(sigma, se, z2.len()),
        reported_sigma_m: reported,
        latency_s: Estimate::new(delays[delays.len() / 2], dt / 12f64.sqrt(), delays.len()),
    })
}

/// The most frequent value.
fn mode(values: impl Iterator<Item = u32>) -> Option<u32> {
    let mut counts = std::collections::BTreeMap::new();
    for v in values {
        *counts.entry(v).or_insert(0usize) += 1;
    }
    counts
        .into_iter()
        .max_by_key(|&(q, n)| (n, q))
        .map(|(q, _)| q)
}

/// The residual of the point at `t = 0` from the least-squares quadratic through `(t, y)`,
/// divided by `√(1 − h)`; `None` for a degenerate design.
fn centre_residual(t: &[f64], y: &[f64]) -> Option<f64> {
    // Normal equations of [1, t, t²] (3×3, symmetric), solved by Cramer's rule: five points
    // within a second keep them well conditioned.
    let s = |p: i32| t.iter().map(|v| v.powi(p)).sum::<f64>();
    let sy = |p: i32| t.iter().zip(y).map(|(v, w)| v.powi(p) * w).sum::<f64>();
    let m = [[s(0), s(1), s(2)], [s(1), s(2), s(3)], [s(2), s(3), s(4)]];
    let det = det3(&m);
    if !(det.abs() > 1e-12) {
        return None;
    }
    let rhs = [sy(0), sy(1), sy(2)];
    let mut m0 = m;
    for (row, r) in m0.iter_mut().zip(rhs) {
        row[0] = r;
    }
    let c0 = det3(&m0) / det;
    // Hat value of the point at t = 0: row [1, 0, 0], so h = (MᵀM)⁻¹₀₀ = cofactor₀₀/det.
    let h = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    let yc = t.iter().position(|v| *v == 0.0).map(|i| y[i])?;
    (h < 1.0).then(|| (yc - c0) / (1.0 - h).sqrt())
}

fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Five equally spaced points: the centre's hat value of a quadratic is 34/70 (closed form
    /// from the normal equations with Σt² = 10, Σt⁴ = 34).
    #[test]
    fn the_centre_leverage_of_five_equally_spaced_points_is_34_over_70() {
        let t = [-2.0, -1.0, 0.0, 1.0, 2.0];
        // A quadratic plus a spike at the centre: the fit takes 34/70 of it, the residual is
        // the rest, and the scaled residual is 1·(1 − h)/√(1 − h) = √(1 − h).
        let y: Vec<f64> = t
            .iter()
            .map(|v: &f64| 1.0 + 2.0 * v - 0.5 * v * v + if *v == 0.0 { 1.0 } else { 0.0 })
            .collect();
        let z = centre_residual(&t, &y).unwrap();
        assert!((z - (1.0 - 34.0 / 70.0f64).sqrt()).abs() < 1e-12, "{z}");
    }
}
