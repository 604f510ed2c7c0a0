//! Tracking metrics of `furrow report` against closed-form answers, on synthetic logs written
//! in this test through the same message types (`furrow_control::msg`, protobuf via
//! `foxglove::Encode`) by the `mcap` crate directly — with the derive's own schema names, not
//! `furrow sim`'s writer, so these are also logs "from another writer with the same schemas".

use furrow_analysis::report::analyze::{analyze, AnalysisOptions, RunReport};
use furrow_control::msg::{CommandMsg, PoseMsg, ReferenceMsg};
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

const EPOCH_S: u64 = 1_777_593_600;

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report_metrics");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// A config for the synthetic run: `reference` is the `[reference]` body.
fn config(reference: &str, dt: f64, settle: f64) -> String {
    format!(
        "[robot]\nname = \"synth\"\ntrack_width_m = 0.6\nwheel_radius_m = 0.2\n\
         [sim]\nduration_s = 100.0\ncontrol_period_s = {dt}\nepoch_unix_s = {EPOCH_S}\n\
         [controller]\nkind = \"kanayama\"\n[reference]\n{reference}\n\
         [start]\nx_m = 0.0\ny_m = 0.0\ntheta_deg = 0.0\n[plant]\nground = \"ideal\"\n\
         [estimator]\nkind = \"truth\"\n[metrics]\nsettle_s = {settle}\n"
    )
}

struct Ch {
    id: u16,
    seq: u32,
}

fn channel<T: foxglove::Encode>(w: &mut mcap::Writer<BufWriter<std::fs::File>>, topic: &str) -> Ch {
    let s = T::get_schema().unwrap();
    let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
    let id = w
        .add_channel(sid, topic, &T::get_message_encoding(), &BTreeMap::new())
        .unwrap();
    Ch { id, seq: 0 }
}

fn put<T: foxglove::Encode>(
    w: &mut mcap::Writer<BufWriter<std::fs::File>>,
    c: &mut Ch,
    ns: u64,
    m: &T,
) where
    T::Error: std::fmt::Debug,
{
    let mut buf = Vec::new();
    m.encode(&mut buf).unwrap();
    let h = mcap::records::MessageHeader {
        channel_id: c.id,
        sequence: c.seq,
        log_time: ns,
        publish_time: ns,
    };
    c.seq += 1;
    w.write_to_known_channel(&h, &buf).unwrap();
}

/// Writes a log of `n` steps `dt` apart: `step(k, t)` gives the true pose, the reference and
/// whether the command saturated. Small chunks, so the reader crosses many chunk boundaries.
fn write_log(
    path: &Path,
    cfg: &str,
    n: u64,
    dt: f64,
    step: impl Fn(u64, f64) -> ((f64, f64, f64), (f64, f64, f64, f64), bool),
) {
    let f = BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(16 * 1024))
        .create(f)
        .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "furrow.config".into(),
        metadata: BTreeMap::from([("config.toml".to_string(), cfg.to_string())]),
    })
    .unwrap();
    let mut truth = channel::<PoseMsg>(&mut w, "/pose/truth");
    let mut refc = channel::<ReferenceMsg>(&mut w, "/reference");
    let mut cmd = channel::<CommandMsg>(&mut w, "/command");
    let dt_ns = (dt * 1e9).round() as u64;
    for k in 0..n {
        let t = k as f64 * dt;
        let ns = EPOCH_S * 1_000_000_000 + k * dt_ns;
        let ((x, y, th), (rx, ry, rth, rs), sat) = step(k, t);
        let p = PoseMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            x,
            y,
            theta: th,
            v: 1.0,
            ..Default::default()
        };
        let r = ReferenceMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            x: rx,
            y: ry,
            theta: rth,
            v: 1.0,
            s: rs,
            ..Default::default()
        };
        let c = CommandMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            v: 1.0 + 0.5 * (k % 3) as f64,
            omega: -0.25,
            saturated: sat,
            ..Default::default()
        };
        put(&mut w, &mut truth, ns, &p);
        put(&mut w, &mut refc, ns, &r);
        put(&mut w, &mut cmd, ns, &c);
    }
    w.finish().unwrap();
}

