use super::*;
use furrow_control::rng::Rng;
use proptest::prelude::*;

/// Runs a receiver for `n` control steps of `dt` with the robot at `pose_at(t)`.
fn run(
    gps: &mut GpsSensor,
    rng: &mut Rng,
    dt: f64,
    n: usize,
    pose_at: impl Fn(f64) -> Pose2,
) -> Vec<(f64, GpsFix)> {
    let mut out = Vec::new();
    for i in 0..=n {
        let t = i as f64 * dt;
        if let Some(fix) = gps.tick(t, pose_at(t), rng) {
            out.push((t, fix));
        }
    }
    out
}

fn straight(t: f64) -> Pose2 {
    Pose2 {
        x: 1.5 * t,
        y: 2.0,
        theta: 0.0,
    }
}

#[test]
fn fixes_arrive_at_the_rate_with_the_latency() {
    // 5 Hz for 10 s of 100 Hz control, 0.1 s latency: epochs 0, 0.2, …, 9.8 are delivered by
    // t = 10 s, i.e. 50 fixes, each exactly `latency` after its epoch; without noise each is the
    // true position at its epoch, moving at 1.5 m/s due east.
    let p = GpsParams {
        latency_s: 0.1,
        ..GpsParams::ideal(5.0)
    };
    let mut gps = GpsSensor::new(p).unwrap();
    let fixes = run(&mut gps, &mut Rng::new(1), 0.01, 1000, straight);
    assert!((49..=51).contains(&fixes.len()), "{} fixes", fixes.len());
    for (i, (t, f)) in fixes.iter().enumerate() {
        assert!(
            (t - 0.1 - f.valid_t).abs() < 1e-9,
            "delivered {t}, valid {}",
            f.valid_t
        );
        assert!((f.valid_t - i as f64 * 0.2).abs() < 1e-12);
        assert!((f.east - 1.5 * f.valid_t).abs() < 1e-12 && f.north == 2.0);
        assert_eq!((f.quality, f.sigma_m), (QUALITY_RTK_FIXED, 0.0));
        if i > 0 {
            assert!(f.course_rad.abs() < 1e-12 && (f.speed_mps - 1.5).abs() < 1e-9);
        } else {
            assert!(
                f.course_rad.is_nan() && f.speed_mps.is_nan(),
                "no previous epoch"
            );
        }
    }
    assert_eq!(gps.superseded(), 0);
}

#[test]
fn epochs_between_control_ticks_are_interpolated() {
    // 3 Hz does not divide 50 Hz: epochs k/3 fall between ticks. On a straight line the linear
    // interpolation is exact, and a fix is delivered at the first tick at or after
    // epoch + latency, i.e. less than one control period (0.02 s) late.
    let p = GpsParams {
        latency_s: 0.05,
        ..GpsParams::ideal(3.0)
    };
    let mut gps = GpsSensor::new(p).unwrap();
    let fixes = run(&mut gps, &mut Rng::new(1), 0.02, 500, straight);
    assert_eq!(fixes.len(), 30, "epochs 0 … 29/3 delivered by 10 s");
    for (t, f) in &fixes {
        let late = t - 0.05 - f.valid_t;
        assert!((-1e-9..0.02).contains(&late), "late {late}");
        assert!((f.east - 1.5 * f.valid_t).abs() < 1e-12);
    }
}

#[test]
fn noise_has_the_configured_standard_deviation() {
    // n = 20 000 fixes of a robot standing still: the sample standard deviation has a relative
    // standard error of 1/√(2n) = 0.5 %, so 10 % is 20 standard errors; the mean's standard
    // error is σ/√n = 1.4e-4 m, bounded at 5 of them.
    let sigma = 0.02;
    let p = GpsParams {
        noise_sigma_m: sigma,
        ..GpsParams::ideal(5.0)
    };
    let mut gps = GpsSensor::new(p).unwrap();
    let still = |_| Pose2 {
        x: 10.0,
        y: 20.0,
        theta: 1.0,
    };
    let fixes = run(&mut gps, &mut Rng::new(99), 0.2, 19_999, still);
    assert_eq!(fixes.len(), 20_000);
    let n = fixes.len() as f64;
    for (axis, centre) in [(0, 10.0), (1, 20.0)] {
        let xs: Vec<f64> = fixes
            .iter()
            .map(|(_, f)| if axis == 0 { f.east } else { f.north } - centre)
            .collect();
        let mean = xs.iter().sum::<f64>() / n;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!(
            mean.abs() < 5.0 * sigma / n.sqrt(),
            "axis {axis}: mean {mean}"
        );
        assert!((sd / sigma - 1.0).abs() < 0.1, "axis {axis}: sd {sd}");
    }
    // Standing still: no course.
    assert!(fixes[5].1.course_rad.is_nan() && fixes[5].1.speed_mps == 0.0);
}

