//! `furrow sim` on the shipped scenarios: the paper's results and its defects, reproduced, and
//! the better controllers beating it.

mod common;
use common::{fresh_dir, num, sim};

#[test]
fn paper_circle_reproduces_the_papers_order_of_error() {
    let out = fresh_dir("paper_circle");
    let s = sim("configs/paper-circle.toml", &out, &[]);
    let max = num(&s, "/position_error_m/max");
    // The paper reports a maximum trajectory error of 0.01 m after the transient (Fig. 6).
    // Tolerance: the same order of magnitude, 0.002..0.02 m; the literal sgn chatters with
    // k1·dt = 0.05 rad per step, so the residual depends on the discretisation the paper does
    // not state.
    assert!(
        (0.002..=0.02).contains(&max),
        "max position error after settle {max}"
    );
    eprintln!("paper-circle: max position error after 5 s = {max} m");
}

#[test]
fn row_offset_xue2018_keeps_it_while_smc_and_kanayama_remove_it() {
    let out = fresh_dir("row_xue");
    let s = sim("configs/row-offset.toml", &out, &[]);
    // Defect 1 of the paper: nothing in its law sees y_e when x_e = θ_e = 0.
    let y = num(&s, "/final/y_e").abs();
    assert!(y >= 0.25, "xue2018 final |y_e| {y}");
    for kind in ["smc", "kanayama"] {
        let out = fresh_dir(&format!("row_{kind}"));
        let set = format!("controller.kind={kind}");
        let s = sim("configs/row-offset.toml", &out, &[&set]);
        let y = num(&s, "/final/y_e").abs();
        assert!(y < 0.01, "{kind} final |y_e| {y}");
    }
}

#[test]
fn field_circle_smc_tracks_better_than_xue2018() {
    let out = fresh_dir("field_xue");
    let xue = num(
        &sim("configs/field-circle-7m.toml", &out, &[]),
        "/cross_track_error_m/p95",
    );
    let out = fresh_dir("field_smc");
    let smc = num(
        &sim(
            "configs/field-circle-7m.toml",
            &out,
            &["controller.kind=smc"],
        ),
        "/cross_track_error_m/p95",
    );
    eprintln!("field-circle-7m cross-track p95: xue2018 {xue} m, smc {smc} m");
    assert!(smc < xue, "smc p95 {smc} should be below xue2018 p95 {xue}");
}

#[test]
fn same_config_twice_gives_identical_bytes() {
    let a = fresh_dir("determinism_a");
    let b = fresh_dir("determinism_b");
    // The field scenario exercises every random source (GPS noise) and the estimator.
    sim("configs/field-circle-7m.toml", &a, &["sim.duration_s=20"]);
    sim("configs/field-circle-7m.toml", &b, &["sim.duration_s=20"]);
    for f in ["run.mcap", "summary.json"] {
        let x = std::fs::read(a.join(f)).unwrap();
        let y = std::fs::read(b.join(f)).unwrap();
        assert!(!x.is_empty());
        assert!(x == y, "{f} differs between two runs of the same config");
    }
    // And a different seed does change the log (the test could otherwise pass vacuously).
    let c = fresh_dir("determinism_c");
    sim(
        "configs/field-circle-7m.toml",
        &c,
        &["sim.duration_s=20", "sim.seed=8"],
    );
    assert_ne!(
        std::fs::read(a.join("run.mcap")).unwrap(),
        std::fs::read(c.join("run.mcap")).unwrap()
    );
}

#[test]
fn paper_residuals_match_the_closed_form_of_the_error_dynamics() {
    // With the boundary layer θ_e stays 0, so ω = ω_r, ẋ_e ≈ −k3·x_e and ẏ_e = −ω·x_e: the
    // lateral error ends at y_e = −∫ω_r(t)·x_e(t) dt with x_e = x0·e^{−k3 t}, x0 = 0.5, k3 = 50.
    let sat = ["controller.switching=sat", "controller.phi=0.05"];

    // Circle, ω_r = 1: y_e = −ω_r·x0/k3 = −0.01 m. The control is held over each 1 ms period
    // while x_e decays with k3·dt = 0.05, which shortens ∫x_e by (1 − e^{−0.05})/0.05 = 0.9754.
    let out = fresh_dir("paper_circle_sat");
    let y = num(&sim("configs/paper-circle.toml", &out, &sat), "/final/y_e");
    let (omega_r, x0, k3) = (1.0, 0.5, 50.0);
    let expected = -omega_r * x0 / k3 * (1.0 - (-0.05f64).exp()) / 0.05;
    assert!(
        (y - expected).abs() < 0.02 * expected.abs(),
        "circle y_e {y}, closed form {expected}"
    );

    // Sine, starting at an inflection: ω_r(t) ≈ ω̇_r·t with ω̇_r = v_r²·dκ/ds = 0.25·(−0.25)
    // (y = sin x: dκ/dx = −2^{−3/2} at x = 0, ds/dx = √2), so y_e = −ω̇_r·x0/k3² = 1.25e-5 m.
    // 10 %: the curvature is only linear in t near the start and the same hold effect applies.
    let out = fresh_dir("paper_sine_sat");
    let y = num(&sim("configs/paper-sine.toml", &out, &sat), "/final/y_e");
    let expected = 0.0625 * 0.5 / 2500.0;
    assert!(
        (y - expected).abs() < 0.1 * expected,
        "sine y_e {y}, closed form {expected}"
    );
}

#[test]
fn waypoint_rows_are_followed_within_rtk_guidance_accuracy() {
    // Two rows and a headland turn from a CSV, on wet ground with 5 Hz RTK and odometry. RTK
    // auto-steer is sold on ±2.5 cm pass-to-pass; 5 cm at p95 (turn included) is the bar here.
    let out = fresh_dir("field_rows");
    let s = sim("configs/field-rows.toml", &out, &[]);
    let p95 = num(&s, "/cross_track_error_m/p95");
    assert!(p95 < 0.05, "smc cross-track p95 on the rows {p95}");
    assert_eq!(s["reference"], "polyline");
}
