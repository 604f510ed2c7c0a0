//! Scripted field events end to end: `furrow sim`'s loop on the shipped scenarios, the log's
//! `/events` channel, the GPS fixes and truth it recorded, and the spans the report reads back.

use furrow_analysis::events::event_spans;
use furrow_analysis::frame::{f64s, u64s};
use furrow_analysis::read::{read_log, ReadOptions};
use furrow_analysis::run::Run;
use furrow_control::msg::topic;
use furrow_control::Scenario;
use furrow_log::writer::LogWriter;
use std::path::{Path, PathBuf};

/// Runs `configs/NAME.toml` with `set` into a log; returns its path.
fn simulate(name: &str, set: &[&str]) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let scenario = Scenario::load(&root.join(format!("configs/{name}.toml")), &set).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("field_events");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.mcap"));
    let log = LogWriter::create(&path, true).unwrap();
    furrow_runtime::sim::simulate(&scenario, Some(log)).unwrap();
    path
}

/// field-float: RTK float from 30 s for 20 s. The log has three `/events` records (base at 0,
/// the event at 30 s, base again at 50 s), the report one span [30, 50] s labelled with the
/// event's name, and every fix whose epoch is in [30, 50) says quality 5 with σ 0.1 m, every
/// other one RTK fixed with the base σ 0.01 m.
#[test]
fn a_time_window_of_rtk_float_is_logged_applied_and_shown() {
    let path = simulate("field-float", &["sim.duration_s=60"]);
    let log = read_log(&path, &ReadOptions::default()).unwrap();
    let run = Run::from_log(&log).unwrap();
    let ev = log.channel(topic::EVENTS).expect("an /events channel");
    let t: Vec<f64> = u64s(ev, topic::EVENTS, "valid_ns")
        .unwrap()
        .into_iter()
        .map(|ns| run.t(ns))
        .collect();
    let mask = u64s(ev, topic::EVENTS, "active_mask").unwrap();
    let quality = f64s(ev, topic::EVENTS, "quality").unwrap();
    assert_eq!(t, [0.0, 30.0, 50.0]);
    assert_eq!(mask, [0, 1, 0]);
    assert_eq!(quality, [4.0, 5.0, 4.0]);

    let spans = event_spans(&log, &run).unwrap();
    assert_eq!(spans.len(), 1, "{spans:?}");
    assert_eq!(
        (
            spans[0].index,
            spans[0].label.as_str(),
            spans[0].start_s,
            spans[0].end_s
        ),
        (0, "RTK float under the tree line", 30.0, 50.0)
    );

    let gps = log.channel(topic::GPS).unwrap();
    let epochs = u64s(gps, topic::GPS, "valid_ns").unwrap();
    let q = f64s(gps, topic::GPS, "quality").unwrap();
    let sigma = f64s(gps, topic::GPS, "sigma_m").unwrap();
    // 5 Hz for 60 s: epochs 0 … 59.8 s, all delivered (50 ms latency).
    assert_eq!(epochs.len(), 300);
    for i in 0..epochs.len() {
        let e = run.t(epochs[i]);
        let float = (30.0 - 1e-9..50.0 - 1e-9).contains(&e);
        let want = if float { (5.0, 0.1) } else { (4.0, 0.01) };
        assert_eq!((q[i], sigma[i]), want, "epoch {e}");
    }
}

/// wet-patch: slip × 3 while the true pose's projection on the row (its x, the row running
/// east from the origin) is in [20, 35) m. The span must start at the first period whose true
/// x is ≥ 20 m and end at the first whose x is ≥ 35 m, from `/pose/truth` independently, and
/// the logged slip must be 3 × the wet preset's 0.05 inside. On the true pose as estimate:
/// what is tested is where the patch is, not how a filter copes with it.
#[test]
fn an_arc_length_range_follows_the_true_pose() {
    let path = simulate("wet-patch", &["estimator.kind=truth"]);
    let log = read_log(&path, &ReadOptions::default()).unwrap();
    let run = Run::from_log(&log).unwrap();
    let truth = log.channel(topic::POSE_TRUTH).unwrap();
    let tt = u64s(truth, topic::POSE_TRUTH, "valid_ns").unwrap();
    let x = f64s(truth, topic::POSE_TRUTH, "x").unwrap();
    let first = |at: f64| run.t(tt[x.iter().position(|&v| v >= at).unwrap()]);
    let spans = event_spans(&log, &run).unwrap();
    assert_eq!(spans.len(), 1, "{spans:?}");
    assert_eq!(
        (spans[0].start_s, spans[0].end_s),
        (first(20.0), first(35.0))
    );
    // At 1 m/s, with the slow-down of the slip, the patch takes at least 15 s.
    assert!(spans[0].end_s - spans[0].start_s >= 15.0, "{spans:?}");
    let ev = log.channel(topic::EVENTS).unwrap();
    let slip = f64s(ev, topic::EVENTS, "slip_left").unwrap();
    let mask = u64s(ev, topic::EVENTS, "active_mask").unwrap();
    for (s, m) in slip.iter().zip(&mask) {
        let want = if *m == 1 { 3.0 * 0.05 } else { 0.05 };
        assert!((s - want).abs() < 1e-15, "slip {s} mask {m}");
    }
}

/// A scenario without events has no `/events` channel.
#[test]
fn no_events_no_channel() {
    let path = simulate("row-offset", &["sim.duration_s=2", "metrics.settle_s=0"]);
    let log = read_log(&path, &ReadOptions::default()).unwrap();
    assert!(log.channel(topic::EVENTS).is_none());
}