fn report(path: &Path) -> RunReport {
    analyze(path, &AnalysisOptions::default(), None).unwrap_or_else(|e| panic!("{e}"))
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

/// A robot driving 0.10 m to the left of an eastbound straight row, level with the reference
/// robot: cross-track +0.10 exactly at every sample (left is positive), so bias 0.10, std 0,
/// |e| p50 = p95 = max = 0.10; along-track and heading 0; distance to the reference robot 0.10.
/// Commands: v cycles 1, 1.5, 2 (max 2) with every 4th saturated (fraction 1/4).
#[test]
fn constant_offset_beside_a_straight_row() {
    let p = tmp("row.mcap");
    let cfg = config(
        "kind = \"line\"\ntiming = \"path\"\nspeed_mps = 1.0\na_m = [0.0, 0.0]\nb_m = [100.0, 0.0]",
        0.01,
        1.0,
    );
    write_log(&p, &cfg, 3000, 0.01, |k, t| {
        ((t, 0.10, 0.0), (t, 0.0, 0.0, t), k % 4 == 0)
    });
    let r = report(&p);
    let ct = &r.tracking.all.cross_track_m;
    // Samples t = 1.00 .. 29.99: 2900 of them (t = k·0.01 ≥ 1 from k = 100).
    assert_eq!(ct.n, 2900);
    assert_eq!(r.summary.samples_after_settle, 2900);
    close(ct.bias, 0.10, 1e-12, "cross-track bias");
    close(ct.std, 0.0, 1e-12, "cross-track std");
    close(ct.p95_abs, 0.10, 1e-12, "cross-track p95");
    close(ct.max_abs, 0.10, 1e-12, "cross-track max");
    close(
        r.tracking.all.along_track_m.max_abs,
        0.0,
        1e-9,
        "along-track",
    );
    close(r.tracking.all.heading_rad.max_abs, 0.0, 1e-12, "heading");
    close(
        r.tracking.all.position_m.bias,
        0.10,
        1e-12,
        "position error",
    );
    close(
        r.summary.cross_track_error_m.p95,
        0.10,
        1e-12,
        "sim-style cross-track p95",
    );
    close(r.summary.command.max_abs_v, 2.0, 0.0, "max |v|");
    close(r.summary.command.max_abs_omega, 0.25, 0.0, "max |ω|");
    close(
        r.summary.command.saturated_fraction,
        0.25,
        1e-15,
        "saturated fraction",
    );
    // Never inside a 0.05 m band: not settled; inside a 0.2 m band from the first sample.
    assert_eq!(r.tracking.settling_time_s, None);
    let r2 = analyze(
        &p,
        &AnalysisOptions {
            settle_s: Some(1.0),
            band_m: 0.2,
            source: None,
        },
        None,
    )
    .unwrap();
    assert_eq!(r2.tracking.settling_time_s, Some(0.0));
    assert!(r.tracking.laps.is_empty() && r.tracking.segments.is_empty());
}

/// A circle of radius 5 (ccw, centre 0) with the robot 0.2 m outside it, at the reference
/// robot's angle, heading along the tangent, for 2.5 laps. Outside a ccw circle is to the right
/// of the path: cross-track −0.2 exactly; along-track 0 (the projection is the reference point);
/// heading 0; distance to the reference robot 0.2. Laps 0, 1, 2 each show the same −0.2.
#[test]
fn circle_offset_radially() {
    let p = tmp("circle.mcap");
    let (rad, off, v) = (5.0, 0.2, 1.0);
    let cfg = config(
        "kind = \"circle\"\ntiming = \"time\"\nspeed_mps = 1.0\ncenter_m = [0.0, 0.0]\nradius_m = 5.0\nstart_angle_deg = 0.0\ndirection = \"ccw\"",
        0.02,
        0.0,
    );
    let lap_t = 2.0 * PI * rad / v;
    let n = (2.5 * lap_t / 0.02) as u64;
    write_log(&p, &cfg, n, 0.02, |_, t| {
        let a = v * t / rad;
        let h = a + PI / 2.0;
        (
            ((rad + off) * a.cos(), (rad + off) * a.sin(), h),
            (rad * a.cos(), rad * a.sin(), h, v * t),
            false,
        )
    });
    let r = report(&p);
    let e = &r.tracking.all;
    close(e.cross_track_m.bias, -0.2, 1e-9, "cross-track bias");
    close(e.cross_track_m.std, 0.0, 1e-9, "cross-track std");
    close(e.cross_track_m.p95_abs, 0.2, 1e-9, "cross-track p95");
    close(e.along_track_m.max_abs, 0.0, 1e-8, "along-track");
    close(e.heading_rad.max_abs, 0.0, 1e-9, "heading");
    close(e.position_m.max_abs, 0.2, 1e-9, "position");
    let laps: Vec<i64> = r.tracking.laps.iter().map(|g| g.index).collect();
    assert_eq!(laps, [0, 1, 2]);
    for g in &r.tracking.laps {
        close(
            g.errors.cross_track_m.bias,
            -0.2,
            1e-9,
            "lap cross-track bias",
        );
    }
    // Lap 1 starts one lap time in (to within a sample).
    close(r.tracking.laps[1].t_start_s, lap_t, 0.02, "lap 1 start");
}

/// On the row, the robot turned by a known +0.1 rad (left of the path direction): heading
/// error θ − θ_path = +0.1 at every sample (bias 0.1, std 0); the sim-style θ_e = θ_r − θ is
/// −0.1, so its |θ_e| statistics are 0.1. The position is on the path: cross-track 0.
#[test]
fn heading_error_of_a_known_rotation() {
    let p = tmp("rot.mcap");
    let cfg = config(
        "kind = \"line\"\ntiming = \"path\"\nspeed_mps = 1.0\na_m = [0.0, 0.0]\nb_m = [100.0, 0.0]",
        0.01,
        0.0,
    );
    write_log(&p, &cfg, 1000, 0.01, |_, t| {
        ((t, 0.0, 0.1), (t, 0.0, 0.0, t), false)
    });
    let r = report(&p);
    let h = &r.tracking.all.heading_rad;
    close(h.bias, 0.1, 1e-12, "heading bias");
    close(h.std, 0.0, 1e-12, "heading std");
    close(h.p95_abs, 0.1, 1e-12, "heading p95");
    close(r.summary.heading_error_rad.mean, 0.1, 1e-12, "|θ_e| mean");
    close(r.summary.final_error.theta_e, -0.1, 1e-12, "final θ_e");
    close(
        r.tracking.all.cross_track_m.max_abs,
        0.0,
        1e-12,
        "cross-track",
    );
}

/// Lateral error decaying as 0.3·e^(−t/2): |e| < 0.05 from t* = 2·ln 6 = 3.5835 s on, so the
/// settling time is the first sample at or after t*, 3.59 s on a 0.01 s grid.
#[test]
fn settling_time_of_an_exponential_approach() {
    let p = tmp("settle.mcap");
    let cfg = config(
        "kind = \"line\"\ntiming = \"path\"\nspeed_mps = 1.0\na_m = [0.0, 0.0]\nb_m = [100.0, 0.0]",
        0.01,
        0.0,
    );
    write_log(&p, &cfg, 1000, 0.01, |_, t| {
        ((t, 0.3 * (-t / 2.0).exp(), 0.0), (t, 0.0, 0.0, t), false)
    });
    let r = report(&p);
    let ts = r.tracking.settling_time_s.unwrap();
    assert!(2.0 * 6f64.ln() > 3.58, "t* = {}", 2.0 * 6f64.ln());
    close(ts, 3.59, 1e-9, "settling time");
}

/// A log without the `furrow.config` record cannot say which path was followed: a clear error
/// naming the file and the missing record, not a panic.
#[test]
fn log_without_config_is_a_clear_error() {
    let p = tmp("noconfig.mcap");
    let f = BufWriter::new(std::fs::File::create(&p).unwrap());
    let mut w = mcap::WriteOptions::new().create(f).unwrap();
    let mut c = channel::<PoseMsg>(&mut w, "/pose/truth");
    put(&mut w, &mut c, 1, &PoseMsg::default());
    w.finish().unwrap();
    let e = analyze(&p, &AnalysisOptions::default(), None)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("noconfig.mcap") && e.contains("furrow.config"),
        "{e}"
    );
}

