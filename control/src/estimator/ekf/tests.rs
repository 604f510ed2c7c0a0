use super::*;
use crate::rng::Rng;
use arc::arc;
use nalgebra::Vector3;
use proptest::prelude::*;

const B: f64 = 0.5;

/// The pose-only filter: these tests check its equations against closed forms and
/// model-matched simulations without slip; the slip states have their own tests.
fn params() -> EkfParams {
    EkfParams::pose_only(B)
}

/// Wilson–Hilferty approximation of the χ² quantile with `k` degrees of freedom at the
/// standard normal quantile `z` (relative error below 10⁻³ for k ≥ 100).
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

#[test]
fn ekf_predict_integrates_a_circle_exactly() {
    // As estimator.rs: wheels 0.9 / 1.1 m/s, b = 0.5 → v = 1, ω = 0.4, radius 2.5; the
    // closed form after half a circle is x = 2.5·sin(0.4t), y = 2.5·(1 − cos(0.4t)).
    let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
    let dt = 0.01;
    let steps = (std::f64::consts::PI / 0.4 / dt).round() as usize;
    for k in 0..steps {
        ekf.predict((k + 1) as f64 * dt, 0.9, 1.1, dt).unwrap();
    }
    let t = steps as f64 * dt;
    let p = ekf.pose();
    assert!((p.x - 2.5 * (0.4 * t).sin()).abs() < 1e-9, "{p:?}");
    assert!((p.y - 2.5 * (1.0 - (0.4 * t).cos())).abs() < 1e-9, "{p:?}");
    assert!((p.theta - wrap(0.4 * t)).abs() < 1e-9, "{p:?}");
    let tw = ekf.twist();
    assert!(
        (tw.v - 1.0).abs() < 1e-12 && (tw.omega - 0.4).abs() < 1e-12,
        "{tw:?}"
    );
}

#[test]
fn ekf_lateral_variance_from_heading_walk_matches_closed_form() {
    // Driving east at v = 1 m/s with only the heading random walk (q = 0.01 rad/√s) and
    // an exactly known start: θ_k is a random walk with step variance q²Δ and
    // y_n = vΔ·Σθ_k, so Var y_n = v²Δ²·q²Δ·Σ_{m<n} m² = v²q²Δ³(n−1)n(2n−1)/6 exactly for
    // the discrete model, → v²q²T³/3 in continuous time (10 s: 0.0333 m²).
    let mut p = params();
    p.wheel_speed_noise_mps = 0.0;
    p.wheel_speed_noise_frac = 0.0;
    p.heading_random_walk_rad_per_sqrt_s = 0.01;
    p.initial_std_m = 0.0;
    p.initial_heading_std_rad = 0.0;
    let mut ekf = Ekf::new(p, Pose2::default(), 0.0).unwrap();
    let (dt, n, v, q) = (0.01, 1000usize, 1.0, 0.01);
    for k in 0..n {
        ekf.predict((k + 1) as f64 * dt, v, v, dt).unwrap();
    }
    let var_y = ekf.covariance()[(1, 1)];
    let nf = n as f64;
    let discrete = v * v * q * q * dt.powi(3) * (nf - 1.0) * nf * (2.0 * nf - 1.0) / 6.0;
    let continuous = v * v * q * q * (nf * dt).powi(3) / 3.0;
    assert!(
        (var_y / discrete - 1.0).abs() < 1e-9,
        "{var_y} vs {discrete}"
    );
    assert!(
        (var_y / continuous - 1.0).abs() < 0.10,
        "{var_y} vs {continuous}"
    );
    assert!((ekf.covariance()[(2, 2)] - q * q * nf * dt).abs() < 1e-15);
    // No longitudinal uncertainty without wheel noise.
    assert!(ekf.covariance()[(0, 0)].abs() < 1e-15);
}

#[test]
fn ekf_covariance_grows_monotonically_without_gps() {
    // Without fixes nothing removes uncertainty: the heading variance can only grow
    // (F's last row is [0 0 1], Q ⪰ 0), on any path; on a straight path every
    // error source adds to the position error, so its worst-direction std grows too.
    let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
    let mut last = ekf.status(0.0);
    for k in 0..2000 {
        ekf.predict((k + 1) as f64 * 0.01, 1.0, 1.0, 0.01).unwrap();
        let s = ekf.status((k + 1) as f64 * 0.01);
        assert!(s.position_std_m >= last.position_std_m, "step {k}");
        assert!(s.heading_std_rad >= last.heading_std_rad, "step {k}");
        last = s;
    }
    assert!(last.position_std_m > 0.5 + 1e-3);
    let mut circle = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
    let mut h = circle.status(0.0).heading_std_rad;
    for k in 0..2000 {
        circle
            .predict((k + 1) as f64 * 0.01, 0.9, 1.1, 0.01)
            .unwrap();
        let s = circle.status((k + 1) as f64 * 0.01);
        assert!(s.heading_std_rad > h, "step {k}");
        h = s.heading_std_rad;
    }
}

