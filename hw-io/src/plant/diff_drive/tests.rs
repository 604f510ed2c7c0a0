use super::*;
use proptest::prelude::*;
use std::f64::consts::{E, FRAC_PI_2};

const B: f64 = 0.5;
const R: f64 = 0.1;

fn plant(p: PlantParams, pose: Pose2) -> DiffDrivePlant {
    DiffDrivePlant::new(p, pose).expect("valid test parameters")
}

fn run(pl: &mut DiffDrivePlant, cmd: Twist, dt: f64, steps: usize) {
    for _ in 0..steps {
        pl.step(cmd, dt);
    }
}

fn angle_diff(a: f64, b: f64) -> f64 {
    wrap(a - b).abs()
}

/// The closed-form circle of eq. (2) for constant (v, ω), heading offset `beta`.
fn circle(p0: Pose2, v: f64, w: f64, beta: f64, t: f64) -> Pose2 {
    let phi = p0.theta + beta;
    Pose2 {
        x: p0.x + v / w * ((phi + w * t).sin() - phi.sin()),
        y: p0.y - v / w * ((phi + w * t).cos() - phi.cos()),
        theta: wrap(p0.theta + w * t),
    }
}

#[test]
fn constant_twist_follows_the_closed_form_circle_for_any_step() {
    // Integration is exact per substep, so the step size must not matter: 1e-9 after 10 s
    // (7 rad, more than a full turn) for dt = 0.1 s as for 0.01 s.
    let p0 = Pose2 {
        x: 1.0,
        y: -2.0,
        theta: 0.4,
    };
    let (v, w, t_end) = (1.3, 0.7, 10.0);
    let want = circle(p0, v, w, 0.0, t_end);
    for (dt, substeps) in [(0.1, 1), (0.01, 1), (0.1, 3), (2.5, 1)] {
        let mut pl = plant(
            PlantParams {
                substeps,
                ..PlantParams::ideal(B, R)
            },
            p0,
        );
        run(
            &mut pl,
            Twist { v, omega: w },
            dt,
            (t_end / dt).round() as usize,
        );
        let p = pl.pose();
        assert!(
            (p.x - want.x).abs() < 1e-9,
            "dt {dt}: x {} vs {}",
            p.x,
            want.x
        );
        assert!(
            (p.y - want.y).abs() < 1e-9,
            "dt {dt}: y {} vs {}",
            p.y,
            want.y
        );
        assert!(
            angle_diff(p.theta, want.theta) < 1e-9,
            "dt {dt}: θ {}",
            p.theta
        );
        // The body twist reconstructed from the wheels is the command (no limits, no slip).
        assert!((pl.twist().v - v).abs() < 1e-12 && (pl.twist().omega - w).abs() < 1e-12);
    }
}

#[test]
fn straight_line_is_exact() {
    // ω = 0: x = x0 + v·T·cosθ0, y = y0 + v·T·sinθ0, heading unchanged.
    let p0 = Pose2 {
        x: 3.0,
        y: 4.0,
        theta: -2.0,
    };
    let mut pl = plant(PlantParams::ideal(B, R), p0);
    run(&mut pl, Twist { v: 0.8, omega: 0.0 }, 0.1, 100);
    let p = pl.pose();
    assert!((p.x - (3.0 + 8.0 * (-2.0f64).cos())).abs() < 1e-12);
    assert!((p.y - (4.0 + 8.0 * (-2.0f64).sin())).abs() < 1e-12);
    assert_eq!(p.theta, -2.0);
    // A yaw rate so small that ω·h/2 is in the series branch is still the circle.
    let mut pl = plant(PlantParams::ideal(B, R), p0);
    let w = 1e-7;
    run(&mut pl, Twist { v: 0.8, omega: w }, 0.1, 100);
    let want = circle(p0, 0.8, w, 0.0, 10.0);
    assert!((pl.pose().x - want.x).abs() < 1e-9 && (pl.pose().y - want.y).abs() < 1e-9);
}

