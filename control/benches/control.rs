//! The hot pure functions of one control period: the tracking error (eq. 5), each controller's
//! step, the actuator limits, and the EKF's predict and GPS update.
//!
//! Inputs are those of the field scenario (`configs/field-circle-7m.toml`: a 7 m circle at
//! 1 m/s, 0.6 m track, 2 m/s and 2 m/s² per wheel) a little off the path, so every branch a
//! running robot takes is taken. `cargo bench -p furrow-runtime --bench control`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use furrow_control::controller::{
    ControlInput, Controller, Kanayama, PurePursuit, Smc, Stanley, Switching, Xue2018,
};
use furrow_control::estimator::ekf::{Ekf, EkfParams};
use furrow_control::geometry::{Pose2, RefPoint, Twist};
use furrow_control::kinematics::{tracking_error, Limits};
use furrow_control::reference::circle::Circle;
use furrow_control::reference::Path;
use std::hint::black_box;

const R: f64 = 7.0;

fn robot() -> Pose2 {
    Pose2 {
        x: 7.1,
        y: 0.2,
        theta: 1.65,
    }
}

fn reference() -> RefPoint {
    RefPoint {
        pose: Pose2 {
            x: R,
            y: 0.0,
            theta: std::f64::consts::FRAC_PI_2,
        },
        v: 1.0,
        omega: 1.0 / R,
        s: 0.0,
        curvature: 1.0 / R,
    }
}

fn error_transform(c: &mut Criterion) {
    c.bench_function("tracking_error (eq. 5)", |b| {
        b.iter(|| tracking_error(black_box(robot()), black_box(reference().pose)))
    });
}

fn controllers(c: &mut Criterion) {
    let path = Circle::new(0.0, 0.0, R, 0.0, true).unwrap();
    let pose = robot();
    let r = reference();
    let s = path.project(pose.x, pose.y, Some(0.0));
    let input = ControlInput {
        pose,
        reference: r,
        error: tracking_error(pose, r.pose),
        path: &path,
        path_s: s,
        cross_track: furrow_control::reference::cross_track(&path, pose.x, pose.y, s),
        dt: 0.01,
        track_width: 0.6,
        slip: Default::default(),
    };
    let sat = Switching::Saturation { phi: 1.0 };
    let mut g = c.benchmark_group("controller step");
    let mut bench = |name: &str, ctl: &mut dyn Controller| {
        g.bench_function(name, |b| b.iter(|| ctl.step(black_box(&input))));
    };
    bench(
        "xue2018",
        &mut Xue2018 {
            k1: 50.0,
            k2: 1.0,
            k3: 50.0,
            switching: sat,
        },
    );
    bench(
        "smc",
        &mut Smc {
            k1: 0.5,
            k2: 2.0,
            k3: 2.0,
            c: 2.0,
            switching: Switching::Saturation { phi: 0.1 },
        },
    );
    bench(
        "kanayama",
        &mut Kanayama {
            kx: 1.0,
            ky: 4.0,
            ktheta: 4.0,
        },
    );
    bench(
        "pure_pursuit",
        &mut PurePursuit {
            lookahead_min_m: 0.5,
            lookahead_time_s: 1.0,
        },
    );
    bench(
        "stanley",
        &mut Stanley {
            k: 1.0,
            k_soft: 0.5,
            k_yaw: 2.0,
        },
    );
    g.finish();
}

fn limits(c: &mut Criterion) {
    let l = Limits {
        track_width: 0.6,
        max_wheel_speed: Some(2.0),
        max_wheel_accel: Some(2.0),
        wheel_gain: [1.0, 1.0],
    };
    let prev = Twist {
        v: 1.0,
        omega: 0.14,
    };
    let mut g = c.benchmark_group("limits");
    g.bench_function("within limits", |b| {
        let req = Twist {
            v: 1.005,
            omega: 0.15,
        };
        b.iter(|| l.apply(black_box(req), black_box(prev), 0.01))
    });
    g.bench_function("saturated", |b| {
        // xue2018 with the paper's gains asks for metres per second from centimetres.
        let req = Twist { v: 5.0, omega: 3.0 };
        b.iter(|| l.apply(black_box(req), black_box(prev), 0.01))
    });
    g.finish();
}

/// A filter that has run 2 s at 100 Hz on the circle, with fixes at 5 Hz (the last 0.1 s ago).
fn running_ekf() -> (Ekf, f64) {
    let mut ekf = Ekf::new(EkfParams::with_track_width(0.6), robot(), 0.0).unwrap();
    let (vl, vr) = (1.0 - 0.3 / R, 1.0 + 0.3 / R);
    let mut t = 0.0;
    for k in 1..=200 {
        t = k as f64 * 0.01;
        ekf.predict(t, vl, vr, 0.01).unwrap();
        if k % 20 == 10 {
            let p = ekf.pose();
            ekf.update_gps(t - 0.05, p.x + 0.01, p.y - 0.01, 0.01);
        }
    }
    (ekf, t)
}

fn ekf(c: &mut Criterion) {
    let (ekf, t) = running_ekf();
    let (vl, vr) = (1.0 - 0.3 / R, 1.0 + 0.3 / R);
    let p = ekf.pose();
    // Where the robot was 50 ms ago, at 1 m/s.
    let (ox, oy) = (p.x - 0.05 * p.theta.cos(), p.y - 0.05 * p.theta.sin());
    for (t_fix, x, y) in [(t, p.x, p.y), (t - 0.05, ox, oy)] {
        let outcome = ekf.clone().update_gps(t_fix, x + 0.01, y, 0.01);
        assert!(outcome.is_accepted(), "fix at {t_fix}: {outcome:?}");
    }
    let mut g = c.benchmark_group("ekf");
    g.bench_function("predict", |b| {
        b.iter_batched_ref(
            || ekf.clone(),
            |e| e.predict(black_box(t + 0.01), vl, vr, 0.01),
            BatchSize::SmallInput,
        )
    });
    g.bench_function("update_gps, fix of now", |b| {
        b.iter_batched_ref(
            || ekf.clone(),
            |e| e.update_gps(black_box(t), p.x + 0.01, p.y, 0.01),
            BatchSize::SmallInput,
        )
    });
    // The field GPS's 50 ms latency: the fix is applied in the past and the 5 predictions
    // since are replayed.
    g.bench_function("update_gps, fix 50 ms old", |b| {
        b.iter_batched_ref(
            || ekf.clone(),
            |e| e.update_gps(black_box(t - 0.05), ox + 0.01, oy, 0.01),
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, error_transform, controllers, limits, ekf);
criterion_main!(benches);
