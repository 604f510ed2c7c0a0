//! The control loop's pure parts perform no heap allocation once constructed: controller step
//! (all five laws), reference sample (every path kind and timing), actuator limits, estimator
//! predict/correct, plant step and sensor ticks, over 10 000 iterations. A counting global
//! allocator counts allocations made on this test's thread only.

use furrow_control::config::ControllerKind;
use furrow_control::controller::{ControlInput, Controller};
use furrow_control::estimator::GpsOdometry;
use furrow_control::geometry::{Pose2, Twist};
use furrow_control::kinematics::tracking_error;
use furrow_control::reference::{build_generator, cross_track};
use furrow_control::rng::Rng;
use furrow_control::Scenario;
use furrow_hw_io::from_config::plant_params;
use furrow_hw_io::plant::DiffDrivePlant;
use furrow_hw_io::sensors::encoder::{EncoderParams, Encoders};
use furrow_hw_io::sensors::gps::{GpsParams, GpsSensor};

#[path = "../../tests/support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{count_allocations, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

const SCENARIOS: [&str; 5] = [
    "paper-circle.toml",
    "paper-sine.toml",
    "field-circle-7m.toml",
    "row-offset.toml",
    "field-rows.toml",
];

#[test]
fn the_allocator_counts() {
    // Guard against a counter that never counts: a Vec push must register.
    let n = count_allocations(|| drop(std::hint::black_box(vec![1u8; 16])));
    assert!(n >= 1);
}

#[test]
fn control_loop_iterations_do_not_allocate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    for file in SCENARIOS {
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        for kind in [
            ControllerKind::Xue2018,
            ControllerKind::Smc,
            ControllerKind::SmcAdaptive,
            ControllerKind::Kanayama,
            ControllerKind::PurePursuit,
            ControllerKind::Stanley,
        ] {
            let set = vec![format!("controller.kind={}", kind.name())];
            let scenario = Scenario::from_str(&text, file, &dir, &set).unwrap();
            let cfg = &scenario.config;
            let dt = cfg.sim.control_period_s;
            let start = Pose2 {
                x: cfg.start.x_m,
                y: cfg.start.y_m,
                theta: cfg.start.theta_deg.to_radians(),
            };
            let mut plant = DiffDrivePlant::new(plant_params(cfg), start).unwrap();
            let mut gps = GpsSensor::new(GpsParams {
                rate_hz: 5.0,
                noise_sigma_m: 0.01,
                latency_s: 0.05,
                dropout_rate_per_min: 1.0,
                dropout_duration_s: 1.0,
            })
            .unwrap();
            let mut enc = Encoders::new(
                EncoderParams {
                    rate_hz: 1.0 / dt,
                    ticks_per_rev: 4096,
                },
                cfg.robot.wheel_radius_m,
            )
            .unwrap();
            let mut est = GpsOdometry::new(start, cfg.robot.track_width_m, 0.5, 0.2);
            let mut rng = Rng::new(1);
            let mut gen = build_generator(&cfg.reference, scenario.path.clone()).unwrap();
            let mut ctl = scenario.law.clone();
            let limits = scenario.limits;
            let mut prev = Twist::default();
            let n = count_allocations(|| {
                for k in 0..10_000u64 {
                    let t = k as f64 * dt;
                    if let Some(w) = enc.tick(t, plant.wheel_angles()) {
                        est.predict(t, w.left_speed_mps, w.right_speed_mps, dt);
                    }
                    if let Some(f) = gps.tick(t, plant.pose(), &mut rng) {
                        est.correct(f.valid_t, f.east, f.north);
                    }
                    let pose = plant.pose();
                    let r = gen.sample(t, pose);
                    let e = tracking_error(pose, r.pose);
                    let s = gen.robot_s();
                    let path = gen.path();
                    let input = ControlInput {
                        pose,
                        reference: r,
                        error: e,
                        path,
                        path_s: s,
                        cross_track: cross_track(path, pose.x, pose.y, s),
                        dt,
                        track_width: limits.track_width,
                        slip: Default::default(),
                    };
                    let req = ctl.step(&input);
                    let (cmd, _) = limits.apply(req, prev, dt);
                    prev = cmd;
                    plant.step(cmd, dt);
                }
            });
            assert_eq!(
                n,
                0,
                "{file} with {}: {n} allocations in 10 000 iterations",
                kind.name()
            );
        }
    }
}