#[test]
fn motor_lag_reaches_63_percent_after_one_time_constant() {
    // First-order step response: 1 − e^{−1} ≈ 0.632 at t = τ, and the distance rolled is
    // ∫ v(1 − e^{−t/τ}) dt = v·(τ − τ(1 − e^{−1})) = v·τ/e. Exact integration makes both
    // independent of how τ is cut into steps and substeps.
    let tau = 0.25;
    for (dt, steps, substeps) in [(0.25, 1, 1), (0.01, 25, 1), (0.05, 5, 7)] {
        let mut pl = plant(
            PlantParams {
                motor_time_constant_s: tau,
                substeps,
                ..PlantParams::ideal(B, R)
            },
            Pose2::default(),
        );
        run(&mut pl, Twist { v: 1.0, omega: 0.0 }, dt, steps);
        let s = pl.wheel_surface_speeds();
        assert!(
            (s.left - (1.0 - 1.0 / E)).abs() < 1e-12,
            "dt {dt}: {}",
            s.left
        );
        assert!((s.right - (1.0 - 1.0 / E)).abs() < 1e-12);
        assert!(
            (pl.pose().x - tau / E).abs() < 1e-12,
            "dt {dt}: x {}",
            pl.pose().x
        );
    }
}

#[test]
fn acceleration_limit_bounds_the_change_of_wheel_speed() {
    // a_max = 0.5 m/s², no lag: the wheels ramp 0 → 2 m/s in 4 s, so 0.5 m/s after 1 s, and
    // cover ½·a·t² = 4 m by then; no 0.01 s step changes the speed by more than a·dt.
    let a = 0.5;
    let mut pl = plant(
        PlantParams {
            max_wheel_accel_mps2: Some(a),
            ..PlantParams::ideal(B, R)
        },
        Pose2::default(),
    );
    let cmd = Twist { v: 2.0, omega: 0.0 };
    let mut prev = 0.0;
    for k in 1..=500 {
        pl.step(cmd, 0.01);
        let s = pl.wheel_surface_speeds().left;
        assert!(s - prev <= a * 0.01 + 1e-12, "step {k}: Δ {}", s - prev);
        prev = s;
        if k == 100 {
            assert!((s - 0.5).abs() < 1e-12, "after 1 s: {s}");
        }
        if k == 400 {
            assert!(
                (pl.pose().x - 4.0).abs() < 1e-9,
                "after 4 s: {}",
                pl.pose().x
            );
        }
    }
    assert!((prev - 2.0).abs() < 1e-12);
    // With lag as well the limit still holds: τ = 0.1 s alone would start at 20 m/s².
    let mut pl = plant(
        PlantParams {
            max_wheel_accel_mps2: Some(a),
            motor_time_constant_s: 0.1,
            ..PlantParams::ideal(B, R)
        },
        Pose2::default(),
    );
    let mut prev = 0.0;
    for _ in 0..20 {
        pl.step(cmd, 0.25);
        let s = pl.wheel_surface_speeds().right;
        assert!(s - prev <= a * 0.25 + 1e-12 && s >= prev);
        prev = s;
    }
}

#[test]
fn speed_limit_clamps_each_wheel() {
    let p = PlantParams {
        max_wheel_speed_mps: Some(2.0),
        ..PlantParams::ideal(B, R)
    };
    let mut pl = plant(p, Pose2::default());
    pl.step(Twist { v: 5.0, omega: 0.0 }, 0.1);
    assert_eq!(
        pl.wheel_surface_speeds(),
        WheelPair {
            left: 2.0,
            right: 2.0
        }
    );
    assert!((pl.pose().x - 0.2).abs() < 1e-15);
    // Turning on the spot at 10 rad/s asks ∓2.5 m/s of the wheels; clamped to ∓2 m/s the
    // yaw rate is 4/b = 8 rad/s (the plant does not keep curvature, it cannot exceed).
    let mut pl = plant(p, Pose2::default());
    pl.step(
        Twist {
            v: 0.0,
            omega: 10.0,
        },
        0.1,
    );
    assert!((pl.twist().omega - 8.0).abs() < 1e-12);
    assert!((pl.pose().theta - 0.8).abs() < 1e-12);
}