/// Result of one simulated run on the circle with noise matching the filter's model.
struct Run {
    nees_final: f64,
    sq_err_ekf: f64,
    sq_err_gps: f64,
    n_err: usize,
    rejected: u64,
}

/// Truth: wheels 0.9 / 1.1 m/s (circle of radius 2.5 m) with the model's heading random
/// walk; encoders report truth + the model's wheel noise at 100 Hz; GPS with σ = 0.1 m at
/// 5 Hz arrives 0.1 s after its epoch. The start is drawn from the filter's prior.
fn run_circle(seed: u64, seconds: f64) -> Run {
    let p = params();
    let mut rng = Rng::new(seed);
    let (dt, sigma_gps, latency_steps) = (0.01, 0.1, 10usize);
    let mut truth = Vector3::new(
        p.initial_std_m * rng.normal(),
        p.initial_std_m * rng.normal(),
        p.initial_heading_std_rad * rng.normal(),
    );
    let mut ekf = Ekf::new(p, Pose2::default(), 0.0).unwrap();
    let steps = (seconds / dt).round() as usize;
    let mut pending: [(usize, f64, f64, f64); 4] = [(usize::MAX, 0.0, 0.0, 0.0); 4];
    let (mut sq_err_ekf, mut sq_err_gps, mut n_err) = (0.0, 0.0, 0);
    let (vl, vr) = (0.9, 1.1);
    for k in 1..=steps {
        let t = k as f64 * dt;
        // Truth over the interval, then its heading walk.
        let (v, w) = (0.5 * (vl + vr), (vr - vl) / B);
        let a = arc(truth[2], v, w, dt);
        truth = Vector3::new(
            truth[0] + a.dx,
            truth[1] + a.dy,
            truth[2] + w * dt + p.heading_random_walk_rad_per_sqrt_s * dt.sqrt() * rng.normal(),
        );
        let sl = p.wheel_speed_noise_mps + p.wheel_speed_noise_frac * vl;
        let sr = p.wheel_speed_noise_mps + p.wheel_speed_noise_frac * vr;
        let ml = vl + sl * rng.normal();
        let mr = vr + sr * rng.normal();
        ekf.predict(t, ml, mr, dt).unwrap();
        if k % 20 == 0 {
            let fix = (
                k + latency_steps,
                t,
                truth[0] + sigma_gps * rng.normal(),
                truth[1] + sigma_gps * rng.normal(),
            );
            let slot = pending.iter_mut().find(|s| s.0 == usize::MAX).unwrap();
            *slot = fix;
            if t > 5.0 {
                sq_err_gps += (fix.2 - truth[0]).powi(2) + (fix.3 - truth[1]).powi(2);
            }
        }
        for s in pending.iter_mut() {
            if s.0 == k {
                let outcome = ekf.update_gps(s.1, s.2, s.3, sigma_gps);
                assert!(
                    matches!(
                        outcome,
                        UpdateOutcome::Accepted { .. } | UpdateOutcome::Outlier { .. }
                    ),
                    "{outcome:?}"
                );
                s.0 = usize::MAX;
                if t > 5.0 {
                    let e = ekf.pose();
                    sq_err_ekf += (e.x - truth[0]).powi(2) + (e.y - truth[1]).powi(2);
                    n_err += 1;
                }
            }
        }
    }
    let e = ekf.pose();
    let err = Vector3::new(e.x - truth[0], e.y - truth[1], wrap(e.theta - truth[2]));
    let nees = (err.transpose() * ekf.covariance().try_inverse().unwrap() * err)[0];
    Run {
        nees_final: nees,
        sq_err_ekf,
        sq_err_gps,
        n_err,
        rejected: ekf.status(seconds).rejected_fixes,
    }
}