#[test]
fn an_injected_outage_suppresses_fixes_for_its_duration() {
    // Outage [3, 5) s at 5 Hz: the 10 epochs 3.0, 3.2, …, 4.8 are lost, and with 0.1 s latency
    // nothing is delivered while 3.1 ≤ t < 5.1.
    let p = GpsParams {
        latency_s: 0.1,
        ..GpsParams::ideal(5.0)
    };
    let mut gps = GpsSensor::new(p).unwrap();
    gps.inject_outage(3.0, 2.0).unwrap();
    let fixes = run(&mut gps, &mut Rng::new(1), 0.01, 1000, straight);
    assert_eq!(fixes.len(), 50 - 10);
    assert!(fixes
        .iter()
        .all(|(_, f)| f.valid_t < 3.0 - 1e-9 || f.valid_t > 5.0 - 1e-9));
    assert!(fixes
        .iter()
        .all(|(t, _)| *t < 3.1 - 1e-9 || *t > 5.1 - 1e-9));
    // Epochs in an outage are still measured, only not reported, so the first fix after it
    // has a course and a speed.
    let after = fixes.iter().find(|(_, f)| f.valid_t > 4.9).unwrap().1;
    assert!((after.valid_t - 5.0).abs() < 1e-12 && (after.speed_mps - 1.5).abs() < 1e-9);
}

#[test]
fn poisson_outages_last_their_duration_and_occur_at_their_rate() {
    // 2 outages per minute of up time, 3 s each, for 2 h at 5 Hz: up times average 30 s, so
    // the receiver is out 3/33 = 9.1 % of the time (renewal theory; about 220 outages, relative
    // standard error ≈ 6 %, so 6–12 % is a wide bound). Each outage removes the 15 epochs in a
    // 3 s window (14 if float rounding moves an edge), so no gap misses fewer than 14.
    let p = GpsParams {
        dropout_rate_per_min: 2.0,
        dropout_duration_s: 3.0,
        ..GpsParams::ideal(5.0)
    };
    let mut gps = GpsSensor::new(p).unwrap();
    let n_epochs = 2 * 3600 * 5;
    let fixes = run(&mut gps, &mut Rng::new(5), 0.2, n_epochs - 1, straight);
    let ks: Vec<i64> = fixes
        .iter()
        .map(|(_, f)| (f.valid_t * 5.0).round() as i64)
        .collect();
    let mut gaps = 0;
    for w in ks.windows(2) {
        let missing = w[1] - w[0] - 1;
        if missing > 0 {
            gaps += 1;
            assert!(missing >= 14, "a gap of {missing} epochs");
        }
    }
    let out_fraction = 1.0 - fixes.len() as f64 / n_epochs as f64;
    assert!((0.06..0.12).contains(&out_fraction), "out {out_fraction}");
    assert!(gaps > 100, "{gaps} outages");
}

#[test]
fn same_seed_same_fixes() {
    let p = GpsParams {
        noise_sigma_m: 0.05,
        latency_s: 0.12,
        dropout_rate_per_min: 6.0,
        dropout_duration_s: 1.0,
        rate_hz: 10.0,
    };
    let circle = |t: f64| Pose2 {
        x: 5.0 * (0.1 * t).cos(),
        y: 5.0 * (0.1 * t).sin(),
        theta: 0.1 * t + 1.57,
    };
    let record = |seed| {
        let mut gps = GpsSensor::new(p).unwrap();
        let fixes = run(&mut gps, &mut Rng::new(seed), 0.02, 30_000, circle);
        // Debug of f64 is the shortest round-trip form: equal strings ⇔ equal bits (and NaN,
        // for the first course, compares equal here as it should).
        format!("{fixes:?}")
    };
    let a = record(11);
    assert_eq!(a, record(11));
    assert_ne!(a, record(12));
}

#[test]
fn ticks_slower_than_fixes_deliver_the_newest() {
    // 10 Hz receiver read at 2 Hz: each tick gets the newest fix, the other 4 are superseded.
    let mut gps = GpsSensor::new(GpsParams::ideal(10.0)).unwrap();
    let fixes = run(&mut gps, &mut Rng::new(1), 0.5, 20, straight);
    assert_eq!(fixes.len(), 21);
    for (t, f) in &fixes {
        assert!((f.valid_t - t).abs() < 1e-12);
    }
    assert_eq!(gps.superseded(), 20 * 4);
    // Time going backwards is ignored.
    assert!(gps.tick(1.0, straight(1.0), &mut Rng::new(1)).is_none());
}

proptest! {
    /// Any parameters are rejected with a message or tick without panicking, whatever the
    /// times (backwards, jumps, non-finite).
    #[test]
    fn never_panics(
        rate in prop_oneof![prop::num::f64::ANY, 0.01..1e3f64],
        sigma in prop_oneof![prop::num::f64::ANY, 0.0..1.0f64],
        latency in prop_oneof![prop::num::f64::ANY, 0.0..2.0f64],
        drop_rate in prop_oneof![prop::num::f64::ANY, 0.0..1e4f64],
        drop_dur in prop_oneof![prop::num::f64::ANY, 0.0..10.0f64],
        times in prop::collection::vec(prop_oneof![prop::num::f64::ANY, -10.0..1e4f64], 1..30),
    ) {
        let p = GpsParams {
            rate_hz: rate, noise_sigma_m: sigma, latency_s: latency,
            dropout_rate_per_min: drop_rate, dropout_duration_s: drop_dur,
        };
        match GpsSensor::new(p) {
            Err(msg) => prop_assert!(msg.to_string().starts_with("gps.")),
            Ok(mut gps) => {
                let mut rng = Rng::new(3);
                for t in times {
                    if let Some(f) = gps.tick(t, straight(t.clamp(-1e6, 1e6)), &mut rng) {
                        prop_assert!(f.valid_t.is_finite());
                    }
                }
            }
        }
    }
}

