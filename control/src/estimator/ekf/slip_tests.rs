//! The slip states and the re-anchoring, against a ground truth simulated here: the robot's
//! wheels roll at the commanded surface speeds, the ground moves at `(1 − s_i)` of them, and
//! the pose is integrated in 10 substeps per encoder sample (independent of the filter's arc).

use super::*;
use crate::rng::Rng;

const B: f64 = 0.6;
const DT: f64 = 0.01;

struct Truth {
    x: f64,
    y: f64,
    theta: f64,
}

impl Truth {
    /// One encoder period with surface speeds `(ul, ur)` and slips `(sl, sr)`.
    fn step(&mut self, ul: f64, ur: f64, sl: f64, sr: f64) {
        let (gl, gr) = ((1.0 - sl) * ul, (1.0 - sr) * ur);
        let (v, w) = (0.5 * (gl + gr), (gr - gl) / B);
        let h = DT / 10.0;
        for _ in 0..10 {
            let mid = self.theta + 0.5 * w * h;
            self.x += v * h * mid.cos();
            self.y += v * h * mid.sin();
            self.theta += w * h;
        }
    }

    fn error(&self, ekf: &Ekf) -> f64 {
        let p = ekf.pose();
        (p.x - self.x).hypot(p.y - self.y)
    }
}

/// Drives wheels `(0.95, 1.05)` m/s (a 6 m circle before slip) for `seconds` with slip
/// `slip(t)` on both wheels, 5 Hz fixes of σ `sigma` offset by `offset(t)`; returns the filter,
/// the truth and the largest position error after `judge_from` s.
fn drive(
    seconds: f64,
    slip: impl Fn(f64) -> f64,
    sigma: f64,
    mut offset: impl FnMut(f64) -> (f64, f64),
    judge_from: f64,
    mut on_fix: impl FnMut(f64, UpdateOutcome, &Ekf, &Truth),
) -> (Ekf, Truth, f64) {
    let mut ekf = Ekf::new(EkfParams::with_track_width(B), Pose2::default(), 0.0).unwrap();
    let mut truth = Truth {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };
    let mut rng = Rng::new(11);
    let mut worst = 0.0f64;
    let n = (seconds / DT).round() as usize;
    for k in 1..=n {
        let t = k as f64 * DT;
        let s = slip(t);
        truth.step(0.95, 1.05, s, s);
        ekf.predict(t, 0.95, 1.05, DT).unwrap();
        if k % 20 == 0 {
            let (ox, oy) = offset(t);
            let o = ekf.update_gps(
                t,
                truth.x + ox + sigma * rng.normal(),
                truth.y + oy + sigma * rng.normal(),
                sigma,
            );
            on_fix(t, o, &ekf, &truth);
        }
        if t >= judge_from {
            worst = worst.max(truth.error(&ekf));
        }
    }
    (ekf, truth, worst)
}

#[test]
fn slip_is_estimated_on_wet_ground() {
    // 5 % slip, RTK fixes: after 20 s the slip estimate is within 0.005 of the truth and
    // within 3 of its own σ, and the position error stays below 3 fix σ after the start.
    let (ekf, _, worst) = drive(
        40.0,
        |_| 0.05,
        0.01,
        |_| (0.0, 0.0),
        5.0,
        |_, o, _, _| assert!(o.is_accepted(), "{o:?}"),
    );
    let s = ekf.slip();
    for (est, std) in [(s.left, s.left_std), (s.right, s.right_std)] {
        assert!((est - 0.05).abs() < 0.005, "{s:?}");
        assert!((est - 0.05).abs() < 3.0 * std, "{s:?}");
    }
    assert!(worst < 0.03, "{worst}");
}

#[test]
fn a_tripled_slip_is_followed() {
    // Slip 0.05 → 0.15 at 10 s (a wet patch): within 10 s the estimate is within 20 % of 0.15,
    // and the position never leaves 10 cm of the truth.
    let mut at_20 = None;
    let (ekf, _, worst) = drive(
        25.0,
        |t| if t < 10.0 { 0.05 } else { 0.15 },
        0.01,
        |_| (0.0, 0.0),
        2.0,
        |t, _, ekf, _| {
            if (t - 20.0).abs() < 1e-9 {
                at_20 = Some(ekf.slip());
            }
        },
    );
    let s = at_20.unwrap();
    assert!(
        (s.left - 0.15).abs() < 0.03 && (s.right - 0.15).abs() < 0.03,
        "{s:?}"
    );
    assert!(worst < 0.10, "{worst}");
    assert_eq!(ekf.status(25.0).reanchors, 0);
}

