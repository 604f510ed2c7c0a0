//! What a field brings, judged period by period against the simulator's truth: an RTK-float
//! window on the wet circle (`configs/field-float.toml`) and a wet patch on a row
//! (`configs/wet-patch.toml`). Every run is a deterministic lockstep simulation
//! (`furrow_runtime::sim::simulate_with`), so each threshold below is reproducible.

use std::path::Path;

use furrow_control::reference::cross_track;
use furrow_control::Scenario;
use furrow_log::{LogWriter, Step};

/// One period of a run: the time, the truth's cross-track, the estimate's position error
/// and the estimate's mean wheel slip.
#[derive(Clone, Copy, Debug)]
struct Sample {
    t: f64,
    truth_x: f64,
    cross_track: f64,
    estimate_error: f64,
    slip: f64,
    v: f64,
}

fn run(config: &str, sets: &[&str]) -> Vec<Sample> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario = Scenario::load(&root.join(config), &sets).expect("scenario loads");
    let origin = scenario.config.sim.origin_ns();
    let path = scenario.path.clone();
    let mut hint = 0.0;
    let mut out = Vec::new();
    furrow_runtime::sim::simulate_with(&scenario, None::<LogWriter<std::fs::File>>, |s: &Step| {
        let truth = s.truth.expect("the simulator reports its truth");
        hint = path.project(truth.x, truth.y, Some(hint));
        out.push(Sample {
            t: (s.pose.valid_ns.saturating_sub(origin)) as f64 * 1e-9,
            truth_x: truth.x,
            cross_track: cross_track(path.as_ref(), truth.x, truth.y, hint),
            estimate_error: (s.pose.x - truth.x).hypot(s.pose.y - truth.y),
            slip: 0.5 * (s.pose.slip_left + s.pose.slip_right),
            v: truth.v,
        });
    })
    .expect("the run completes");
    out
}

