//! `furrow run --live`: a Foxglove WebSocket client that is not ours (the `websockets` Python
//! package speaking the published protocol, `tests/support/live_client.py`) against real
//! runs on the wall clock.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};

use common::fresh_dir;
use furrow_control::msg::{param_source, topic};
use furrow_control::params;

/// One live run at a time: three real-time runs at once on two cores would measure each
/// other.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A port nobody listens on now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// `furrow run CONFIG --clock realtime --live 127.0.0.1:PORT` on its own iceoryx2 prefix.
fn live_run(out: &Path, prefix: &str, port: u16, sets: &[&str]) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_furrow"));
    c.current_dir(common::root()).args([
        "run",
        "configs/field-circle-7m.toml",
        "--clock",
        "realtime",
        "--out",
        out.to_str().unwrap(),
        "--prefix",
        prefix,
        "--quiet",
        "--live",
        &format!("127.0.0.1:{port}"),
        "--set",
        "controller.kind=smc",
        "--set",
        "metrics.settle_s=0",
    ]);
    for s in sets {
        c.args(["--set", s]);
    }
    c.stdout(Stdio::piped()).stderr(Stdio::piped());
    c.spawn().unwrap()
}

/// The client in `mode` for `seconds`, its JSON.
fn client(port: u16, mode: &str, seconds: f64, sets: &str) -> serde_json::Value {
    let o = Command::new(common::python_with_mcap())
        .arg(common::root().join("tests/support/live_client.py"))
        .arg(format!("ws://127.0.0.1:{port}"))
        .arg(mode)
        .arg(seconds.to_string())
        .arg(sets)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every advertised channel is one of the log's, with the log's schema, and decodes with it;
/// a client that keeps up misses nothing (no gap in any channel's `seq`); a gain set from
/// the client is applied within 2 periods of the set and logged, a bad value is refused
/// with the config's own message, and the values the server reports are the new ones.
#[test]
fn a_live_client_sees_every_channel_and_sets_a_gain() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = fresh_dir("live_view");
    let prefix = "live_view";
    let port = free_port();
    // GPS at 20 Hz, so that fixes too pass 100 in the window.
    let run = live_run(&out, prefix, port, &["sim.duration_s=10", "gps.rate_hz=20"]);
    let sets = r#"[["controller.k1", 1.5], ["controller.k1", -3], ["controller.nope", 1]]"#;
    let v = client(port, "read", 9.0, sets);
    common::finish_run(run, prefix);

    assert_eq!(v["server"], "furrow field");
    assert!(v["capabilities"]
        .as_array()
        .unwrap()
        .contains(&"parameters".into()));
    let log = common::mcap_schemas(&out.join("run.mcap"));
    let channels = v["channels"].as_object().unwrap();
    let live: Vec<&str> = topic::LIVE
        .iter()
        .copied()
        .filter(|t| *t != topic::DEVICES)
        .collect();
    for t in &live {
        let c = channels
            .get(*t)
            .unwrap_or_else(|| panic!("{t} not advertised"));
        assert_eq!(c["encoding"], "protobuf", "{t}");
        if let Some(schema) = log.get(*t) {
            assert_eq!(
                c["schema"],
                schema.as_str(),
                "{t}: another schema than the log's"
            );
        }
    }
    assert_eq!(channels.len(), live.len(), "{:?}", channels.keys());
    // At the control rate (100 Hz) or the GPS's (20 Hz), over about 7 s of run.
    for t in [
        topic::POSE,
        topic::POSE_TRUTH,
        topic::REFERENCE,
        topic::COMMAND,
        topic::WHEELS,
        topic::GPS,
        topic::TRACKING_ERROR,
        topic::LATENCY,
        topic::VIEW_ROBOT,
        topic::VIEW_ROBOT_TRUTH,
        topic::VIEW_REFERENCE,
        topic::VIEW_GPS,
    ] {
        let c = &channels[t];
        assert!(c["decoded"].as_u64().unwrap() >= 100, "{t}: {c}");
        if !t.starts_with("/foxglove") {
            assert_eq!(c["seq_gaps"], 0, "{t}: {c}");
        }
    }
    // The path is one message, sent again every 2 s; the status comes at the heartbeat.
    assert!(channels[topic::VIEW_PATH]["decoded"].as_u64().unwrap() >= 2);
    assert!(channels[topic::STATUS]["decoded"].as_u64().unwrap() >= 10);
    let forwarded = json(&out.join("live.json"));
    for t in &live {
        let sent = forwarded["channels"][*t]["forwarded"].as_u64().unwrap();
        let got = channels[*t]["decoded"].as_u64().unwrap();
        assert!(got <= sent, "{t}: decoded {got} of {sent} forwarded");
        assert_eq!(forwarded["channels"][*t]["lost_on_bus"], 0, "{t}");
    }

    // The refusal is the config's message, word for word, as `furrow sim` prints it.
    let sim = common::furrow(&[
        "sim",
        "configs/field-circle-7m.toml",
        "--set",
        "controller.kind=smc",
        "--set",
        "controller.k1=-3",
    ]);
    let said = String::from_utf8_lossy(&sim.stderr);
    let message = said.trim().trim_start_matches("error: ");
    let status: Vec<&str> = v["status"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["message"].as_str().unwrap())
        .collect();
    assert!(status.contains(&message), "{status:?} lacks {message:?}");
    assert!(
        status
            .iter()
            .any(|s| s.contains("controller.nope is not a live parameter")),
        "{status:?}"
    );
    // What every parameter is after the sets, and the updates (answers to no request) that
    // the subscribed client got: one, the applied change.
    let answers = v["parameter_values"].as_array().unwrap();
    let k1_in = |m: &serde_json::Value| {
        m["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == "controller.k1")
            .map(|p| p["value"].clone())
    };
    let all = answers.iter().find(|m| m["id"] == "all").unwrap();
    assert_eq!(k1_in(all), Some(1.5.into()));
    let updates: Vec<_> = answers.iter().filter(|m| m.get("id").is_none()).collect();
    assert_eq!(updates.len(), 1, "{answers:?}");
    assert_eq!(k1_in(updates[0]), Some(1.5.into()));
    assert_eq!(forwarded["params"]["accepted"], 1);
    assert_eq!(forwarded["params"]["refused"], 2);

    // The log: one change, the good one, within 2 periods of the set.
    let msgs = common::mcap_messages(&out.join("run.mcap"));
    let applied = &msgs[topic::PARAMS];
    assert_eq!(applied.len(), 1);
    let m = common::decode_flat(&applied[0].2);
    // Both on the wall clock: when the change was asked for, and when the pose of the period
    // it took effect in was published (`valid_ns` is the period's nominal time, which a
    // slewed wall clock drifts from).
    let (published, asked) = (common::u(&m, 3), common::u(&m, 5));
    assert_eq!(common::f(&m, 4), 1.5);
    assert_eq!(
        common::u(&m, 6) as u32,
        params::id("controller.k1").unwrap()
    );
    assert_eq!(common::u(&m, 7) as u32, param_source::LIVE);
    let period_ns = 10_000_000;
    assert!(
        published + period_ns >= asked && published <= asked + 2 * period_ns,
        "asked at {asked}, applied with the pose published at {published}"
    );
    let changes = &json(&out.join("summary.json"))["param_changes"];
    assert_eq!(changes.as_array().unwrap().len(), 1, "{changes}");
    assert_eq!(changes[0]["name"], "controller.k1");
    assert_eq!(changes[0]["source"], "live");
}

/// What a broken client sends is answered with the protocol's error statuses — malformed
/// text, an unknown op, an unknown channel, a repeated subscription, an unknown binary
/// opcode — and a flood of 1000 parameter requests is answered and rate-limited; the robot
/// loses nothing.
#[test]
fn a_rude_client_is_answered_and_the_run_goes_on() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = fresh_dir("live_rude");
    let prefix = "live_rude";
    let port = free_port();
    let run = live_run(&out, prefix, port, &["sim.duration_s=6"]);
    let v = client(port, "rude", 3.0, "");
    let err = common::finish_run(run, prefix);
    let status: Vec<String> = v["status"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["message"].as_str().unwrap().to_string())
        .collect();
    for answer in [
        "Invalid message",
        "unknown variant `noSuchOp`",
        "Unknown channel ID: 424242",
        "already subscribed",
        "Unknown binary opcode 254",
    ] {
        assert!(status.iter().any(|s| s.contains(answer)), "no {answer:?}");
    }
    let live = json(&out.join("live.json"));
    let p = &live["params"];
    // 500 sets of an unknown parameter, sent within a second or two: up to 50 a second are
    // refused as unknown, the rest for the rate, each with its status.
    assert_eq!(p["accepted"], 0);
    assert_eq!(
        p["refused"].as_u64().unwrap() + p["rate_limited"].as_u64().unwrap(),
        500
    );
    assert!(p["rate_limited"].as_u64().unwrap() >= 500 - 2 * 50);
    assert!(
        status
            .iter()
            .filter(|s| s.contains("too many parameter sets"))
            .count()
            >= 400
    );
    // The client kept receiving, and hw-io applied a command in every period.
    assert!(v["channels"][topic::POSE]["decoded"].as_u64().unwrap() >= 100);
    common::assert_every_period_applied(&out, &err, 600);
}

