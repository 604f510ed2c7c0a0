//! `--compare` on `furrow sim` and `furrow run`: each listed controller runs on the same
//! scenario into `DIR/<controller>/`, exactly as a run with `--set controller.kind=…` would
//! (the same summary, byte for byte), and prints one line each.

mod common;
use common::{assert_no_shm, fails_with, fresh_dir, furrow};

/// A run of `args`, which must succeed; its stdout.
fn ok(args: &[&str]) -> String {
    let o = furrow(args);
    assert!(
        o.status.success(),
        "furrow {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn read(p: std::path::PathBuf) -> Vec<u8> {
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn sim_compare_runs_each_controller_as_its_own_run() {
    let d = fresh_dir("compare_sim");
    let cmp = d.join("cmp");
    let cfg = "configs/field-circle-7m.toml";
    let short = "sim.duration_s=20";
    let out = ok(&[
        "sim",
        cfg,
        "--set",
        short,
        "--out",
        cmp.to_str().unwrap(),
        "--compare",
        "xue2018,smc",
    ]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "one line per controller: {out}");
    for (line, kind) in lines.iter().zip(["xue2018", "smc"]) {
        assert!(line.starts_with(&format!("{kind} on circle")), "{line}");
        assert!(line.contains("cross-track p95"), "{line}");
        let single = d.join(format!("single-{kind}"));
        let set = format!("controller.kind={kind}");
        ok(&[
            "sim",
            cfg,
            "--set",
            short,
            "--set",
            &set,
            "--out",
            single.to_str().unwrap(),
            "--quiet",
        ]);
        for f in ["summary.json", "run.mcap"] {
            assert!(
                read(cmp.join(kind).join(f)) == read(single.join(f)),
                "{kind}/{f} differs from a run with --set {set}"
            );
        }
    }
    // The paper's law and Furrow's on the same field, told apart by the lines themselves.
    let p95 = |l: &str| -> f64 {
        let i = l.find("p95 ").unwrap() + 4;
        l[i..].split(' ').next().unwrap().parse().unwrap()
    };
    assert!(p95(lines[1]) < p95(lines[0]), "{out}");
}

#[test]
fn run_compare_writes_the_summaries_of_furrow_sim() {
    let d = fresh_dir("compare_run");
    let prefix = format!("furrow_test_compare_{}_", std::process::id());
    let cfg = "configs/paper-circle.toml";
    let short = "sim.duration_s=3";
    // Shorter than the config's settle time: measure from the start.
    let settle = "metrics.settle_s=0";
    let out = ok(&[
        "run",
        cfg,
        "--set",
        short,
        "--set",
        settle,
        "--out",
        d.join("run").to_str().unwrap(),
        "--compare",
        "smc,kanayama",
        "--prefix",
        &prefix,
    ]);
    assert_eq!(out.lines().count(), 2, "{out}");
    ok(&[
        "sim",
        cfg,
        "--set",
        short,
        "--set",
        settle,
        "--out",
        d.join("sim").to_str().unwrap(),
        "--compare",
        "smc,kanayama",
        "--quiet",
    ]);
    for kind in ["smc", "kanayama"] {
        assert!(
            out.contains(&format!("{kind} on circle (lockstep clock)")),
            "{out}"
        );
        // Lockstep: the five processes compute what the one-process simulation computes.
        assert!(
            common::lockstep_summary(&d.join("run").join(kind))
                == common::summary_json(&d.join("sim").join(kind)),
            "{kind}: summary.json of furrow run differs from furrow sim's"
        );
    }
    assert_no_shm(&prefix);
}

#[test]
fn compare_names_an_unknown_controller() {
    fails_with(
        &["sim", "configs/paper-circle.toml", "--compare", "smc,lqr"],
        &[
            "--compare",
            "\"lqr\"",
            "xue2018, smc, smc_adaptive, kanayama, pure_pursuit, stanley",
        ],
    );
}