#[test]
fn ekf_beats_raw_gps_and_is_consistent_on_a_noisy_circle() {
    // 100 independent runs of 30 s. Consistency (Bar-Shalom, Li & Kirubarajan 2001,
    // §5.4): with the truth drawn from the model, the final NEES of each run is χ²(3), so
    // their sum over M runs is χ²(3M); it must lie in the two-sided 99 % band.
    let m = 100;
    let (mut nees_sum, mut sq_ekf, mut sq_gps, mut n, mut rejected) = (0.0, 0.0, 0.0, 0, 0);
    for seed in 0..m {
        let r = run_circle(1000 + seed, 30.0);
        nees_sum += r.nees_final;
        sq_ekf += r.sq_err_ekf;
        sq_gps += r.sq_err_gps;
        n += r.n_err;
        rejected += r.rejected;
    }
    let k = 3.0 * m as f64;
    let (lo, hi) = (chi2_quantile(k, -2.576), chi2_quantile(k, 2.576));
    let anees = nees_sum / m as f64;
    let rms_ekf = (sq_ekf / n as f64).sqrt();
    let rms_gps = (sq_gps / n as f64).sqrt();
    eprintln!(
        "ANEES {anees:.3} (band {:.3}..{:.3}); RMS ekf {rms_ekf:.4} m, gps {rms_gps:.4} m, \
         ratio {:.3}; rejected {rejected} of {n}",
        lo / m as f64,
        hi / m as f64,
        rms_ekf / rms_gps
    );
    assert!(nees_sum > lo && nees_sum < hi, "ANEES {anees}");
    // Raw GPS error RMS is σ·√2 = 0.141 m; odometry good to ~1 cm over a few fixes lets
    // the filter average ~10 of them, √10 ≈ 3: require at least a factor 2.5 (measured 3.4).
    assert!(rms_ekf < 0.4 * rms_gps, "{rms_ekf} vs {rms_gps}");
    // The 99.9 % gate rejects about 1 good fix in 1000.
    assert!((rejected as f64) < 0.005 * n as f64, "{rejected} of {n}");
}

/// Drives a circle (wheels 0.95 / 1.05 m/s: v = 1, ω = 0.2, radius 5 m) and offers noisy
/// fixes and headings of it, each `latency` steps after its epoch.
fn drive_with_fixes(latency: usize) -> Ekf {
    let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
    let dt = 0.01;
    let mut rng = Rng::new(5);
    let truth = |t: f64| {
        (
            5.0 * (0.2 * t).sin(),
            5.0 * (1.0 - (0.2 * t).cos()),
            0.2 * t,
        )
    };
    // (arrival step, epoch, east, north) and (arrival step, epoch, heading).
    let mut fixes = Vec::new();
    let mut headings = Vec::new();
    for k in 1..=300usize {
        let t = k as f64 * dt;
        let (x, y, th) = truth(t);
        if k % 20 == 0 {
            fixes.push((
                k + latency,
                t,
                x + 0.03 * rng.normal(),
                y + 0.03 * rng.normal(),
            ));
            // A heading for the same entry, arriving at the same step.
            headings.push((k + latency, t, th + 0.01 * rng.normal()));
        }
        if k % 20 == 7 {
            // An epoch between encoder samples.
            let (_, _, th) = truth(t - 0.004);
            headings.push((k + latency, t - 0.004, th + 0.01 * rng.normal()));
        }
    }
    // Drive on past the last epoch so that every late measurement arrives.
    for k in 1..=320usize {
        let t = k as f64 * dt;
        ekf.predict(t, 0.95, 1.05, dt).unwrap();
        // Headings are offered before fixes: the filter must apply both in its own fixed
        // order (GPS, then heading) whatever the arrival order.
        for h in headings.iter().filter(|h| h.0 == k) {
            let o = ekf.update_heading(h.1, h.2, 0.05);
            assert!(o.is_accepted(), "{o:?}");
        }
        for f in fixes.iter().filter(|f| f.0 == k) {
            let o = ekf.update_gps(f.1, f.2, f.3, 0.05);
            assert!(o.is_accepted(), "{o:?}");
        }
    }
    ekf
}

#[test]
fn ekf_late_fix_equals_fix_at_its_epoch() {
    // Retrodiction: fixes and headings delivered 0.1 s (10 steps) late must give the state
    // of a replay where each arrives right at its epoch, up to rounding (1e-9; the same
    // operations run in the same order, and measured the two are bit-identical).
    let late = drive_with_fixes(10);
    let prompt = drive_with_fixes(0);
    let (a, b) = (late.pose(), prompt.pose());
    assert!(
        (a.x - b.x).abs() < 1e-9 && (a.y - b.y).abs() < 1e-9,
        "{a:?} {b:?}"
    );
    assert!((a.theta - b.theta).abs() < 1e-9, "{a:?} {b:?}");
    assert!((late.covariance() - prompt.covariance()).abs().max() < 1e-9);
    assert_eq!(late.status(3.2).accepted_fixes, 15);
}