/// A polyline (C² spline through three waypoints): the robot is 0.10 m left of the path up to
/// the middle waypoint and 0.20 m right after it, placed along the path's own normal. Per
/// segment: segment 0 has bias +0.10, segment 1 bias −0.20, each with std 0, and the sample
/// counts are those before and after the middle waypoint's arc length.
#[test]
fn per_segment_statistics_of_a_polyline() {
    use furrow_control::reference::{polyline, Path as _};
    let pts = [(0.0, 0.0), (10.0, 0.0), (20.0, 10.0)];
    let path = polyline(&pts, false).unwrap();
    let s1 = path.project(10.0, 0.0, None);
    let len = path.length();
    let p = tmp("polyline.mcap");
    let cfg = config(
        "kind = \"polyline\"\ntiming = \"path\"\nspeed_mps = 1.0\nwaypoints = [[0.0, 0.0], [10.0, 0.0], [20.0, 10.0]]",
        0.01,
        0.0,
    );
    let n = (len / 0.01) as u64;
    let offset = |s: f64| if s < s1 { 0.10 } else { -0.20 };
    write_log(&p, &cfg, n, 0.01, |_, t| {
        let q = path.at(t);
        let d = offset(t);
        let (sn, cs) = q.heading.sin_cos();
        (
            (q.x - d * sn, q.y + d * cs, q.heading),
            (q.x, q.y, q.heading, t),
            false,
        )
    });
    let r = report(&p);
    let seg = &r.tracking.segments;
    assert_eq!(seg.len(), 2, "{seg:?}");
    let n0 = (0..n).filter(|&k| (k as f64 * 0.01) < s1).count() as u64;
    assert_eq!(seg[0].errors.cross_track_m.n, n0);
    assert_eq!(seg[1].errors.cross_track_m.n, n - n0);
    close(
        seg[0].errors.cross_track_m.bias,
        0.10,
        1e-9,
        "segment 0 bias",
    );
    close(
        seg[1].errors.cross_track_m.bias,
        -0.20,
        1e-9,
        "segment 1 bias",
    );
    close(seg[0].errors.cross_track_m.std, 0.0, 1e-9, "segment 0 std");
    close(seg[1].errors.cross_track_m.std, 0.0, 1e-9, "segment 1 std");
    assert!(r.tracking.laps.is_empty());
}

