use super::*;
use crate::plant::{DiffDrivePlant, PlantParams};
use furrow_control::geometry::{Pose2, Twist};
use proptest::prelude::*;

const R: f64 = 0.1;
const N: u32 = 1024;

fn setup(p: PlantParams) -> (DiffDrivePlant, Encoders) {
    let plant = DiffDrivePlant::new(p, Pose2::default()).unwrap();
    let enc = Encoders::new(
        EncoderParams {
            rate_hz: 50.0,
            ticks_per_rev: N,
        },
        R,
    )
    .unwrap();
    (plant, enc)
}

/// Drives at `cmd` with 100 Hz control for `steps`, returning the readings and the true wheel
/// angle at each reading.
fn drive(
    plant: &mut DiffDrivePlant,
    enc: &mut Encoders,
    cmd: Twist,
    steps: usize,
) -> Vec<(WheelReading, WheelPair)> {
    let mut out = Vec::new();
    if let Some(r) = enc.tick(0.0, plant.wheel_angles()) {
        out.push((r, plant.wheel_angles()));
    }
    for i in 1..=steps {
        plant.step(cmd, 0.01);
        if let Some(r) = enc.tick(i as f64 * 0.01, plant.wheel_angles()) {
            out.push((r, plant.wheel_angles()));
        }
    }
    out
}

#[test]
fn ticks_for_a_known_distance() {
    // 1 m/s for 3.3 s rolls 3.3 m: 3.3/(2π·0.1) = 5.2521 revolutions, 5378.2 ticks → 5378
    // (the fraction is far from an integer, so rounding of the angle cannot flip the floor).
    let (mut plant, mut enc) = setup(PlantParams::ideal(0.5, R));
    let readings = drive(&mut plant, &mut enc, Twist { v: 1.0, omega: 0.0 }, 330);
    assert_eq!(readings.len(), 166, "epochs 0, 0.02, …, 3.3 s at 50 Hz");
    let (last, _) = readings.last().unwrap();
    let exact = 3.3 / (TAU * R) * N as f64;
    assert!((exact.fract() - 0.5).abs() < 0.45, "{exact}");
    assert_eq!(last.left_ticks, exact.floor() as i64);
    assert_eq!(last.left_ticks, 5378);
    assert_eq!(last.right_ticks, 5378);
    assert!((last.t - 3.3).abs() < 1e-12);
    // Backwards: the floor makes a tiny reverse turn count −1, not 0.
    let mut enc = Encoders::new(
        EncoderParams {
            rate_hz: 50.0,
            ticks_per_rev: N,
        },
        R,
    )
    .unwrap();
    let r = enc
        .tick(
            0.0,
            WheelPair {
                left: -1e-6,
                right: 1e-6,
            },
        )
        .unwrap();
    assert_eq!((r.left_ticks, r.right_ticks), (-1, 0));
}

#[test]
fn speed_from_ticks_is_within_one_tick_per_period() {
    // With a lagging motor the true mean surface speed over a period is the angle difference
    // times r over the period; the quantised estimate is off by less than one tick's distance
    // (2π·0.1/1024 m) per period (0.02 s), i.e. 0.0307 m/s. Encoders see wheel speed, so with
    // 30 % slip they still report ≈ 1.234 m/s while the ground speed is 0.864 m/s.
    let p = PlantParams {
        motor_time_constant_s: 0.3,
        slip_ratio_left: 0.3,
        slip_ratio_right: 0.3,
        ..PlantParams::ideal(0.5, R)
    };
    let (mut plant, mut enc) = setup(p);
    let readings = drive(
        &mut plant,
        &mut enc,
        Twist {
            v: 1.234,
            omega: 0.0,
        },
        500,
    );
    let bound = TAU * R / N as f64 / 0.02;
    assert!((bound - 0.0307).abs() < 1e-4);
    for w in readings.windows(2) {
        let ((_, a0), (r, a1)) = (w[0], w[1]);
        let truth_l = (a1.left - a0.left) * R / 0.02;
        assert!(
            (r.left_speed_mps - truth_l).abs() < bound,
            "{r:?} vs {truth_l}"
        );
        let truth_r = (a1.right - a0.right) * R / 0.02;
        assert!((r.right_speed_mps - truth_r).abs() < bound);
    }
    let (last, _) = readings.last().unwrap();
    assert!((last.left_speed_mps - 1.234).abs() < bound);
    assert!((plant.twist().v - 0.7 * 1.234).abs() < 1e-6);
    assert_eq!(readings[0].0.left_speed_mps, 0.0);
}

#[test]
fn validation_names_the_field() {
    let p = EncoderParams {
        rate_hz: -5.0,
        ticks_per_rev: 10,
    };
    assert_eq!(
        p.validate().unwrap_err().to_string(),
        "encoder.rate_hz must be > 0 and finite, got -5"
    );
    let p = EncoderParams {
        rate_hz: 5.0,
        ticks_per_rev: 10,
    };
    assert!(Encoders::new(p, 0.0)
        .unwrap_err()
        .to_string()
        .contains("wheel radius"));
}

proptest! {
    #[test]
    fn never_panics(
        rate in prop_oneof![prop::num::f64::ANY, 0.1..1e4f64],
        n in any::<u32>(),
        r in prop::num::f64::ANY,
        samples in prop::collection::vec(
            (prop::num::f64::ANY, prop::num::f64::ANY, prop::num::f64::ANY), 1..30),
    ) {
        let p = EncoderParams { rate_hz: rate, ticks_per_rev: n };
        if let Ok(mut enc) = Encoders::new(p, r) {
            for (t, left, right) in samples {
                let _ = enc.tick(t, WheelPair { left, right });
            }
        }
    }
}