#[test]
fn a_three_second_receiver_jump_is_ridden_out() {
    // Fixes 1.5 m east of the robot from 10 s to 12.8 s (15 fixes): each fails the gate, the
    // filter does not follow them (the jump is shorter than reanchor_after_s = 3 s), and the
    // first good fix after it is accepted at once with the estimate still within 5 cm.
    let mut rejected = 0;
    let mut first_good_after = None;
    let jump = |t: f64| (10.0..12.9).contains(&t);
    let (ekf, _, _) = drive(
        16.0,
        |_| 0.05,
        0.01,
        |t| if jump(t) { (1.5, 0.0) } else { (0.0, 0.0) },
        0.0,
        |t, o, ekf, truth| {
            if jump(t) {
                assert!(matches!(o, UpdateOutcome::Outlier { .. }), "{t}: {o:?}");
                rejected += 1;
            } else if t > 12.9 && first_good_after.is_none() {
                first_good_after = Some((o, truth.error(ekf)));
            }
        },
    );
    assert_eq!(rejected, 15);
    let (o, err) = first_good_after.unwrap();
    assert!(o.is_accepted() && err < 0.05, "{o:?} {err}");
    assert_eq!(ekf.status(16.0).reanchors, 0);
}

#[test]
fn a_lost_filter_reanchors_and_recovers() {
    // The filter believes it is 2 m from where it is, to 1 cm (a robot carried off while
    // off): every good fix fails the gate for reanchor_after_s = 3 s, then the filter
    // re-anchors on them, is flagged, and is within 5 cm of the truth 2 s later.
    let p = EkfParams {
        initial_std_m: 0.01,
        initial_heading_std_rad: 0.01,
        ..EkfParams::with_track_width(B)
    };
    let mut ekf = Ekf::new(
        p,
        Pose2 {
            x: 2.0,
            y: 0.0,
            theta: 0.0,
        },
        0.0,
    )
    .unwrap();
    let mut truth = Truth {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };
    let mut rng = Rng::new(3);
    let mut reanchored_at = None;
    let mut outliers = 0;
    for k in 1..=1000usize {
        let t = k as f64 * DT;
        truth.step(0.95, 1.05, 0.05, 0.05);
        ekf.predict(t, 0.95, 1.05, DT).unwrap();
        if k % 20 == 0 {
            let o = ekf.update_gps(
                t,
                truth.x + 0.01 * rng.normal(),
                truth.y + 0.01 * rng.normal(),
                0.01,
            );
            match o {
                UpdateOutcome::Outlier { .. } => outliers += 1,
                UpdateOutcome::Reanchored => reanchored_at = Some(t),
                _ => assert!(o.is_accepted(), "{t}: {o:?}"),
            }
        }
        if let Some(t0) = reanchored_at {
            if t - t0 >= 2.0 - 1e-9 {
                assert!(truth.error(&ekf) < 0.05, "{t}: {}", truth.error(&ekf));
            }
        }
    }
    let t0 = reanchored_at.unwrap();
    // The first fix at 0.2 s starts the run; the one at 3.2 s is 3 s later.
    assert!((t0 - 3.2).abs() < 1e-9, "{t0}");
    assert_eq!(outliers, 15);
    assert!(ekf.status(t0 + 0.5).reanchored && !ekf.status(t0 + 1.5).reanchored);
    assert_eq!(ekf.status(10.0).reanchors, 1);
}

#[test]
fn scattered_outliers_never_reanchor() {
    // 4 s of fixes scattered 1–3 m around the robot in random directions: they do not agree
    // with each other, so however long they last the filter does not follow them.
    let mut rng = Rng::new(9);
    let (ekf, _, worst) = drive(
        12.0,
        |_| 0.05,
        0.01,
        |t| {
            if (4.0..8.0).contains(&t) {
                let (r, a) = (
                    2.0 + rng.normal().clamp(-1.0, 1.0),
                    std::f64::consts::TAU * rng.uniform(),
                );
                (r * a.cos(), r * a.sin())
            } else {
                (0.0, 0.0)
            }
        },
        1.0,
        |_, _, _, _| {},
    );
    assert_eq!(ekf.status(12.0).reanchors, 0);
    assert!(worst < 0.05, "{worst}");
}

#[test]
fn the_gyro_drives_the_heading_and_its_bias_is_estimated() {
    // The gyro reads the true yaw rate + 0.01 rad/s; the wheels have 3 % unequal slip that the
    // wheel yaw rate would turn into a drift. With the gyro the bias estimate converges to
    // within 0.002 rad/s and the position stays within 3 cm.
    let mut ekf = Ekf::new(EkfParams::with_track_width(B), Pose2::default(), 0.0).unwrap();
    let mut truth = Truth {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };
    let mut rng = Rng::new(4);
    let mut worst = 0.0f64;
    for k in 1..=4000usize {
        let t = k as f64 * DT;
        let th0 = truth.theta;
        truth.step(0.95, 1.05, 0.06, 0.03);
        let rate = (truth.theta - th0) / DT;
        ekf.predict_with(t, 0.95, 1.05, Some(rate + 0.01 + 0.002 * rng.normal()), DT)
            .unwrap();
        if k % 20 == 0 {
            ekf.update_gps(
                t,
                truth.x + 0.01 * rng.normal(),
                truth.y + 0.01 * rng.normal(),
                0.01,
            );
        }
        if t > 5.0 {
            worst = worst.max(truth.error(&ekf));
        }
    }
    let s = ekf.slip();
    assert!((s.gyro_bias_radps - 0.01).abs() < 0.002, "{s:?}");
    assert!(worst < 0.03, "{worst}");
}
