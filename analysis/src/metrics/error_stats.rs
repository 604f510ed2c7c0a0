//! Descriptive statistics of a signed error sample.

use furrow_log::stats::percentile_sorted;
use serde::Serialize;

/// Statistics of a signed error `e` over `n` samples:
///
/// - `bias = Σe/n` (signed mean), `std = √(Σ(e − bias)²/n)` (population, ddof = 0),
///   `rms = √(Σe²/n)` (so `rms² = bias² + std²`);
/// - `p50`, `p95` of `|e|` by linear interpolation (numpy's default), `max` of `|e|`.
///
/// All zero (and `n = 0`) for an empty sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct ErrorStats {
    pub n: u64,
    pub bias: f64,
    pub std: f64,
    pub rms: f64,
    pub p50_abs: f64,
    pub p95_abs: f64,
    pub max_abs: f64,
}

impl ErrorStats {
    /// The statistics of `e`.
    pub fn of(e: &[f64]) -> ErrorStats {
        if e.is_empty() {
            return ErrorStats::default();
        }
        let n = e.len() as f64;
        let bias = e.iter().sum::<f64>() / n;
        let var = e.iter().map(|x| (x - bias) * (x - bias)).sum::<f64>() / n;
        let rms = (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        let mut a: Vec<f64> = e.iter().map(|x| x.abs()).collect();
        a.sort_by(f64::total_cmp);
        ErrorStats {
            n: e.len() as u64,
            bias,
            std: var.sqrt(),
            rms,
            p50_abs: percentile_sorted(&a, 0.5),
            p95_abs: percentile_sorted(&a, 0.95),
            max_abs: a[a.len() - 1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_hand_computation() {
        // e = [1, -1, 3]: bias 1, std √((0 + 4 + 4)/3) = √(8/3), rms √(11/3);
        // |e| sorted [1, 1, 3]: p50 = 1, p95: h = 2·0.95 = 1.9 → 1 + 0.9·2 = 2.8.
        let s = ErrorStats::of(&[1.0, -1.0, 3.0]);
        assert_eq!(s.n, 3);
        assert!((s.bias - 1.0).abs() < 1e-15);
        assert!((s.std - (8.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.rms - (11.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.p50_abs - 1.0).abs() < 1e-15 && (s.p95_abs - 2.8).abs() < 1e-12);
        assert_eq!(s.max_abs, 3.0);
        assert!((s.rms * s.rms - s.bias * s.bias - s.std * s.std).abs() < 1e-12);
        assert_eq!(ErrorStats::of(&[]), ErrorStats::default());
    }
}
