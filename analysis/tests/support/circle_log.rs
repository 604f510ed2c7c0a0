//! A synthetic `furrow sim`-like log for the analysis' tests and benchmark: a robot circling
//! 7 m at 1 m/s with a slowly oscillating offset, `/pose`, `/pose/truth`, `/reference`,
//! `/command`, `/wheels`, `/tracking_error` at 100 Hz and `/gps` at 5 Hz, zstd chunks of the
//! mcap crate's default size, the config as the `furrow.config` metadata.

use furrow_control::msg::{
    CommandMsg, GpsFixMsg, PoseMsg, ReferenceMsg, TrackingErrorMsg, WheelsMsg,
};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

pub const EPOCH_S: u64 = 1_777_593_600;

/// The config of a log of `steps` periods, for robot `name`.
pub fn config(name: &str, steps: u64) -> String {
    format!(
        "[robot]\nname = \"{name}\"\ntrack_width_m = 0.6\nwheel_radius_m = 0.2\n\
[sim]\nduration_s = {}\ncontrol_period_s = 0.01\nepoch_unix_s = 1777593600\n\
[controller]\nkind = \"smc\"\n[reference]\nkind = \"circle\"\ntiming = \"time\"\nspeed_mps = 1.0\n\
center_m = [0.0, 0.0]\nradius_m = 7.0\nstart_angle_deg = 0.0\ndirection = \"ccw\"\n\
[start]\nx_m = 7.0\ny_m = 0.0\ntheta_deg = 90.0\n[plant]\nground = \"wet\"\n\
[estimator]\nkind = \"truth\"\n[metrics]\nsettle_s = 10.0\n",
        steps as f64 * 0.01
    )
}

type W = mcap::Writer<BufWriter<std::fs::File>>;

pub fn channel<T: foxglove::Encode>(w: &mut W, topic: &str) -> u16 {
    let s = T::get_schema().unwrap();
    let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
    w.add_channel(sid, topic, &T::get_message_encoding(), &BTreeMap::new())
        .unwrap()
}

pub fn put<T: foxglove::Encode>(w: &mut W, ch: u16, seq: u32, ns: u64, m: &T, buf: &mut Vec<u8>)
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

/// Writes `steps` periods of robot `name` to `path`; returns the messages written. With
/// `late_wheels`, each wheel message of an odd period is logged 5 ms after the next period's,
/// out of time order.
pub fn write(path: &Path, name: &str, steps: u64, late_wheels: bool) -> u64 {
    let f = BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .create(f)
        .unwrap();
    w.write_metadata(&mcap::records::Metadata {
        name: "furrow.config".into(),
        metadata: BTreeMap::from([("config.toml".to_string(), config(name, steps))]),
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
    for k in 0..steps {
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
        let wheel_ns = if late_wheels && k % 2 == 1 {
            ns + 15_000_000
        } else {
            ns
        };
        put(&mut w, c_truth, seq, ns, &p, &mut buf);
        put(&mut w, c_pose, seq, ns, &p, &mut buf);
        put(&mut w, c_ref, seq, ns, &rm, &mut buf);
        put(&mut w, c_cmd, seq, ns, &cm, &mut buf);
        put(&mut w, c_wh, seq, wheel_ns, &wm, &mut buf);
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
    n
}
