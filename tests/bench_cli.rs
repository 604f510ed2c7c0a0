//! `furrow bench`: every benchmark, in a tiny configuration, produces complete, well-formed
//! results. Only the shape is checked (tests never assert on wall-clock time); the figures
//! themselves are the README's, from a full `furrow bench all`.

mod common;

use common::{fresh_dir, furrow, shm_entries};
use serde_json::Value;
use std::path::Path;

/// Runs `furrow bench NAME --samples N --out DIR` and returns DIR/NAME.json.
fn bench(name: &str, samples: u64, out: &Path) -> Value {
    let n = samples.to_string();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_furrow"))
        .args([
            "bench",
            name,
            "--samples",
            &n,
            "--out",
            out.to_str().unwrap(),
        ])
        .current_dir(common::root())
        // The peer reader of `analysis`.
        .env("FURROW_BENCH_PYTHON", common::python_with_mcap())
        .output()
        .expect("run furrow bench");
    assert!(
        o.status.success(),
        "furrow bench {name} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("== {name} ==")),
        "no table: {stdout}"
    );
    let text = std::fs::read_to_string(out.join(format!("{name}.json"))).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    check_common(name, &v);
    v
}

fn check_common(name: &str, v: &Value) {
    assert_eq!(v["bench"], name);
    let m = &v["machine"];
    for f in ["cpu_model", "kernel", "kernel_version"] {
        assert!(
            m[f].as_str().is_some_and(|s| !s.is_empty()),
            "{name}: machine.{f}"
        );
    }
    assert!(m["logical_cpus"].as_u64().unwrap() >= 1, "{name}: cores");
    assert!(m["physical_cores"].as_u64().unwrap() >= 1, "{name}: cores");
    for f in ["sched_fifo_granted", "mlock_granted", "virtualized"] {
        assert!(m[f].is_boolean(), "{name}: machine.{f}");
    }
    let targets = v["targets"].as_array().unwrap();
    assert!(!targets.is_empty(), "{name}: no targets");
    for t in targets {
        assert!(t["what"].is_string() && t["target"].is_string() && t["met"].is_boolean());
        assert!(
            t["measured"].as_f64().is_some_and(f64::is_finite),
            "{name}: {t}"
        );
    }
    let mut n = 0;
    check_stats(name, &v["results"], &mut n);
    if !["sim", "analysis", "tune"].contains(&name) {
        assert!(n > 0, "{name}: no percentiles");
    }
}

/// Every percentile set anywhere in the results is finite, non-negative and ordered.
fn check_stats(name: &str, v: &Value, n: &mut usize) {
    match v {
        Value::Object(o) => {
            if o.contains_key("p50_us") {
                let keys = ["min_us", "p50_us", "p90_us", "p99_us", "p999_us", "max_us"];
                let xs: Vec<f64> = keys
                    .iter()
                    .map(|k| o[*k].as_f64().unwrap_or(f64::NAN))
                    .collect();
                assert!(xs.iter().all(|x| x.is_finite() && *x >= 0.0), "{name}: {v}");
                assert!(xs.windows(2).all(|w| w[0] <= w[1]), "{name}: unordered {v}");
                assert!(o["count"].as_u64().unwrap() > 0, "{name}: {v}");
                *n += 1;
            }
            for x in o.values() {
                check_stats(name, x, n);
            }
        }
        Value::Array(a) => a.iter().for_each(|x| check_stats(name, x, n)),
        _ => {}
    }
}

fn positive(v: &Value, what: &str) {
    assert!(
        v.as_f64().is_some_and(|x| x.is_finite() && x > 0.0),
        "{what}: {v}"
    );
}

