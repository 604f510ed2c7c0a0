//! One control period of the simulated plant: the field robot of
//! `configs/field-circle-7m.toml` (motor lag, wheel limits, wet-ground slip, 4 substeps), and
//! the ideal plant of the paper (eq. 2, one exact step). `cargo bench -p furrow-hw-io --bench plant`.

use criterion::{criterion_group, criterion_main, Criterion};
use furrow_control::geometry::{Pose2, Twist};
use furrow_hw_io::from_config::plant_params;
use furrow_hw_io::plant::{DiffDrivePlant, PlantParams};
use std::hint::black_box;

fn plant(c: &mut Criterion) {
    let cfg_path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/field-circle-7m.toml"
    );
    let cfg = furrow_control::config::load(std::path::Path::new(cfg_path), &[]).unwrap();
    let start = Pose2 {
        x: 7.1,
        y: 0.0,
        theta: 1.66,
    };
    let cmd = Twist {
        v: 1.0,
        omega: 1.0 / 7.0,
    };
    let mut g = c.benchmark_group("plant step");
    for (name, params) in [
        ("field (lag, limits, slip, 4 substeps)", plant_params(&cfg)),
        ("ideal (eq. 2)", PlantParams::ideal(0.6, 0.2)),
    ] {
        let mut p = DiffDrivePlant::new(params, start).unwrap();
        // Steady state: the wheels have reached the commanded speeds.
        for _ in 0..200 {
            p.step(cmd, 0.01);
        }
        g.bench_function(name, |b| b.iter(|| p.step(black_box(cmd), black_box(0.01))));
    }
    g.finish();
}

criterion_group!(benches, plant);
criterion_main!(benches);