/// The `q` quantile (nearest rank) of `xs`' absolute values.
fn quantile(xs: impl Iterator<Item = f64>, q: f64) -> f64 {
    let mut v: Vec<f64> = xs.map(f64::abs).collect();
    assert!(!v.is_empty(), "no samples in the window");
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

fn within(samples: &[Sample], from: f64, to: f64) -> impl Iterator<Item = &Sample> {
    samples.iter().filter(move |s| s.t >= from && s.t < to)
}

const FLOAT: &str = "configs/field-float.toml";
/// The float window of `field-float.toml` (its `[[events]]` entry).
const FLOAT_FROM: f64 = 30.0;
const FLOAT_TO: f64 = 50.0;

/// Through the 20 s RTK-float window (σ 0.1 m at 5 Hz) the estimate stays within 5 cm (p95)
/// and 15 cm (max) of the truth: the fixes are weighted by their σ (ten times the RTK one),
/// so each moves the pose by a few millimetres, and the wheels and the gyro with their
/// estimated slip carry it between them. A filter that took the float fixes as RTK ones
/// would follow their 10 cm noise; one that dropped them would drift with the slip.
#[test]
fn float_window_keeps_the_estimate_within_5cm() {
    let s = run(FLOAT, &[]);
    let p95 = quantile(
        within(&s, FLOAT_FROM, FLOAT_TO).map(|s| s.estimate_error),
        0.95,
    );
    let max = quantile(
        within(&s, FLOAT_FROM, FLOAT_TO).map(|s| s.estimate_error),
        1.0,
    );
    eprintln!("field-float window: estimate error p95 {p95:.4} m, max {max:.4} m");
    assert!(
        p95 <= 0.05,
        "estimate error p95 {p95} m over the float window"
    );
    assert!(
        max <= 0.15,
        "estimate error max {max} m over the float window"
    );
}

/// Every law but the paper's literal one, on the float window: the best keeps the truth within
/// 5 cm (p95) of the circle. The whole run, each keeps the pose within 0.3 m of the truth
/// once it has started (the first second is the filter's convergence from the start pose)
/// and is still driving at the end (it never stops for good).
#[test]
fn float_window_best_law_tracks_within_5cm() {
    let mut best = f64::INFINITY;
    for law in ["smc", "smc_adaptive", "kanayama"] {
        let k = format!("controller.kind={law}");
        let s = run(FLOAT, &[&k]);
        let p95 = quantile(
            within(&s, FLOAT_FROM, FLOAT_TO).map(|s| s.cross_track),
            0.95,
        );
        let worst = quantile(
            within(&s, 1.0, f64::INFINITY).map(|s| s.estimate_error),
            1.0,
        );
        let end_speed = s.last().expect("samples").v;
        eprintln!(
            "field-float {law}: window cross-track p95 {p95:.4} m, estimate error max {worst:.4} m, final speed {end_speed:.3} m/s"
        );
        assert!(worst <= 0.3, "{law}: the pose was {worst} m off the truth");
        assert!(
            end_speed > 0.5,
            "{law}: stopped ({end_speed} m/s at the end)"
        );
        best = best.min(p95);
    }
    assert!(
        best <= 0.05,
        "best cross-track p95 {best} m over the float window"
    );
}

const PATCH: &str = "configs/wet-patch.toml";
/// The patch of `wet-patch.toml`: slip ×3 from 20 m to 35 m of the row (along x).
const PATCH_FROM: f64 = 20.0;
const PATCH_TO: f64 = 35.0;
/// The plant's slip there: the wet ground's 5 % times 3.
const PATCH_SLIP: f64 = 0.15;

fn over_patch(s: &[Sample]) -> impl Iterator<Item = &Sample> {
    s.iter()
        .filter(|s| s.truth_x >= PATCH_FROM && s.truth_x < PATCH_TO)
}

/// On the patch the adaptive law keeps at most half of the cross-track p95 that smc keeps
/// without adaptation (the filter with the pose states only, `estimate_slip = false`, and the
/// plain law): the latter's odometry runs 15 % fast and its heading drifts with the slip
/// between fixes.
#[test]
fn wet_patch_adaptive_halves_the_cross_track() {
    let plain = run(
        PATCH,
        &["controller.kind=smc", "estimator.estimate_slip=false"],
    );
    let adaptive = run(PATCH, &["controller.kind=smc_adaptive"]);
    let p_plain = quantile(over_patch(&plain).map(|s| s.cross_track), 0.95);
    let p_adaptive = quantile(over_patch(&adaptive).map(|s| s.cross_track), 0.95);
    eprintln!(
        "wet patch: smc without adaptation p95 {p_plain:.4} m, smc_adaptive {p_adaptive:.4} m"
    );
    assert!(
        p_adaptive <= 0.5 * p_plain,
        "smc_adaptive {p_adaptive} m against smc {p_plain} m"
    );
}

/// The online slip estimate reaches the plant's 15 % within 20 % over the patch's last 5 m
/// (the first 10 m are its convergence, at the 0.005/√s random walk the filter admits).
#[test]
fn wet_patch_slip_estimate_converges_within_20_percent() {
    let s = run(PATCH, &["controller.kind=smc_adaptive"]);
    let tail: Vec<f64> = s
        .iter()
        .filter(|s| s.truth_x >= PATCH_TO - 5.0 && s.truth_x < PATCH_TO)
        .map(|s| s.slip)
        .collect();
    assert!(!tail.is_empty(), "the robot never reached the patch's end");
    for slip in &tail {
        assert!(
            (slip - PATCH_SLIP).abs() <= 0.2 * PATCH_SLIP,
            "slip estimate {slip} against the plant's {PATCH_SLIP}"
        );
    }
    let lo = tail.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = tail.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    eprintln!("wet patch: slip estimate over the last 5 m {lo:.4}..{hi:.4}");
}
