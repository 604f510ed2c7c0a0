//! The multi-process stack in lockstep produces the messages of `furrow sim`, message for
//! message: five processes over iceoryx2 (or Unix sockets) run the same node code on the same
//! messages, so any difference is a plumbing bug (a lost, duplicated, reordered or re-stamped
//! message).

mod common;
use common::{assert_no_shm, assert_same_messages, fresh_dir, fresh_dir_path, furrow};
use furrow_control::msg::topic;

/// `--set` arguments for each of `sets`.
fn with_sets<'a>(mut args: Vec<&'a str>, sets: &[&'a str]) -> Vec<&'a str> {
    for s in sets {
        args.extend(["--set", s]);
    }
    args
}

fn equivalent(config: &str, name: &str, sets: &[&str]) -> serde_json::Value {
    let run = fresh_dir(&format!("lockstep_run_{name}"));
    let sim = fresh_dir(&format!("lockstep_sim_{name}"));
    let prefix = format!("furrow_test_lockstep_{name}_{}_", std::process::id());
    let args = vec![
        "run",
        config,
        "--out",
        run.to_str().unwrap(),
        "--clock",
        "lockstep",
        "--prefix",
        &prefix,
        "--quiet",
    ];
    let o = furrow(&with_sets(args, sets));
    assert!(
        o.status.success(),
        "furrow run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let args = vec!["sim", config, "--out", sim.to_str().unwrap(), "--quiet"];
    let o = furrow(&with_sets(args, sets));
    assert!(
        o.status.success(),
        "furrow sim failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_same_messages(&run.join("run.mcap"), &sim.join("run.mcap"));
    // The run's summary is the simulation's plus what the logger lost, by channel: nothing.
    assert_eq!(
        common::lockstep_summary(&run),
        common::summary_json(&sim),
        "summary.json differs"
    );
    assert_no_shm(&prefix);
    common::summary_json(&sim)
}

#[test]
fn lockstep_run_equals_sim_on_paper_circle() {
    equivalent("configs/paper-circle.toml", "paper_circle", &[]);
}

#[test]
fn lockstep_run_equals_sim_on_field_circle() {
    equivalent("configs/field-circle-7m.toml", "field_circle", &[]);
}

/// A field job with pivot turns, where the reference tells the controller to turn on the
/// spot: 3 passes of 8 m and 2 pivot turns across 1.5 m, driven to the route's end (3·8 +
/// 2·1.5 = 27 m, which only a run whose pivots all completed reaches).
#[test]
fn lockstep_run_equals_sim_on_a_field_with_pivot_turns() {
    let s = equivalent(
        "configs/field-ab.toml",
        "field_pivot",
        &[
            "field.turn=\"pivot\"",
            "field.passes=3",
            "field.b_m=[0.0, 8.0]",
            "sim.duration_s=60",
        ],
    );
    let progress = s["path_progress_m"].as_f64().unwrap();
    assert!((progress - 27.0).abs() < 0.05, "{progress} m");
}

/// Composed nodes are called in sequence in one process instead of handing messages to each
/// other, and still publish every channel: for each composition (and a composed node alone)
/// the log and the summary are `furrow sim`'s, message for message.
#[test]
fn every_composition_in_lockstep_equals_sim() {
    for (name, compose) in [
        ("erc", r#"["estimator","reference","controller"]"#),
        ("er", r#"["estimator","reference"]"#),
        ("rc", r#"["reference","controller"]"#),
        // The estimator and the controller wait for the separate reference's answer.
        ("ec", r#"["controller","estimator"]"#),
        ("c", r#"["controller"]"#),
    ] {
        let set = format!("runtime.compose={compose}");
        equivalent(
            "configs/field-circle-7m.toml",
            &format!("compose_{name}"),
            &["sim.duration_s=20", "metrics.settle_s=5", &set],
        );
    }
}

/// The same stack with its channels over Unix sockets instead of shared memory: the same
/// messages, so the transport is all that `furrow bench e2e` compares.
#[test]
fn the_stack_over_unix_sockets_in_lockstep_equals_sim() {
    for (name, compose) in [("separate", "[]"), ("rc", r#"["reference","controller"]"#)] {
        let set = format!("runtime.compose={compose}");
        equivalent(
            "configs/field-circle-7m.toml",
            &format!("unix_{name}"),
            &[
                "sim.duration_s=20",
                "metrics.settle_s=5",
                "runtime.transport=\"unix\"",
                &set,
            ],
        );
    }
}

#[test]
fn the_comparison_detects_a_difference() {
    // Guard: a different seed changes the GPS noise, and the comparison must say so.
    let a = fresh_dir("lockstep_guard_a");
    let b = fresh_dir("lockstep_guard_b");
    common::sim(
        "configs/field-circle-7m.toml",
        &a,
        &["sim.duration_s=5", "metrics.settle_s=0"],
    );
    common::sim(
        "configs/field-circle-7m.toml",
        &b,
        &["sim.duration_s=5", "metrics.settle_s=0", "sim.seed=99"],
    );
    let r =
        std::panic::catch_unwind(|| assert_same_messages(&a.join("run.mcap"), &b.join("run.mcap")));
    let msg = r.expect_err("logs of different seeds compared equal");
    let text = msg.downcast_ref::<String>().cloned().unwrap_or_default();
    // Channels are compared in name order; the first to differ is the command of period 5
    // (the first after the first fix at 0.05 s moved the estimate).
    assert!(
        text.contains("message") && text.contains("payload bytes differ"),
        "names the difference: {text}"
    );
}

/// The logger's `/pose/truth` port once lost its data in about a third of lockstep runs, which
/// was put down to the order its ports were created in. The cause was elsewhere: before hw-io
/// paced itself by the logger's progress, a logger more than a channel's buffer (1024 periods)
/// behind had the oldest messages overwritten (safe overflow). Thirty runs with the truth port
/// created first, 10 000 periods each, lose nothing now, by channel. A rarer loss (one period,
/// `/reference` twice and `/wheels` once, seen once in CI) had a second cause: a message still
/// on its way while its answer had arrived (`furrow_runtime::process::node::IN_FLIGHT`, and the
/// logger's test that reproduces it).
#[test]
fn thirty_lockstep_runs_with_the_truth_port_first_lose_nothing() {
    for i in 0..30 {
        let run = fresh_dir(&format!("lockstep_thirty_{i}"));
        let prefix = format!("furrow_test_thirty_{i}_{}_", std::process::id());
        let o = furrow(&[
            "run",
            "configs/paper-circle.toml",
            "--out",
            run.to_str().unwrap(),
            "--prefix",
            &prefix,
            "--quiet",
            "--set",
            "sim.duration_s=10",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "run {i}: {err}");
        // A loss fails below; the processes' own account of it first, for the diagnosis.
        let lost = &common::summary_json(&run)["messages_lost_by_channel"];
        if lost
            .as_object()
            .is_some_and(|m| m.values().any(|n| n.as_u64() != Some(0)))
        {
            eprintln!("run {i} lost {lost}; its stderr:\n{err}");
        }
        let s = common::lockstep_summary(&run);
        assert_eq!(s["steps"], 10_000, "run {i}: every period recorded");
        assert_no_shm(&prefix);
    }
}

/// `[[params]]`: changes scripted in time take effect in the first period at or after their
/// time, in `furrow run` as in `furrow sim` (the same messages, `/params` included, and the
/// same summary, which `furrow report` tells again from the log); before it every command is
/// the unchanged run's, from it on they differ.
#[test]
fn scripted_parameter_changes_in_lockstep_equal_sim_and_change_the_law() {
    let changes = r#"params=[{ at_s = 8.0, set = { "controller.k1" = 1.5, "controller.c" = 4.0 } }, { at_s = 12.005, set = { "controller.k2" = 3.0 } }]"#;
    let base = [
        "sim.duration_s=20",
        "metrics.settle_s=5",
        "controller.kind=smc",
    ];
    let mut sets = base.to_vec();
    sets.push(changes);
    let summary = equivalent("configs/field-circle-7m.toml", "params", &sets);
    let told: Vec<(f64, &str)> = summary["param_changes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["t_s"].as_f64().unwrap(), c["name"].as_str().unwrap()))
        .collect();
    // 12.005 s at 10 ms periods: period 1201, 12.01 s.
    assert_eq!(told.len(), 3, "{told:?}");
    for ((t, name), (want_t, want)) in told.iter().zip([
        (8.0, "controller.c"),
        (8.0, "controller.k1"),
        (12.01, "controller.k2"),
    ]) {
        assert!((t - want_t).abs() < 1e-9 && *name == want, "{told:?}");
    }
    let sim_log = fresh_dir_path("lockstep_sim_params").join("run.mcap");
    let with = common::mcap_messages(&sim_log);
    assert_eq!(with[topic::PARAMS].len(), 3);
    // The report tells the changes from the log as the run's summary told them.
    let report = fresh_dir("lockstep_params_report");
    let o = furrow(&[
        "report",
        sim_log.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        common::summary_json(&report)["param_changes"],
        summary["param_changes"]
    );
    let plain = fresh_dir("lockstep_params_none");
    common::sim("configs/field-circle-7m.toml", &plain, &base);
    let without = common::mcap_messages(&plain.join("run.mcap"));
    assert!(!without.contains_key(topic::PARAMS));
    let (a, b) = (&with[topic::COMMAND], &without[topic::COMMAND]);
    assert_eq!(a.len(), b.len());
    let first = a.iter().zip(b).position(|(x, y)| x.2 != y.2);
    // Commands are numbered from period 0: the first to differ is period 800's.
    assert_eq!(first, Some(800), "the change took effect elsewhere");
}
