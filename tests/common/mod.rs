//! Helpers shared by the end-to-end tests of the `furrow` binary.
#![allow(dead_code)]

pub mod emulator;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (configs live there).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Where [`fresh_dir`] puts `name` (without emptying it).
pub fn fresh_dir_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(name)
}

/// A fresh, empty directory for one test under cargo's per-target temporary directory.
pub fn fresh_dir(name: &str) -> PathBuf {
    let d = fresh_dir_path(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `furrow` with `args` from the repository root.
pub fn furrow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_furrow"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run furrow")
}

/// Runs `furrow ARGS`, asserts that it fails with an error naming each of `expected` and
/// never panics.
pub fn fails_with(args: &[&str], expected: &[&str]) {
    let o = furrow(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for e in expected {
        assert!(err.contains(e), "{args:?}: stderr lacks {e:?}: {err}");
    }
}

/// Runs `furrow sim CONFIG --out DIR --quiet [--set ...]`, asserts success and returns the
/// parsed summary.
pub fn sim(config: &str, out: &Path, sets: &[&str]) -> serde_json::Value {
    let mut args = vec!["sim", config, "--out", out.to_str().unwrap(), "--quiet"];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = furrow(&args);
    assert!(
        o.status.success(),
        "furrow {args:?} failed: {}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// A number from the summary by JSON pointer, e.g. "/cross_track_error_m/p95".
pub fn num(v: &serde_json::Value, pointer: &str) -> f64 {
    v.pointer(pointer)
        .and_then(|x| x.as_f64())
        .unwrap_or_else(|| panic!("{pointer} missing in {v}"))
}

/// A Python interpreter with the third-party `mcap` reader and its protobuf support, `shapely`
/// and `geojson` (the readers the field plans are checked with), `rosbags` and
/// `mcap-ros2-support` (the ROS 2 bag readers), `websockets` (the live view's client),
/// `cyclonedds` (the ROS 2 bridge's DDS peer): a virtual environment under cargo's temporary
/// directory, created and filled from `tests/support/requirements.txt` on first use, so
/// `cargo test` needs nothing installed but `python3` (with `venv`) and access to PyPI.
pub fn python_with_mcap() -> PathBuf {
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("py-mcap");
    let py = venv.join("bin/python3");
    let ready = |py: &Path| {
        Command::new(py)
            .args([
                "-c",
                "import mcap, mcap_protobuf, shapely, geojson, rosbags, mcap_ros2, websockets, \
                 cyclonedds",
            ])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false)
    };
    if ready(&py) {
        return py;
    }
    let run = |cmd: &mut Command, what: &str| {
        let o = cmd.output().unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(
            o.status.success(),
            "{what} failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    run(
        Command::new("python3").args(["-m", "venv"]).arg(&venv),
        "python3 -m venv",
    );
    let req = root().join("tests/support/requirements.txt");
    run(
        Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r",
            ])
            .arg(&req),
        "pip install -r tests/support/requirements.txt",
    );
    assert!(
        ready(&py),
        "the Python packages still not importable after installing them"
    );
    py
}

/// Per channel: (log time, publish time, payload) of its messages, as [`mcap_messages`] reads them.
pub type Log = std::collections::BTreeMap<String, Vec<(u64, u64, Vec<u8>)>>;

/// Per channel: (log time, publish time, payload) of every message in `path`, in file order,
/// read with the `mcap` crate. A file that ends early (no summary, cut chunk) is read up to the
/// last complete record.
pub fn mcap_messages(path: &Path) -> std::collections::BTreeMap<String, Vec<(u64, u64, Vec<u8>)>> {
    let bytes = std::fs::read(path).unwrap();
    let mut out: std::collections::BTreeMap<String, Vec<_>> = std::collections::BTreeMap::new();
    let opts = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    for m in mcap::MessageStream::new_with_options(&bytes, opts).unwrap() {
        let Ok(m) = m else { break };
        out.entry(m.channel.topic.clone()).or_default().push((
            m.log_time,
            m.publish_time,
            m.data.to_vec(),
        ));
    }
    out
}

/// Per channel: the name of its schema, from the file's summary, read with the `mcap` crate.
pub fn mcap_schemas(path: &Path) -> std::collections::BTreeMap<String, String> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    summary
        .channels
        .values()
        .map(|c| {
            let schema = c.schema.as_ref().map_or(String::new(), |s| s.name.clone());
            (c.topic.clone(), schema)
        })
        .collect()
}

/// A protobuf field value of a flat message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Field {
    Varint(u64),
    Double(f64),
}

