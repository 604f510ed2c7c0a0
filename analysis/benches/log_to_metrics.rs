//! Messages per second from an MCAP log to metrics and fits, on a one-hour, 100 Hz log.
//!
//! The log is written once by this bench (zstd chunks, the mcap crate's default chunk size)
//! with the message mix of `furrow sim`: `/pose`, `/pose/truth`, `/reference`, `/command`,
//! `/wheels`, `/tracking_error` at 100 Hz and `/gps` at 5 Hz — 2.18 million messages — for a
//! robot circling a 7 m circle with a slowly oscillating offset. Measured: `analyze` (read and
//! decode every channel into polars tables, align, metrics, fits) and `read_log` alone.
//!
//! `cargo bench -p furrow-analysis --bench log_to_metrics` (release profile, as always).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use furrow_analysis::read::{read_log, ReadOptions};
use furrow_analysis::report::analyze::{analyze, AnalysisOptions};
use furrow_control::msg::{
    CommandMsg, GpsFixMsg, PoseMsg, ReferenceMsg, TrackingErrorMsg, WheelsMsg,
};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

const EPOCH_S: u64 = 1_777_593_600;
const STEPS: u64 = 360_000;

const CONFIG: &str = "[robot]\nname = \"bench\"\ntrack_width_m = 0.6\nwheel_radius_m = 0.2\n\
[sim]\nduration_s = 3600.0\ncontrol_period_s = 0.01\nepoch_unix_s = 1777593600\n\
[controller]\nkind = \"smc\"\n[reference]\nkind = \"circle\"\ntiming = \"time\"\nspeed_mps = 1.0\n\
center_m = [0.0, 0.0]\nradius_m = 7.0\nstart_angle_deg = 0.0\ndirection = \"ccw\"\n\
[start]\nx_m = 7.0\ny_m = 0.0\ntheta_deg = 90.0\n[plant]\nground = \"wet\"\n\
[estimator]\nkind = \"truth\"\n[metrics]\nsettle_s = 10.0\n";

type W = mcap::Writer<BufWriter<std::fs::File>>;

fn channel<T: foxglove::Encode>(w: &mut W, topic: &str) -> u16 {
    let s = T::get_schema().unwrap();
    let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
    w.add_channel(sid, topic, &T::get_message_encoding(), &BTreeMap::new())
        .unwrap()
}

fn put<T: foxglove::Encode>(w: &mut W, ch: u16, seq: u32, ns: u64, m: &T, buf: &mut Vec<u8>)
where
    T::Error: std::fmt::Debug,
{
    buf.clear();
    m.encode(buf).unwrap();
    let h = mcap::records::MessageHeader {
        channel_id: ch,
        sequence: seq,
        log_time: ns,
        publish_time: ns,
    };
    w.write_to_known_channel(&h, buf).unwrap();
}

/// Writes the one-hour log (once per bench run) and returns its path and message count.
fn hour_log() -> (PathBuf, u64) {
    let dir = std::env::temp_dir().join("furrow-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hour-100hz.mcap");
    let f = BufWriter::new(std::fs::File::create(&path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .create(f)
        .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "furrow.config".into(),
        metadata: BTreeMap::from([("config.toml".to_string(), CONFIG.to_string())]),
    })
    .unwrap();
    let c_truth = channel::<PoseMsg>(&mut w, "/pose/truth");
    let c_pose = channel::<PoseMsg>(&mut w, "/pose");
    let c_ref = channel::<ReferenceMsg>(&mut w, "/reference");
    let c_cmd = channel::<CommandMsg>(&mut w, "/command");
    let c_wh = channel::<WheelsMsg>(&mut w, "/wheels");
    let c_err = channel::<TrackingErrorMsg>(&mut w, "/tracking_error");
    let c_gps = channel::<GpsFixMsg>(&mut w, "/gps");
    let (r, v) = (7.0f64, 1.0f64);
    let mut buf = Vec::new();
    let mut n = 0u64;
    for k in 0..STEPS {
        let t = k as f64 * 0.01;
        let ns = EPOCH_S * 1_000_000_000 + k * 10_000_000;
        let a = v * t / r;
        let off = 0.05 * (0.1 * t).sin();
        let h = a + std::f64::consts::FRAC_PI_2;
        let seq = k as u32;
        let p = PoseMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            x: (r + off) * a.cos(),
            y: (r + off) * a.sin(),
            theta: h,
            v,
            omega: v / r,
            ..Default::default()
        };
        let rm = ReferenceMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            x: r * a.cos(),
            y: r * a.sin(),
            theta: h,
            v,
            omega: v / r,
            s: v * t,
            curvature: 1.0 / r,
            ..Default::default()
        };
        let cm = CommandMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            v,
            omega: v / r,
            v_left: v - 0.3 / r,
            v_right: v + 0.3 / r,
            v_requested: v,
            omega_requested: v / r,
            saturated: k % 10 == 0,
        };
        let wm = WheelsMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            left_mps: (v - 0.3 / r) / 0.95,
            right_mps: (v + 0.3 / r) / 0.95,
            left_ticks: k as i64 * 3,
            right_ticks: k as i64 * 4,
            ..Default::default()
        };
        let em = TrackingErrorMsg {
            seq: k,
            valid_ns: ns,
            publish_ns: ns,
            y_e: -off,
            position_error: off.abs(),
            cross_track: -off,
            path_s: v * t,
            ..Default::default()
        };
        put(&mut w, c_truth, seq, ns, &p, &mut buf);
        put(&mut w, c_pose, seq, ns, &p, &mut buf);
        put(&mut w, c_ref, seq, ns, &rm, &mut buf);
        put(&mut w, c_cmd, seq, ns, &cm, &mut buf);
        put(&mut w, c_wh, seq, ns, &wm, &mut buf);
        put(&mut w, c_err, seq, ns, &em, &mut buf);
        n += 6;
        if k % 20 == 0 {
            let g = GpsFixMsg {
                seq: k / 20,
                valid_ns: ns,
                publish_ns: ns,
                east: p.x,
                north: p.y,
                sigma_m: 0.01,
                course_rad: h - 0.05 * v * v / r,
                speed_mps: v,
                quality: 4,
                ..Default::default()
            };
            put(&mut w, c_gps, (k / 20) as u32, ns, &g, &mut buf);
            n += 1;
        }
    }
    w.finish().unwrap();
    (path, n)
}

fn bench(c: &mut Criterion) {
    let (path, n) = hour_log();
    let size = std::fs::metadata(&path).unwrap().len();
    eprintln!(
        "log: {} messages, {:.1} MB, {}",
        n,
        size as f64 / 1e6,
        path.display()
    );
    let mut g = c.benchmark_group("one_hour_100hz");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n));
    g.bench_function("read_log", |b| {
        b.iter(|| read_log(Path::new(&path), &ReadOptions::default()).unwrap())
    });
    g.bench_function("analyze (read, metrics, fits)", |b| {
        b.iter(|| analyze(&path, &AnalysisOptions::default(), None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
