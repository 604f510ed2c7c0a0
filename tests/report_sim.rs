//! `furrow report` on `furrow sim` logs: the summary it recomputes from the log alone agrees
//! with the one the simulation wrote, and two runs give byte-identical outputs.

mod common;

use common::{fresh_dir, furrow, sim};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

fn report(logs: &[&Path], out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<String> = vec!["report".into()];
    args.extend(logs.iter().map(|p| p.display().to_string()));
    args.extend([
        "--out".to_string(),
        out.display().to_string(),
        "--quiet".to_string(),
    ]);
    args.extend(extra.iter().map(|s| s.to_string()));
    let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let o = furrow(&a);
    assert!(
        o.status.success(),
        "furrow {a:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Figures the recorder counts while running, which a summary rebuilt from the logged samples
/// leaves out (`log/src/summary.rs`: the nominal speed and the path are not in the samples).
const SIM_ONLY: [&str; 3] = ["reference_slowed_s", "speed_given_up_s", "path_progress_m"];

/// Every leaf of `sim` is in `rep` with the same value: strings equal, numbers within 1e-9.
fn agree(sim: &Value, rep: &Value, at: &str, checked: &mut usize) {
    match sim {
        Value::Object(m) => {
            for (k, v) in m.iter().filter(|(k, _)| !SIM_ONLY.contains(&k.as_str())) {
                let r = rep
                    .get(k)
                    .unwrap_or_else(|| panic!("{at}/{k} missing in the report"));
                agree(v, r, &format!("{at}/{k}"), checked);
            }
        }
        Value::Number(n) => {
            let (a, b) = (n.as_f64().unwrap(), rep.as_f64().unwrap_or(f64::NAN));
            assert!((a - b).abs() <= 1e-9, "{at}: sim {a}, report {b}");
            *checked += 1;
        }
        other => assert_eq!(other, rep, "{at}"),
    }
}

fn check_agreement(config: &str, dir: &str) {
    let d = fresh_dir(dir);
    let s = sim(config, &d.join("sim"), &[]);
    report(&[&d.join("sim/run.mcap")], &d.join("rep"), &[]);
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("rep/summary.json")).unwrap())
            .unwrap();
    let mut n = 0;
    agree(&s, &r, "", &mut n);
    // position, cross-track, heading × {max, mean, rms, p95}, final × 3, command × 3,
    // duration, steps, settle, samples_after_settle: 22 numbers.
    assert_eq!(n, 22, "numbers compared");
}

/// The paper's circle (1 ms period, 20 000 steps, ideal robot, literal sign switching).
#[test]
fn summary_agrees_with_sim_on_the_paper_circle() {
    check_agreement("configs/paper-circle.toml", "report_sim_paper");
}

/// The 7 m field circle (slip, motor lag, saturation, GPS/odometry estimate: the errors are of
/// the true pose, which the report takes from `/pose/truth`).
#[test]
fn summary_agrees_with_sim_on_the_field_circle() {
    check_agreement("configs/field-circle-7m.toml", "report_sim_field");
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Two reports of the same two logs, into different directories, are the same files with the
/// same bytes: no time stamps, paths or hash-map order in any output (Parquet included).
#[test]
fn two_reports_are_byte_identical_and_compare_runs() {
    let d = fresh_dir("report_sim_determinism");
    sim(
        "configs/field-circle-7m.toml",
        &d.join("a"),
        &["sim.duration_s=30"],
    );
    sim(
        "configs/field-circle-7m.toml",
        &d.join("b"),
        &["sim.duration_s=30", "controller.kind=smc"],
    );
    let logs = [d.join("a/run.mcap"), d.join("b/run.mcap")];
    let l: Vec<&Path> = logs.iter().map(|p| p.as_path()).collect();
    report(&l, &d.join("r1"), &[]);
    report(&l, &d.join("r2"), &[]);
    let (f1, f2) = (files(&d.join("r1")), files(&d.join("r2")));
    assert_eq!(f1.keys().collect::<Vec<_>>(), f2.keys().collect::<Vec<_>>());
    for (k, v) in &f1 {
        assert!(v == &f2[k], "{k} differs between two runs");
    }
    // Two runs, two hive partitions, each with the aligned errors and the channels.
    let parts: Vec<&String> = f1
        .keys()
        .filter(|k| k.ends_with("errors.parquet"))
        .collect();
    assert_eq!(parts.len(), 2, "{parts:?}");
    assert!(parts
        .iter()
        .all(|k| k.starts_with("parquet/robot=field/run=")));
    // The comparison table names both controllers, one row each.
    let md = String::from_utf8(f1["report.md"].clone()).unwrap();
    let table: Vec<&str> = md
        .lines()
        .skip_while(|l| !l.starts_with("## Comparison"))
        .filter(|l| l.starts_with("| run.mcap"))
        .collect();
    assert_eq!(table.len(), 2, "{md}");
    assert!(
        table[0].contains("xue2018") && table[1].contains("smc"),
        "{table:?}"
    );
    // The HTML is self-contained: inline SVG, no scripts or external references.
    let html = String::from_utf8(f1["report.html"].clone()).unwrap();
    assert!(html.matches("<svg").count() >= 8);
    assert!(
        !html.contains("<script") && !html.contains("src=\"http") && !html.contains("href=\"http")
    );
    let j: Value = serde_json::from_slice(&f1["summary.json"]).unwrap();
    assert_eq!(j["runs"].as_array().unwrap().len(), 2);
}

/// `--settle` overrides the config's settle time: with 0 every sample counts.
#[test]
fn settle_option_overrides_the_config() {
    let d = fresh_dir("report_sim_settle");
    sim(
        "configs/paper-circle.toml",
        &d.join("s"),
        &["sim.duration_s=6"],
    );
    report(&[&d.join("s/run.mcap")], &d.join("r"), &["--settle", "0"]);
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(r["samples_after_settle"], r["steps"]);
    assert_eq!(r["steps"], 6000);
    let o = furrow(&[
        "report",
        "nonexistent.mcap",
        "--out",
        d.join("x").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("nonexistent.mcap") && e.contains("cannot open"),
        "{e}"
    );
}