/// Decodes a flat protobuf message (varint and 64-bit fields only, as all of Furrow's are)
/// into field number → value; fields the encoder skipped (proto3 defaults) are absent.
/// Written here so the test does not trust the encoder it checks.
pub fn decode_flat(mut b: &[u8]) -> std::collections::BTreeMap<u32, Field> {
    fn varint(b: &mut &[u8]) -> u64 {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let byte = b[0];
            *b = &b[1..];
            v |= ((byte & 0x7f) as u64) << shift;
            if byte & 0x80 == 0 {
                break;
            }
        }
        v
    }
    let mut out = std::collections::BTreeMap::new();
    while !b.is_empty() {
        let key = varint(&mut b);
        let (num, wire) = ((key >> 3) as u32, key & 7);
        match wire {
            0 => {
                out.insert(num, Field::Varint(varint(&mut b)));
            }
            1 => {
                let v = f64::from_le_bytes(b[..8].try_into().unwrap());
                b = &b[8..];
                out.insert(num, Field::Double(v));
            }
            w => panic!("unexpected wire type {w}"),
        }
    }
    out
}

/// Field `n` as f64 (absent = 0, the proto3 default).
pub fn f(m: &std::collections::BTreeMap<u32, Field>, n: u32) -> f64 {
    match m.get(&n) {
        Some(Field::Double(v)) => *v,
        Some(Field::Varint(v)) => *v as f64,
        None => 0.0,
    }
}

/// Field `n` as u64 (absent = 0).
pub fn u(m: &std::collections::BTreeMap<u32, Field>, n: u32) -> u64 {
    match m.get(&n) {
        Some(Field::Varint(v)) => *v,
        _ => 0,
    }
}

/// Fails on the first message that differs between two logs, naming channel, index and what.
pub fn assert_same_messages(run: &Path, sim: &Path) {
    let a = mcap_messages(run);
    let b = mcap_messages(sim);
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "channel sets differ"
    );
    for (topic, xs) in &a {
        let ys = &b[topic];
        for (i, (x, y)) in xs.iter().zip(ys).enumerate() {
            assert_eq!(
                x.0, y.0,
                "{topic} message {i}: log time {} (run) vs {} (sim)",
                x.0, y.0
            );
            assert_eq!(x.1, y.1, "{topic} message {i}: publish time differs");
            assert!(
                x.2 == y.2,
                "{topic} message {i} at {}: payload bytes differ",
                x.0
            );
        }
        assert_eq!(
            xs.len(),
            ys.len(),
            "{topic}: {} messages (run) vs {} (sim)",
            xs.len(),
            ys.len()
        );
    }
}

/// Names of /dev/shm entries under `prefix` (what a run left behind).
pub fn shm_entries(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| n.starts_with(prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// Asserts that a run left nothing under `prefix` in /dev/shm, nor socket directories.
pub fn assert_no_shm(prefix: &str) {
    let left = shm_entries(prefix);
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    let sockets = furrow_runtime::uds::root().join(prefix);
    assert!(!sockets.exists(), "left: {}", sockets.display());
}

/// The pid of the running `furrow <process>` of the run with `prefix`.
pub fn pid_of(process: &str, prefix: &str) -> Option<i32> {
    let o = Command::new("pgrep")
        .args(["-f", &format!("furrow {process} .*--prefix {prefix}")])
        .output()
        .ok()?;
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .next()?
        .trim()
        .parse()
        .ok()
}

/// The `summary.json` of a lockstep `furrow run` in `dir`, without what only a run has: its
/// losses by channel, asserted to be none (lockstep paces every process; nothing is lost).
/// What is left is what `furrow sim` writes for the same scenario.
pub fn lockstep_summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let lost = v
        .as_object_mut()
        .unwrap()
        .remove("messages_lost_by_channel")
        .expect("a run's summary counts losses by channel");
    let lost = lost.as_object().unwrap();
    assert!(
        lost.contains_key("/pose/truth") && lost.contains_key("/pose"),
        "{lost:?}"
    );
    assert!(
        lost.values().all(|n| n.as_u64() == Some(0)),
        "lockstep lost messages: {lost:?}"
    );
    v
}

/// A `summary.json` as JSON.
pub fn summary_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The pid of `furrow <process>` of the run with `prefix`, once it runs (panics after 20 s).
pub fn wait_pid(process: &str, prefix: &str) -> i32 {
    let t0 = std::time::Instant::now();
    loop {
        if let Some(p) = pid_of(process, prefix) {
            return p;
        }
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(20),
            "{process} never appeared"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Writes at `path` an MCAP file another tool could have written: one JSON message on
/// `/chatter`, no Furrow config record.
pub fn foreign_mcap(path: &Path) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let ch = w
        .add_channel(0, "/chatter", "json", &Default::default())
        .unwrap();
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 1,
            publish_time: 1,
        },
        b"{}",
    )
    .unwrap();
    w.finish().unwrap();
}

/// Waits for a real-time `furrow run` started with piped output: it succeeded, nothing
/// panicked, and its shared memory is gone; its stderr.
pub fn finish_run(child: std::process::Child, prefix: &str) -> String {
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_no_shm(prefix);
    err
}

/// hw-io applied a command in each of the run's `periods` (one `/latency` record each, in
/// the summary in `dir`) and its watchdog never fired (its last line in `err`).
pub fn assert_every_period_applied(dir: &Path, err: &str, periods: u64) {
    assert_eq!(summary_json(dir)["latency_records"], periods);
    assert!(
        err.contains(&format!(
            "hw-io: {periods} periods, command watchdog fired 0 times"
        )),
        "{err}"
    );
}
