//! Descriptive statistics of error samples and latencies, and the one percentile definition
//! every figure of Furrow uses (linear interpolation, numpy's default method).

use serde::{Deserialize, Serialize};

/// `{max, mean, rms, p95}` of the absolute values of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct AbsStats {
    #[serde(deserialize_with = "nan_if_null")]
    pub max: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub mean: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub rms: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub p95: f64,
}

/// Statistics of `|x|` over `xs`; all zero for an empty sample.
///
/// `p95` is the linearly interpolated percentile of numpy's default method: with the sorted
/// values `a` and `h = (n − 1)·0.95`, `a[⌊h⌋] + (h − ⌊h⌋)·(a[⌊h⌋+1] − a[⌊h⌋])`.
pub fn abs_stats(xs: &[f64]) -> AbsStats {
    if xs.is_empty() {
        return AbsStats::default();
    }
    let mut a: Vec<f64> = xs.iter().map(|x| x.abs()).collect();
    a.sort_by(f64::total_cmp);
    let n = a.len() as f64;
    let mean = a.iter().sum::<f64>() / n;
    let rms = (a.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    AbsStats {
        max: a[a.len() - 1],
        mean,
        rms,
        p95: percentile_sorted(&a, 0.95),
    }
}

/// Linear-interpolation percentile (numpy `method="linear"`) of sorted values, `q` in [0, 1].
pub fn percentile_sorted(a: &[f64], q: f64) -> f64 {
    match a.len() {
        0 => f64::NAN,
        1 => a[0],
        n => {
            let h = (n - 1) as f64 * q.clamp(0.0, 1.0);
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            a[lo] + (h - lo as f64) * (a[hi] - a[lo])
        }
    }
}

/// `{p50, p99, p999, max}` of a latency sample, in its unit; NaN for an empty sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    #[serde(deserialize_with = "nan_if_null")]
    pub p50: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub p99: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub p999: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub max: f64,
}

/// JSON has no NaN: serde_json writes it as `null`, read back here as NaN.
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl Percentiles {
    /// No sample: every percentile NaN.
    pub fn none() -> Self {
        Self::of(&mut [])
    }

    /// The percentiles of `xs` (sorted in place), by [`percentile_sorted`].
    ///
    /// ```
    /// let mut xs = vec![4.0, 1.0, 3.0, 2.0];
    /// let p = furrow_log::stats::Percentiles::of(&mut xs);
    /// assert_eq!(p.p50, 2.5); // numpy.percentile([1, 2, 3, 4], 50)
    /// assert_eq!(p.max, 4.0);
    /// ```
    pub fn of(xs: &mut [f64]) -> Self {
        xs.sort_by(f64::total_cmp);
        let q = |p: f64| percentile_sorted(xs, p);
        Percentiles {
            p50: q(0.5),
            p99: q(0.99),
            p999: q(0.999),
            max: xs.last().copied().unwrap_or(f64::NAN),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_numpy_by_hand() {
        // numpy.percentile([1, 2, 3, 4, 10], 95) = 4 + 0.8·(10 − 4) = 8.8 (h = 4·0.95 = 3.8).
        let s = abs_stats(&[1.0, -2.0, 3.0, 4.0, -10.0]);
        assert!((s.p95 - 8.8).abs() < 1e-12);
        assert_eq!(s.max, 10.0);
        assert!((s.mean - 4.0).abs() < 1e-12);
        // rms = sqrt((1 + 4 + 9 + 16 + 100)/5) = sqrt(26).
        assert!((s.rms - 26f64.sqrt()).abs() < 1e-12);
        assert_eq!(abs_stats(&[]).max, 0.0);
        assert_eq!(percentile_sorted(&[3.0], 0.95), 3.0);
    }
}