#[test]
fn longitudinal_slip_shortens_the_distance_by_exactly_one_minus_s() {
    // Ground speed (1 − s·g)·r·ω: 10 s at 1 m/s covers 10·(1 − s) m, whether s = 0.2 dry or
    // s = 0.1 with ground factor 2; the encoders still see the full wheel speed.
    for (s, g) in [(0.2, 1.0), (0.1, 2.0)] {
        let mut pl = plant(
            PlantParams {
                slip_ratio_left: s,
                slip_ratio_right: s,
                ground_factor: g,
                ..PlantParams::ideal(B, R)
            },
            Pose2::default(),
        );
        run(&mut pl, Twist { v: 1.0, omega: 0.0 }, 0.1, 100);
        assert!(
            (pl.pose().x - 8.0).abs() < 1e-12,
            "s {s} g {g}: {}",
            pl.pose().x
        );
        assert_eq!(pl.pose().y, 0.0);
        assert!((pl.wheel_surface_speeds().left - 1.0).abs() < 1e-15);
        assert!((pl.wheel_angles().left - 10.0 / R).abs() < 1e-9);
    }
    // Unequal slip turns the robot: s_l = 0.1 gives ω = (v − 0.9·v)/b = 0.2 rad/s at 1 m/s.
    let mut pl = plant(
        PlantParams {
            slip_ratio_left: 0.1,
            ..PlantParams::ideal(B, R)
        },
        Pose2::default(),
    );
    pl.step(Twist { v: 1.0, omega: 0.0 }, 1.0);
    assert!((pl.twist().omega - 0.2).abs() < 1e-12 && (pl.twist().v - 0.95).abs() < 1e-12);
}

#[test]
fn side_slip_pushes_the_robot_out_of_the_turn() {
    // v = 1 m/s, ω = 0.5 rad/s (R = 2 m), k = 0.05 rad/(m/s²): a_lat = 0.5 m/s², so
    // β = −0.025 rad. Velocity rotated by β is the no-slip circle rotated by β about the start,
    // so after a quarter turn the robot is R·√2·|β| ≈ 0.07 m from the no-slip point and
    // |(2cosβ − 2sinβ, 2sinβ + 2cosβ) − (0, 2)| − 2 ≈ 0.0500 m outside the no-slip circle.
    let k = 0.05;
    let (v, w) = (1.0, 0.5);
    let t_end = FRAC_PI_2 / w;
    let slip = PlantParams {
        side_slip_gain_rad_per_mps2: k,
        ..PlantParams::ideal(B, R)
    };
    let mut pl = plant(slip, Pose2::default());
    pl.step(Twist { v, omega: w }, 0.01);
    assert!((pl.side_slip_angle() + 0.025).abs() < 1e-15);
    let mut pl = plant(slip, Pose2::default());
    let steps = 1000;
    run(&mut pl, Twist { v, omega: w }, t_end / steps as f64, steps);
    let p = pl.pose();
    let want = circle(Pose2::default(), v, w, -0.025, t_end);
    assert!((p.x - want.x).abs() < 1e-9 && (p.y - want.y).abs() < 1e-9);
    let radius_from_no_slip_centre = p.x.hypot(p.y - v / w);
    assert!(
        radius_from_no_slip_centre > v / w + 0.045,
        "{radius_from_no_slip_centre}"
    );
    // Reversing on the same yaw rate the centre is on the right (R = v/ω = −2 m): outwards is
    // still away from it.
    let mut pl = plant(slip, Pose2::default());
    run(
        &mut pl,
        Twist { v: -v, omega: w },
        t_end / steps as f64,
        steps,
    );
    let p = pl.pose();
    assert!(p.x.hypot(p.y + v / w) > v / w + 0.045, "reverse: {p:?}");
    // Gain 0 is the no-slip plant bit for bit.
    let mut a = plant(
        PlantParams {
            side_slip_gain_rad_per_mps2: 0.0,
            ground_factor: 1.7,
            ..PlantParams::ideal(B, R)
        },
        Pose2::default(),
    );
    let mut b = plant(PlantParams::ideal(B, R), Pose2::default());
    run(&mut a, Twist { v, omega: w }, 0.02, 300);
    run(&mut b, Twist { v, omega: w }, 0.02, 300);
    assert_eq!(a.pose(), b.pose());
    // A huge gain saturates at the clamp.
    let mut pl = plant(
        PlantParams {
            side_slip_gain_rad_per_mps2: 1e6,
            ..PlantParams::ideal(B, R)
        },
        Pose2::default(),
    );
    pl.step(Twist { v, omega: w }, 0.01);
    assert_eq!(pl.side_slip_angle(), -MAX_SIDE_SLIP_RAD);
}