#[test]
fn scripted_conditions_do_not_shift_the_random_stream() {
    // Same seed; B switches σ, quality, stated σ and an outage window on the way. Every fix B
    // delivers must carry the same standard normal draw n = (east − x)/σ as A's fix of that
    // epoch, and B's settings.
    let p = GpsParams {
        noise_sigma_m: 0.01,
        ..GpsParams::ideal(5.0)
    };
    let (mut a, mut b) = (GpsSensor::new(p).unwrap(), GpsSensor::new(p).unwrap());
    let (mut ra, mut rb) = (Rng::new(3), Rng::new(3));
    let mut from_a = std::collections::BTreeMap::new();
    let mut from_b = Vec::new();
    for i in 0..=2000 {
        let t = i as f64 * 0.01;
        let (sigma, q, outage) = match t {
            t if t < 5.0 => (0.01, QUALITY_RTK_FIXED, false),
            t if t < 10.0 => (0.1, 5, false),
            t if t < 12.0 => (0.1, 5, true),
            _ => (0.5, 2, false),
        };
        b.set_noise_sigma(sigma).unwrap();
        b.set_reported_sigma(Some(2.0 * sigma)).unwrap();
        b.set_quality(q);
        b.set_outage(outage);
        if let Some(f) = a.tick(t, straight(t), &mut ra) {
            from_a.insert((f.valid_t * 5.0).round() as i64, f);
        }
        if let Some(f) = b.tick(t, straight(t), &mut rb) {
            from_b.push((sigma, q, outage, f));
        }
    }
    assert_eq!(from_a.len(), 101);
    // 10 epochs of [10, 12) are not measured.
    assert_eq!(from_b.len(), 91);
    for (sigma, q, outage, f) in from_b {
        let fa = from_a[&((f.valid_t * 5.0).round() as i64)];
        let x = straight(f.valid_t).x;
        let (na, nb) = ((fa.east - x) / 0.01, (f.east - x) / sigma);
        assert!((na - nb).abs() < 1e-6, "epoch {}: {na} vs {nb}", f.valid_t);
        assert!(!outage);
        assert_eq!((f.quality, f.sigma_m, f.gst), (q, 2.0 * sigma, true));
    }
}

#[test]
fn a_latency_change_keeps_fixes_in_flight_and_the_epoch_order() {
    // 5 Hz, ticks at 100 Hz. Latency 0.1 s; 0.5 s from the tick at 1.0 s; 0 from 2.0 s.
    // Epochs up to 0.8 arrive 0.1 s late; 1.0 … 1.8 were measured with 0.5 s and arrive at
    // 1.5 … 2.3; epoch 2.0 (latency 0) must wait behind them: at 2.3 epochs 1.8, 2.0 and 2.2 are
    // all due and the newest is returned, the two older counted as superseded. From 2.4 every
    // epoch arrives at once.
    let p = GpsParams {
        latency_s: 0.1,
        ..GpsParams::ideal(5.0)
    };
    let mut gps = GpsSensor::with_max_latency(p, 0.5).unwrap();
    let mut rng = Rng::new(1);
    let mut got = Vec::new();
    for i in 0..=300 {
        let t = i as f64 * 0.01;
        if i == 100 {
            gps.set_latency(0.5).unwrap();
        }
        if i == 200 {
            gps.set_latency(0.0).unwrap();
        }
        if let Some(f) = gps.tick(t, straight(t), &mut rng) {
            got.push((t, f.valid_t));
        }
    }
    let mut want: Vec<(f64, f64)> = (0..=4)
        .map(|k| (0.2 * k as f64 + 0.1, 0.2 * k as f64))
        .collect();
    want.extend([(1.5, 1.0), (1.7, 1.2), (1.9, 1.4), (2.1, 1.6), (2.3, 2.2)]);
    want.extend((12..=15).map(|k| (0.2 * k as f64, 0.2 * k as f64)));
    assert_eq!(got.len(), want.len(), "{got:?}");
    for ((t, e), (wt, we)) in got.iter().zip(&want) {
        assert!((t - wt).abs() < 1e-9 && (e - we).abs() < 1e-9, "{got:?}");
    }
    assert_eq!(gps.superseded(), 2);
    // Beyond what the delay line was sized for: refused.
    assert!(gps.set_latency(0.6).is_err());
    assert_eq!(gps.params().latency_s, 0.0);
}