#[test]
fn ekf_late_fix_agreeing_with_its_epoch_does_not_pull_back() {
    // Driving east at 1 m/s with exact odometry; a fix for t = 1.0 at x = 1.0 arriving
    // at t = 1.5 agrees with the estimate then, so x stays 1.5 (a filter comparing it with
    // the current estimate would pull x back towards 1.0).
    let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
    for k in 0..150 {
        ekf.predict((k + 1) as f64 * 0.01, 1.0, 1.0, 0.01).unwrap();
    }
    assert!(ekf.update_gps(1.0, 1.0, 0.0, 0.05).is_accepted());
    assert!((ekf.pose().x - 1.5).abs() < 1e-9, "{:?}", ekf.pose());
    assert!(ekf.pose().y.abs() < 1e-12);
}

fn converged_on_a_line() -> Ekf {
    let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
    let mut rng = Rng::new(9);
    for k in 1..=1000usize {
        let t = k as f64 * 0.01;
        ekf.predict(t, 1.0, 1.0, 0.01).unwrap();
        if k % 20 == 0 {
            let o = ekf.update_gps(t, t + 0.02 * rng.normal(), 0.02 * rng.normal(), 0.02);
            assert!(o.is_accepted(), "{o:?}");
        }
    }
    ekf
}

#[test]
fn ekf_outlier_is_gated_and_counted() {
    // After 10 s of RTK fixes (σ = 2 cm) the position std is a few cm, so a fix 5 m off
    // has d² in the thousands, far above 13.8: rejected, counted, state untouched.
    let mut ekf = converged_on_a_line();
    ekf.predict(10.01, 1.0, 1.0, 0.01).unwrap();
    let before = (ekf.pose(), ekf.covariance());
    let o = ekf.update_gps(10.01, 10.01, 5.0, 0.02);
    assert!(
        matches!(o, UpdateOutcome::Outlier { nis } if nis > 1000.0),
        "{o:?}"
    );
    assert_eq!(ekf.status(10.01).rejected_fixes, 1);
    assert_eq!((ekf.pose(), ekf.covariance()), before);
    // A good fix for the same epoch still goes in.
    assert!(ekf.update_gps(10.01, 10.01, 0.0, 0.02).is_accepted());
    assert_eq!(ekf.status(10.01).rejected_fixes, 1);
}

#[test]
fn ekf_gps_lost_after_timeout() {
    // Timeout 1 s: the last fix has epoch 10.0, so at 10.9 GPS is fine, at 11.1 lost; the
    // position std then grows past the 0.3 m alarm after long enough dead reckoning.
    let mut ekf = converged_on_a_line();
    let mut k = 1000usize;
    let mut lost_at = None;
    let mut alarm_at = None;
    while k < 100_000 && alarm_at.is_none() {
        k += 1;
        let t = k as f64 * 0.01;
        ekf.predict(t, 1.0, 1.0, 0.01).unwrap();
        let s = ekf.status(t);
        assert_eq!(s.time_since_gps_s, t - 10.0);
        if s.gps_lost && lost_at.is_none() {
            lost_at = Some(t);
        }
        if s.covariance_growing {
            alarm_at = Some(t);
        }
    }
    let lost_at = lost_at.unwrap();
    assert!(lost_at > 11.0 && lost_at < 11.0 + 0.011, "{lost_at}");
    assert!(alarm_at.unwrap() > lost_at);
    // Before the first fix the clock runs from t0.
    let fresh = Ekf::new(params(), Pose2::default(), 5.0).unwrap();
    assert!(!fresh.status(5.9).gps_lost && fresh.status(6.1).gps_lost);
}

#[test]
fn ekf_fix_older_than_history_or_from_future_is_rejected() {
    let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
    for k in 1..=1000usize {
        ekf.predict(k as f64 * 0.01, 1.0, 1.0, 0.01).unwrap();
    }
    // History covers the last 512 steps, (4.88, 10.0].
    let before = ekf.pose();
    assert_eq!(ekf.update_gps(4.0, 4.0, 0.0, 0.1), UpdateOutcome::TooOld);
    assert_eq!(
        ekf.update_gps(10.5, 10.5, 0.0, 0.1),
        UpdateOutcome::FromFuture
    );
    assert_eq!(ekf.status(10.0).dropped_fixes, 2);
    assert_eq!(ekf.pose(), before);
    assert!(ekf.update_gps(4.9, 4.9, 0.0, 0.1).is_accepted());
    assert_eq!(ekf.update_gps(4.9, 4.9, 0.0, 0.1), UpdateOutcome::Duplicate);
}