#[test]
fn corrupt_commands_stop_and_bad_dt_is_ignored() {
    let mut pl = plant(PlantParams::ideal(B, R), Pose2::default());
    pl.step(Twist { v: 1.0, omega: 0.0 }, 1.0);
    let p = pl.pose();
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        pl.step(Twist { v: 1.0, omega: 0.0 }, dt);
    }
    assert_eq!(pl.pose(), p);
    pl.step(
        Twist {
            v: f64::NAN,
            omega: f64::INFINITY,
        },
        1.0,
    );
    assert_eq!(pl.pose(), p);
    assert_eq!(pl.twist(), Twist { v: 0.0, omega: 0.0 });
    assert!(pl.set_ground_factor(-1.0).is_err());
    assert_eq!(pl.params().ground_factor, 1.0);
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::num::f64::ANY,
        -1e3..1e3f64,
        Just(0.0),
        Just(1e-300),
        Just(f64::MAX),
    ]
}

fn params() -> impl Strategy<Value = PlantParams> {
    (
        (0.001..20.0f64, 0.001..5.0f64),
        prop::option::of(1e-6..1e3f64),
        prop::option::of(1e-9..1e9f64),
        prop_oneof![Just(0.0), 0.0..100.0f64],
        1u32..20,
        (0.0..0.99f64, 0.0..0.99f64),
        prop_oneof![Just(0.0), 0.0..1e6f64],
        0.0..1.0f64,
        (0.5..=2.0f64, 0.5..=2.0f64),
    )
        .prop_map(
            |((b, r), vmax, amax, tau, substeps, (sl, sr), k, g, (mr, mb))| PlantParams {
                track_width_m: b,
                wheel_radius_m: r,
                max_wheel_speed_mps: vmax,
                max_wheel_accel_mps2: amax,
                motor_time_constant_s: tau,
                substeps,
                slip_ratio_left: sl,
                slip_ratio_right: sr,
                side_slip_gain_rad_per_mps2: k,
                wheel_radius_multiplier: mr,
                track_width_multiplier: mb,
                ground_factor: g,
            },
        )
}

