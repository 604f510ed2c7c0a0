//! Messages per second from an MCAP log to metrics and fits, on a one-hour, 100 Hz log.
//!
//! The log is written once by this bench (zstd chunks, the mcap crate's default chunk size)
//! with the message mix of `furrow sim`: `/pose`, `/pose/truth`, `/reference`, `/command`,
//! `/wheels`, `/tracking_error` at 100 Hz and `/gps` at 5 Hz — 2.18 million messages — for a
//! robot circling a 7 m circle with a slowly oscillating offset. Measured: `analyze` (read and
//! decode every channel into polars tables, align, metrics, fits) and `read_log` alone.
//!
//! `cargo bench -p furrow-analysis --bench log_to_metrics` (release profile, as always).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use furrow_analysis::read::{read_log, ReadOptions};
use furrow_analysis::report::analyze::{analyze, AnalysisOptions};
use std::path::{Path, PathBuf};

#[path = "../tests/support/circle_log.rs"]
mod circle_log;

const STEPS: u64 = 360_000;

/// Writes the one-hour log (once per bench run) and returns its path and message count.
fn hour_log() -> (PathBuf, u64) {
    let dir = std::env::temp_dir().join("furrow-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hour-100hz.mcap");
    let n = circle_log::write(&path, "bench", STEPS, false);
    (path, n)
}

fn bench(c: &mut Criterion) {
    let (path, n) = hour_log();
    let size = std::fs::metadata(&path).unwrap().len();
    eprintln!(
        "log: {} messages, {:.1} MB, {}",
        n,
        size as f64 / 1e6,
        path.display()
    );
    let mut g = c.benchmark_group("one_hour_100hz");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n));
    g.bench_function("read_log", |b| {
        b.iter(|| read_log(Path::new(&path), &ReadOptions::default()).unwrap())
    });
    g.bench_function("analyze (read, metrics, fits)", |b| {
        b.iter(|| analyze(&path, &AnalysisOptions::default(), None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