#[test]
fn ekf_heading_innovation_is_wrapped() {
    // Estimate π − 0.01, measurement −π + 0.01: the error is +0.02 rad, not −2π + 0.02.
    let mut p = params();
    p.initial_heading_std_rad = 0.05;
    let start = Pose2 {
        theta: std::f64::consts::PI - 0.01,
        ..Pose2::default()
    };
    let mut ekf = Ekf::new(p, start, 0.0).unwrap();
    let o = ekf.update_heading(0.0, -std::f64::consts::PI + 0.01, 0.05);
    // Equal variances: the posterior is half-way, at π (or −π after wrapping).
    assert!(matches!(o, UpdateOutcome::Accepted { nis } if (nis - 0.08).abs() < 1e-9));
    assert!(wrap(ekf.pose().theta - std::f64::consts::PI).abs() < 1e-9);
    assert!((ekf.covariance()[(2, 2)] - 0.05f64.powi(2) / 2.0).abs() < 1e-12);
}

#[test]
fn ekf_params_errors_name_the_field() {
    let mut p = params();
    p.track_width_m = -3.0;
    let e = p.validate().unwrap_err();
    assert!(
        e.to_string()
            .starts_with("estimator.ekf.track_width_m must be > 0, got -3"),
        "{e}"
    );
    let mut p = params();
    p.wheel_speed_noise_frac = f64::NAN;
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .contains("wheel_speed_noise_frac"));
    let mut p = params();
    p.gate_chi2 = 0.0;
    assert!(Ekf::new(p, Pose2::default(), 0.0)
        .unwrap_err()
        .to_string()
        .contains("gate_chi2"));
    let bad = Pose2 {
        x: f64::INFINITY,
        ..Pose2::default()
    };
    assert!(Ekf::new(params(), bad, 0.0).is_err());
}

#[derive(Debug, Clone)]
enum Op {
    Predict(f64, f64, f64),
    Gps(f64, f64, f64, f64),
    Heading(f64, f64, f64),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        (-50.0..50.0f64, -50.0..50.0f64, 0.0..1.0f64).prop_map(|(l, r, d)| Op::Predict(l, r, d)),
        (0.0..2.0f64, -1e4..1e4f64, -1e4..1e4f64, 1e-4..100.0f64)
            .prop_map(|(a, e, n, s)| Op::Gps(a, e, n, s)),
        (0.0..2.0f64, -10.0..10.0f64, 1e-4..10.0f64).prop_map(|(a, h, s)| Op::Heading(a, h, s)),
    ]
}

fn finite(ekf: &Ekf) -> bool {
    let p = ekf.pose();
    p.x.is_finite()
        && p.y.is_finite()
        && p.theta.is_finite()
        && ekf.covariance().iter().all(|v| v.is_finite())
}

proptest! {
    #[test]
    fn ekf_never_nan_for_finite_input(ops in proptest::collection::vec(op(), 1..200)) {
        let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        let mut t = 0.0;
        for o in ops {
            match o {
                Op::Predict(l, r, d) => {
                    t += d;
                    prop_assert!(ekf.predict(t, l, r, d).is_ok());
                }
                Op::Gps(age, e, n, s) => {
                    ekf.update_gps(t - age, e, n, s);
                }
                Op::Heading(age, h, s) => {
                    ekf.update_heading(t - age, h, s);
                }
            }
            prop_assert!(finite(&ekf), "{:?}", ekf);
            let c = ekf.covariance();
            prop_assert!(c[(0, 0)] >= 0.0 && c[(1, 1)] >= 0.0 && c[(2, 2)] >= 0.0);
            prop_assert!((-std::f64::consts::PI..=std::f64::consts::PI).contains(&ekf.pose().theta));
        }
    }

    #[test]
    fn ekf_rejects_non_finite_input(which in 0usize..4, bad in prop_oneof![
        Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)
    ]) {
        let mut ekf = Ekf::new(params(), Pose2::default(), 0.0).unwrap();
        ekf.predict(0.01, 1.0, 1.0, 0.01).unwrap();
        let before = (ekf.pose(), ekf.covariance());
        let mut args = [0.02, 1.0, 1.0, 0.01];
        args[which] = bad;
        prop_assert!(ekf.predict(args[0], args[1], args[2], args[3]).is_err());
        let mut g = [0.01, 0.01, 0.0, 0.1];
        g[which] = bad;
        prop_assert_eq!(ekf.update_gps(g[0], g[1], g[2], g[3]), UpdateOutcome::Invalid);
        let mut h = [0.01, 0.0, 0.1];
        h[which % 3] = bad;
        prop_assert_eq!(ekf.update_heading(h[0], h[1], h[2]), UpdateOutcome::Invalid);
        prop_assert_eq!((ekf.pose(), ekf.covariance()), before);
    }
}
