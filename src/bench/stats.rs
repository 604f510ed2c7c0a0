//! Percentiles and a lateness histogram of latency samples (nanoseconds in, microseconds out).

use serde::{Deserialize, Serialize};

/// Order statistics of one set of samples, in microseconds. Percentiles are nearest-rank (a
/// value that was measured), so `p50 <= p90 <= p99 <= p999 <= max` always holds.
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

/// Nearest-rank percentile `q` in [0, 1] of sorted samples.
fn rank(sorted: &[u64], q: f64) -> u64 {
    let n = sorted.len();
    let i = ((q * n as f64).ceil() as usize).clamp(1, n) - 1;
    sorted[i]
}

impl Stats {
    /// Sorts `ns` in place. `None` when there are no samples.
    pub fn of_ns(ns: &mut [u64]) -> Option<Stats> {
        if ns.is_empty() {
            return None;
        }
        ns.sort_unstable();
        let us = |v: u64| v as f64 * 1e-3;
        let sum: u128 = ns.iter().map(|&v| v as u128).sum();
        Some(Stats {
            count: ns.len() as u64,
            min_us: us(ns[0]),
            mean_us: sum as f64 / ns.len() as f64 * 1e-3,
            p50_us: us(rank(ns, 0.5)),
            p90_us: us(rank(ns, 0.9)),
            p99_us: us(rank(ns, 0.99)),
            p999_us: us(rank(ns, 0.999)),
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
    fn nearest_rank_on_one_to_thousand() {
        // Samples 1..=1000 µs: the q-th percentile by nearest rank is sample ceil(q·1000).
        let mut ns: Vec<u64> = (1..=1000u64).rev().map(|v| v * 1000).collect();
        let s = Stats::of_ns(&mut ns).unwrap();
        assert_eq!(s.row(), [500.0, 900.0, 990.0, 999.0, 1000.0]);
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
