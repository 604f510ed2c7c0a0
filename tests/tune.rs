//! `furrow tune`: CMA-ES over gains on the simulator, judged on held-out seeds.

mod common;

use common::{fails_with, fresh_dir, furrow};
use serde_json::Value;
use std::path::Path;

fn tune(out: &Path, args: &[&str]) -> Value {
    let mut a = vec!["tune"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--out", out.to_str().unwrap(), "--quiet"]);
    let o = furrow(&a);
    assert!(
        o.status.success(),
        "furrow {a:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(out.join("tune.json")).unwrap()).unwrap()
}

fn held_out_p95(t: &Value, which: &str) -> f64 {
    let runs = t[which]["runs"].as_array().unwrap();
    runs.iter()
        .map(|r| r["cross_track_p95_m"].as_f64().unwrap())
        .sum::<f64>()
        / runs.len() as f64
}

/// smc on field-rows, three tuning seeds, 200 evaluations: the tuned gains beat the defaults
/// by 15 % or more of cross-track p95 on four seeds the search never saw, or the defaults
/// are within 5 % of the best found (the two acceptable outcomes); the held-out
/// figures are recomputed here from the runs `tune.json` lists. The same command twice gives
/// the same files, bit for bit.
#[test]
fn tuning_smc_on_field_rows_improves_held_out_seeds_or_says_the_defaults_are_there() {
    let (d, again) = (fresh_dir("tune_smc"), fresh_dir("tune_smc_again"));
    let args = [
        "configs/field-rows.toml",
        "--param",
        "controller.k1=0.05..5",
        "--param",
        "controller.k2=0.2..20",
        "--param",
        "controller.k3=0.2..20",
        "--param",
        "controller.c=0.2..20",
        "--seeds",
        "3",
        "--held-out",
        "4",
        "--budget",
        "200",
    ];
    let t = tune(&d, &args);
    tune(&again, &args);
    for f in [
        "tune.json",
        "history.json",
        "best.toml",
        "report.md",
        "convergence.svg",
    ] {
        assert_eq!(
            std::fs::read(d.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f} differs between two runs with the same seed"
        );
    }
    assert!(t["evaluations"].as_u64().unwrap() <= 200);
    assert_eq!(t["held_out_seeds"].as_array().unwrap().len(), 4);
    let (start, best) = (
        held_out_p95(&t, "start_held_out"),
        held_out_p95(&t, "best_held_out"),
    );
    println!(
        "held-out p95: defaults {start:.5} m, tuned {best:.5} m; {}",
        t["verdict"]
    );
    // The gap on the tuning seeds, recomputed from the runs listed.
    let (s_tune, b_tune) = (held_out_p95(&t, "start"), held_out_p95(&t, "best"));
    match t["verdict"]["verdict"].as_str().unwrap() {
        "improved" => assert!(best <= 0.85 * start, "{start} → {best}"),
        "already_within" => assert!(s_tune <= 1.05 * b_tune, "{s_tune} against {b_tune}"),
        "start_is_best" => assert!(s_tune <= b_tune, "{s_tune} against {b_tune}"),
        v => panic!("verdict {v}: {:#}", t["verdict"]),
    }
    let toml_text = std::fs::read_to_string(d.join("best.toml")).unwrap();
    let best_toml: toml::Value = toml::from_str(&toml_text).unwrap();
    assert!(
        best_toml["controller"]["k1"].as_float().is_some(),
        "{toml_text}"
    );
    for f in ["history.json", "convergence.svg", "report.md"] {
        assert!(d.join(f).exists(), "{f}");
    }
}

/// The paper's law on its own field test: its k1, k2, k3 and φ tuned bring the cross-track
/// p95 under 10 cm on held-out seeds (from 0.42 m with the paper's gains); the same options
/// give the same search, bit for bit, and another search seed another search.
#[test]
fn tuning_xue2018_on_the_field_circle_brings_it_under_ten_centimetres_and_repeats() {
    let args = [
        "configs/field-circle-7m.toml",
        "--param",
        "controller.k1=0.01..100",
        "--param",
        "controller.k2=0.1..100",
        "--param",
        "controller.k3=0.1..100",
        "--param",
        "controller.phi=0.01..3",
        "--seeds",
        "3",
        "--budget",
        "200",
    ];
    let (a, b, c) = (
        fresh_dir("tune_xue_a"),
        fresh_dir("tune_xue_b"),
        fresh_dir("tune_xue_c"),
    );
    let t = tune(&a, &args);
    tune(&b, &args);
    let mut other = args.to_vec();
    other.extend(["--seed", "2"]);
    tune(&c, &other);
    assert_ne!(
        std::fs::read(a.join("history.json")).unwrap(),
        std::fs::read(c.join("history.json")).unwrap(),
        "the search seed changes nothing"
    );
    let p95 = held_out_p95(&t, "best_held_out");
    println!(
        "xue2018 tuned: held-out p95 {p95:.4} m, best {}",
        t["best"]["values"]
    );
    assert!(p95 < 0.10, "{p95}");
    for f in ["tune.json", "history.json", "best.toml", "report.md"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between two runs with the same seed"
        );
    }
}

/// Every bad option is refused with what and where, before any simulation or file.
#[test]
fn bad_options_are_refused_before_any_work() {
    let d = fresh_dir("tune_bad");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let rows = "configs/field-rows.toml";
    for (args, expected) in [
        (
            vec![rows, "--param", "controller.k1=1..1"],
            vec!["controller.k1", "empty"],
        ),
        (
            vec![rows, "--param", "controller.k1=5..1"],
            vec!["controller.k1", "inverted"],
        ),
        (
            vec![rows, "--param", "controller.kx=1..5"],
            vec!["controller.kx", "smc", "does not read"],
        ),
        (
            vec![rows, "--param", "controller.k9=1..5"],
            vec!["controller.k9"],
        ),
        (
            vec![rows, "--param", "controller.k1=-1..5"],
            vec!["controller.k1", "-1"],
        ),
        (
            vec![rows, "--param", "controller.k1=0.1..5", "--budget", "0"],
            vec!["--budget 0"],
        ),
        (
            vec![rows, "--param", "controller.k1=0.1..5", "--budget", "3"],
            vec!["--budget 3", "generation"],
        ),
        (
            vec![
                rows,
                "--param",
                "controller.k1=0.1..5",
                "--objective",
                "speed",
            ],
            vec!["--objective", "speed"],
        ),
        (
            vec!["configs/nope.toml", "--param", "controller.k1=0.1..5"],
            vec!["configs/nope.toml"],
        ),
    ] {
        let mut a = vec!["tune"];
        a.extend(args);
        a.extend(["--out", o]);
        fails_with(&a, &expected);
    }
    let foreign = d.join("foreign.mcap");
    common::foreign_mcap(&foreign);
    fails_with(
        &[
            "tune",
            foreign.to_str().unwrap(),
            "--param",
            "controller.k1=0.1..5",
            "--out",
            o,
        ],
        &["foreign.mcap", "furrow.config"],
    );
    assert!(!out.exists(), "an output directory was created");
}

/// From a log, the tuning runs on the plant identified from it and writes that plant.
#[test]
fn a_log_is_tuned_on_its_identified_plant() {
    let d = fresh_dir("tune_log");
    common::sim(
        "configs/field-circle-7m.toml",
        &d.join("run"),
        &["controller.kind=smc"],
    );
    let out = d.join("tune");
    let t = tune(
        &out,
        &[
            d.join("run/run.mcap").to_str().unwrap(),
            "--param",
            "controller.k2=0.5..8",
            "--seeds",
            "1",
            "--held-out",
            "1",
            "--budget",
            "12",
        ],
    );
    assert!(t["evaluations"].as_u64().unwrap() >= 4);
    // The identified plant (the log's: wet, 5 % slip on both wheels, 0.1 s lag) is written and
    // is what the runs used: the start's runs differ from the same gains on the config's own
    // plant only by the identified values' last digits.
    let plant: toml::Value =
        toml::from_str(&std::fs::read_to_string(out.join("plant.toml")).unwrap()).unwrap();
    let tau = plant["plant"]["motor_time_constant_s"].as_float().unwrap();
    assert!((tau - 0.1).abs() < 0.005, "{tau}");
    let slip = plant["plant"]["slip_ratio_left"].as_float().unwrap();
    assert!((slip - 0.05).abs() < 0.005, "{slip}");
}