/// A client that stops reading for 5 s in a 1 kHz run loses messages (gaps in `seq`), and the
/// robot loses none: every period's command is applied and the watchdog never fires. Deadline misses on this shared VM vary
/// from run to run with or without a client (70–426 in three runs without one); they are
/// compared in `furrow bench`, not asserted here.
#[test]
fn a_stalled_client_costs_the_robot_nothing() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = fresh_dir("live_stall");
    let prefix = "live_stall";
    let port = free_port();
    let sets = [
        "sim.duration_s=10",
        "sim.control_period_s=0.001",
        "live.backlog=64",
    ];
    let run = live_run(&out, prefix, port, &sets);
    let v = client(port, "stall", 5.0, "");
    let err = common::finish_run(run, prefix);
    let gaps = v["channels"][topic::POSE]["seq_gaps"].as_u64().unwrap();
    assert!(
        gaps > 0,
        "the stalled client lost nothing: {}",
        v["channels"][topic::POSE]
    );
    // hw-io applied a command in every period (one `/latency` record each) and its watchdog
    // never fired. (The logger's own count of what it recorded is not the control path: it
    // sometimes misses period 0 at the start of a real-time run, with or without a client.)
    common::assert_every_period_applied(&out, &err, 10_000);
    let live = json(&out.join("live.json"));
    assert_eq!(live["channels"][topic::POSE]["lost_on_bus"], 0);
}