proptest! {
    /// Valid parameters and any finite commands and step sizes give a finite pose.
    #[test]
    fn never_nan(
        p in params(),
        cmds in prop::collection::vec(
            (prop::num::f64::NORMAL | prop::num::f64::ZERO, prop::num::f64::NORMAL, 1e-6..10.0f64),
            1..20,
        ),
    ) {
        let mut pl = DiffDrivePlant::new(p, Pose2::default()).unwrap();
        for (v, omega, dt) in cmds {
            pl.step(Twist { v, omega }, dt);
            let q = pl.pose();
            prop_assert!(q.x.is_finite() && q.y.is_finite() && q.theta.is_finite(), "{q:?}");
            prop_assert!(pl.twist().v.is_finite() && pl.wheel_angles().left.is_finite());
        }
    }

    /// Any parameter values at all are either rejected with a message or simulate finitely.
    #[test]
    fn arbitrary_parameters_never_panic(
        b in any_f64(), r in any_f64(), vmax in prop::option::of(any_f64()),
        amax in prop::option::of(any_f64()), tau in any_f64(), substeps in any::<u32>(),
        (sl, mr, mb) in (any_f64(), any_f64(), any_f64()), k in any_f64(), g in any_f64(),
        v in any_f64(), omega in any_f64(), dt in any_f64(),
    ) {
        let p = PlantParams {
            track_width_m: b, wheel_radius_m: r, max_wheel_speed_mps: vmax,
            max_wheel_accel_mps2: amax, motor_time_constant_s: tau, substeps,
            slip_ratio_left: sl, slip_ratio_right: sl, side_slip_gain_rad_per_mps2: k,
            wheel_radius_multiplier: mr, track_width_multiplier: mb, ground_factor: g,
        };
        match DiffDrivePlant::new(p, Pose2::default()) {
            Err(msg) => prop_assert!(msg.to_string().starts_with("plant.")),
            Ok(mut pl) => {
                pl.step(Twist { v, omega }, dt);
                prop_assert!(pl.pose().x.is_finite() && pl.pose().theta.is_finite());
            }
        }
    }
}

#[test]
fn the_true_geometry_scales_the_ground_speed_and_the_yaw_rate() {
    // Wheels at 1 and 1.2 m/s by their encoders (r·ω); the ground sees m_r·r·ω and the body
    // turns over the true track m_b·b: v = m_r·1.1, ω = m_r·0.2/(m_b·b).
    let (mr, mb) = (0.97, 1.04);
    let p = PlantParams {
        wheel_radius_multiplier: mr,
        track_width_multiplier: mb,
        ..PlantParams::ideal(B, R)
    };
    let mut pl = plant(p, Pose2::default());
    pl.step(
        Twist {
            v: 1.1,
            omega: 0.2 / B,
        },
        0.01,
    );
    let t = pl.twist();
    assert!((t.v - mr * 1.1).abs() < 1e-12, "{t:?}");
    assert!((t.omega - mr * 0.2 / (mb * B)).abs() < 1e-12, "{t:?}");
    let s = pl.wheel_surface_speeds();
    assert!(
        (s.left - 1.0).abs() < 1e-12 && (s.right - 1.2).abs() < 1e-12,
        "{s:?}"
    );
}

#[test]
fn set_slip_keeps_the_state_and_scales_the_ground_speed() {
    // Ideal plant (no lag): 1 m/s for 1 s, then 20 % slip on both wheels for 1 s covers
    // 1 + (1 − 0.2)·1 = 1.8 m, v_ground = (1 − s)·r·ω_w.
    let mut pl = plant(PlantParams::ideal(B, R), Pose2::default());
    let cmd = Twist { v: 1.0, omega: 0.0 };
    pl.step(cmd, 1.0);
    let before = pl.pose();
    pl.set_slip(0.2, 0.2, 0.0).unwrap();
    assert_eq!(pl.pose(), before, "the state is kept");
    pl.step(cmd, 1.0);
    assert!((pl.pose().x - 1.8).abs() < 1e-12, "{:?}", pl.pose());
    // Unequal slip turns the robot: ω = (v_gr − v_gl)/b with v_g = (1 − s)·v.
    pl.set_slip(0.0, 0.1, 0.0).unwrap();
    pl.step(cmd, 0.1);
    assert!(
        (pl.twist().omega - (0.9 - 1.0) / B).abs() < 1e-12,
        "{:?}",
        pl.twist()
    );
    // A ratio of 1 is refused and changes nothing.
    assert!(pl.set_slip(1.0, 0.0, 0.0).is_err());
    assert_eq!(pl.params().slip_ratio_right, 0.1);
}
