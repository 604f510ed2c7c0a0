//! Percentiles and a lateness histogram of latency samples (nanoseconds in, microseconds out).

use furrow_log::stats::percentile_sorted;
use serde::{Deserialize, Serialize};

/// Order statistics of one set of samples, in microseconds. Percentiles are Furrow's one
/// definition (`furrow_log::stats::percentile_sorted`, linear interpolation), the same as the
/// run summary's; `p50 <= p90 <= p99 <= p999 <= max` always holds.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct Stats {
    pub count: u64,
    pub min_us: f64,
    pub mean_us: f64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

impl Stats {
    /// Sorts `ns` in place. `None` when there are no samples.
    pub fn of_ns(ns: &mut [u64]) -> Option<Stats> {
        if ns.is_empty() {
            return None;
        }
        ns.sort_unstable();
        let us = |v: u64| v as f64 * 1e-3;
        let sorted_us: Vec<f64> = ns.iter().map(|&v| us(v)).collect();
        let q = |p: f64| percentile_sorted(&sorted_us, p);
        let sum: u128 = ns.iter().map(|&v| v as u128).sum();
        Some(Stats {
            count: ns.len() as u64,
            min_us: us(ns[0]),
            mean_us: sum as f64 / ns.len() as f64 * 1e-3,
            p50_us: q(0.5),
            p90_us: q(0.9),
            p99_us: q(0.99),
            p999_us: q(0.999),
            max_us: us(*ns.last().unwrap_or(&0)),
        })
    }

    /// The percentiles in table order: p50, p90, p99, p99.9, max.
    pub fn row(&self) -> [f64; 5] {
        [
            self.p50_us,
            self.p90_us,
            self.p99_us,
            self.p999_us,
            self.max_us,
        ]
    }
}

/// Upper bounds (µs) of the histogram's buckets; the last bucket is everything above.
pub const BUCKETS_US: [f64; 12] = [
    1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0,
];

/// One histogram bucket: samples in (previous bound, `le_us`]; `le_us` is None for the rest.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Bucket {
    pub le_us: Option<f64>,
    pub count: u64,
}

/// Counts per bucket of [`BUCKETS_US`], log-spaced so wake-up tails stay visible.
pub fn histogram(ns: &[u64]) -> Vec<Bucket> {
    let mut counts = vec![0u64; BUCKETS_US.len() + 1];
    for &v in ns {
        let us = v as f64 * 1e-3;
        let i = BUCKETS_US
            .iter()
            .position(|&b| us <= b)
            .unwrap_or(BUCKETS_US.len());
        counts[i] += 1;
    }
    counts
        .into_iter()
        .enumerate()
        .map(|(i, count)| Bucket {
            le_us: BUCKETS_US.get(i).copied(),
            count,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_percentiles_on_one_to_thousand() {
        // Samples 1..=1000 µs: numpy.percentile(range(1, 1001), [50, 90, 99, 99.9]) is
        // 500.5, 900.1, 990.01, 999.001 (h = 999·q between ranks ⌊h⌋ and ⌊h⌋ + 1).
        let mut ns: Vec<u64> = (1..=1000u64).rev().map(|v| v * 1000).collect();
        let s = Stats::of_ns(&mut ns).unwrap();
        let want = [500.5, 900.1, 990.01, 999.001, 1000.0];
        for (got, want) in s.row().iter().zip(want) {
            assert!((got - want).abs() < 1e-9, "{:?} vs {want:?}", s.row());
        }
        assert_eq!((s.min_us, s.mean_us, s.count), (1.0, 500.5, 1000));
    }

    #[test]
    fn histogram_counts_every_sample_once() {
        let h = histogram(&[500, 1000, 1001, 7_000_000]);
        assert_eq!(h[0].count, 2); // ≤ 1 µs, bounds inclusive
        assert_eq!(h[1].count, 1);
        assert_eq!(h.last().unwrap().count, 1);
        assert_eq!(h.iter().map(|b| b.count).sum::<u64>(), 4);
    }
}