#[test]
fn every_benchmark_runs_in_a_tiny_configuration() {
    let out = fresh_dir("bench_cli");

    let ipc = bench("ipc", 100, &out);
    let keys: Vec<&str> = ipc["results"]["contenders"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["key"].as_str().unwrap())
        .collect();
    let free = [
        "iox2-poll",
        "iox2-event",
        "uds-stream",
        "uds-dgram",
        "udp",
        "tcp",
    ];
    let pinned = free[1..].iter().map(|k| format!("{k}-1cpu"));
    let want: Vec<String> = free.iter().map(|k| k.to_string()).chain(pinned).collect();
    assert_eq!(keys, want);
    for c in ipc["results"]["contenders"].as_array().unwrap() {
        assert_eq!(c["stats"]["count"], 100, "{c}");
        positive(&c["ratio_to_iox2_poll"]["p50"], "ratio");
        positive(&c["ratio_to_iox2_poll"]["p999"], "ratio");
        assert_eq!(c["session_p50_us"].as_array().unwrap().len(), 10, "{c}");
    }

    let lp = bench("loop", 100, &out);
    let variants = lp["results"]["variants"].as_array().unwrap();
    let got: Vec<(u64, bool, bool)> = variants
        .iter()
        .map(|v| {
            (
                v["hz"].as_u64().unwrap(),
                v["timer_slack_ns"].is_u64(),
                v["rt_requested"].as_bool().unwrap(),
            )
        })
        .collect();
    // Per rate: normal, normal with a 1 ns timer slack, SCHED_FIFO + mlockall.
    let want: Vec<(u64, bool, bool)> = [100, 1000]
        .iter()
        .flat_map(|&hz| [(hz, false, false), (hz, true, false), (hz, false, true)])
        .collect();
    assert_eq!(got, want);
    for v in variants {
        let counted: u64 = v["histogram"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b["count"].as_u64().unwrap())
            .sum();
        assert_eq!(counted, v["periods"].as_u64().unwrap(), "histogram of {v}");
        assert!(v["sched_fifo_granted"].is_boolean() && v["mlockall_granted"].is_boolean());
    }

    let e2e = bench("e2e", 200, &out);
    let runs = e2e["results"]["runs"].as_array().unwrap();
    let deployments: Vec<_> = runs
        .iter()
        .map(|r| (r["hz"].as_u64().unwrap(), r["deployment"].as_str().unwrap()))
        .collect();
    assert_eq!(
        deployments,
        [
            (1000, "separate"),
            (1000, "live"),
            (1000, "unix"),
            (1000, "separate_spin"),
            (1000, "unix_spin"),
            (1000, "one_cpu"),
            (1000, "composed"),
            (1000, "composed_spin"),
            (100, "separate")
        ]
    );
    // The transport's ratio, from the runs' own p99s.
    let p99 = |d: &str| {
        runs.iter()
            .find(|r| r["hz"] == 1000 && r["deployment"] == d)
            .unwrap()["sensed_to_applied"]["p99_us"]
            .as_f64()
            .unwrap()
    };
    let ratio = e2e["results"]["unix_over_iceoryx2"]["spin"]["sensed_to_applied_p99"]
        .as_f64()
        .unwrap();
    assert_eq!(ratio, p99("unix_spin") / p99("separate_spin"));
    let live = e2e["results"]["live_over_separate"]["sensed_to_applied_p99"]
        .as_f64()
        .unwrap();
    assert_eq!(live, p99("live") / p99("separate"));
    // The live run's client read the run: at least the poses of 0.2 s at 1 kHz.
    let decoded = runs[1]["live_client_decoded"].as_u64().unwrap();
    assert!(decoded >= 200, "the live client decoded {decoded} messages");
    for r in runs {
        for s in [
            "pose_to_applied",
            "pose_to_command",
            "command_to_applied",
            "sensed_to_applied",
        ] {
            assert!(r[s]["count"].as_u64().unwrap() > 0, "{s} of {r}");
        }
        // The sensors are read after the tick: never more of the way than from the tick.
        let p50 = |s: &str| r[s]["p50_us"].as_f64().unwrap();
        assert!(p50("sensed_to_applied") <= p50("pose_to_applied"), "{r}");
        let processes: &[&str] = if r["deployment"].as_str().unwrap().starts_with("composed") {
            &[
                "hw-io",
                "estimator+reference+controller",
                "logger",
                "launcher",
            ]
        } else {
            &[
                "hw-io",
                "estimator",
                "reference",
                "controller",
                "logger",
                "launcher",
            ]
        };
        // The live run has the live view and the ROS 2 bridge beside the stack.
        let companions: &[&str] = if r["deployment"] == "live" {
            &["viz", "ros2-bridge"]
        } else {
            &[]
        };
        for p in processes.iter().chain(companions) {
            let s = r["cpu"][p]["cpu_s"].as_f64().unwrap();
            assert!(s.is_finite() && s >= 0.0, "cpu of {p}: {r}");
        }
        assert_eq!(
            r["cpu"].as_object().unwrap().len(),
            processes.len() + companions.len(),
            "{r}"
        );
    }

    let sim = bench("sim", 600, &out);
    let rows = sim["results"]["runs"].as_array().unwrap();
    assert_eq!(rows.len(), 6, "2 variants × 3 lengths");
    for r in rows {
        positive(&r["steps_per_s_median"], "steps/s");
        positive(&r["peak_rss_mib_median"], "peak RSS");
    }
    // The floor is its four stages' sum, each of which ran.
    let floor = &sim["results"]["floor"];
    let stages = ["plant_ns", "estimator_ns", "reference_ns", "controller_ns"];
    for s in stages {
        positive(&floor[s], s);
    }
    let sum: f64 = stages.iter().map(|s| floor[s].as_f64().unwrap()).sum();
    assert!(
        (floor["total_ns"].as_f64().unwrap() - sum).abs() <= 1e-9 * sum,
        "{floor}"
    );

    let an = bench("analysis", 600, &out);
    let logs = an["results"]["logs"].as_array().unwrap();
    assert_eq!(logs.len(), 3);
    for l in logs {
        positive(&l["messages_per_s_median"], "messages/s");
        positive(&l["peak_rss_mib_median"], "peak RSS");
        assert!(l["messages"].as_u64().unwrap() > 0);
    }
    // The Python reader (the tests' virtual environment, `FURROW_BENCH_PYTHON` below) decoded
    // every message of the longest log, as many as its statistics count.
    let py = &an["results"]["python"];
    assert_eq!(py["same_count"], true, "{py}");
    positive(&py["messages_per_s"], "Python messages/s");

    // Two kills: each measured, from the kill to the replacement's first command (a restart
    // takes a spawn and a start-up: more than a millisecond, less than the stall timeout).
    let restart = bench("restart", 2, &out);
    let gone = &restart["results"]["gone"];
    assert_eq!(gone["count"], 2, "{gone}");
    let (lo, hi) = (
        gone["min_us"].as_f64().unwrap(),
        gone["max_us"].as_f64().unwrap(),
    );
    assert!(lo > 1e3 && hi < 2e6, "{gone}");

    let tune = bench("tune", 4, &out);
    let r = &tune["results"];
    assert_eq!(r["candidates"], 4);
    for f in [
        "bare_simulations_per_s",
        "evaluations_per_s_one_thread",
        "evaluations_per_s_all_cores",
        "parallel_efficiency",
    ] {
        positive(&r[f], f);
    }

    let left = shm_entries("furrow-bench-");
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
}

#[test]
fn bad_arguments_are_refused_with_the_fix() {
    let o = furrow(&["bench", "ipc", "--samples", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--samples"));

    let o = furrow(&["bench", "loop", "--samples", "many"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--samples"));

    // An output path under a regular file can never be created.
    let dir = fresh_dir("bench_cli_bad_out");
    let file = dir.join("file");
    std::fs::write(&file, b"").unwrap();
    let bad = file.join("out");
    let o = furrow(&[
        "bench",
        "sim",
        "--samples",
        "60",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(bad.to_str().unwrap()) && err.contains("--out"),
        "{err}"
    );
}
