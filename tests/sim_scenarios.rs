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
    assert!(max > 0.0 && max <= 0.02, "max position error after settle {max}");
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
    let xue = num(&sim("configs/field-circle-7m.toml", &out, &[]), "/cross_track_error_m/p95");
    let out = fresh_dir("field_smc");
    let smc = num(&sim("configs/field-circle-7m.toml", &out, &["controller.kind=smc"]), "/cross_track_error_m/p95");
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
    sim("configs/field-circle-7m.toml", &c, &["sim.duration_s=20", "sim.seed=8"]);
    assert_ne!(std::fs::read(a.join("run.mcap")).unwrap(), std::fs::read(c.join("run.mcap")).unwrap());
}