/// A real-time log: the clock starts at an arbitrary wall-clock time (not the config's epoch)
/// and each period's reference and command are published 3 ms after its pose, so by log time
/// the pose of period k would meet the reference of period k − 1. Joined on `valid_ns` the
/// pairs are those of the same period: with the robot 0.10 m left of a row and the reference
/// level with it, along-track is 0 (1 cm per period if mis-paired at 1 m/s), and the settle cut
/// counts time from the first period (settle 2 s of 5 s: 300 samples).
#[test]
fn real_time_log_pairs_messages_of_the_same_period() {
    let p = tmp("realtime.mcap");
    let cfg = config(
        "kind = \"line\"\ntiming = \"path\"\nspeed_mps = 1.0\na_m = [0.0, 0.0]\nb_m = [100.0, 0.0]",
        0.01,
        2.0,
    );
    let f = BufWriter::new(std::fs::File::create(&p).unwrap());
    let mut w = mcap::WriteOptions::new().create(f).unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "furrow.config".into(),
        metadata: BTreeMap::from([("config.toml".to_string(), cfg)]),
    })
    .unwrap();
    let mut truth = channel::<PoseMsg>(&mut w, "/pose/truth");
    let mut refc = channel::<ReferenceMsg>(&mut w, "/reference");
    let mut cmd = channel::<CommandMsg>(&mut w, "/command");
    let origin: u64 = 1_800_000_000_123_456_789;
    for k in 0..500u64 {
        let ns = origin + k * 10_000_000;
        let t = k as f64 * 0.01;
        let pm = PoseMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            x: t,
            y: 0.1,
            ..Default::default()
        };
        let rm = ReferenceMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns + 3_000_000,
            x: t,
            s: t,
            ..Default::default()
        };
        let cm = CommandMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns + 3_000_000,
            v: t,
            ..Default::default()
        };
        put(&mut w, &mut truth, ns, &pm);
        put(&mut w, &mut refc, ns + 3_000_000, &rm);
        put(&mut w, &mut cmd, ns + 3_000_000, &cm);
    }
    w.finish().unwrap();
    let r = report(&p);
    assert_eq!(r.run.origin_ns, origin);
    assert_eq!(r.summary.samples_after_settle, 300);
    close(
        r.tracking.all.along_track_m.max_abs,
        0.0,
        1e-9,
        "along-track",
    );
    close(r.summary.position_error_m.max, 0.1, 1e-12, "position error");
    // The command of the last period (v = 4.99), not of the one before.
    close(r.summary.command.max_abs_v, 4.99, 1e-12, "max |v|");
    close(r.tracking.all.cross_track_m.bias, 0.1, 1e-12, "cross-track");
}
