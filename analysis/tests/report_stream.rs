//! A report streamed from the log (`analyze_into`: Parquet written by row groups while the log is
//! read, only the fields the analysis reads kept) is the report of the whole log (`analyze`):
//! the same documents byte for byte, and every channel's Parquet table the same rows.

use furrow_analysis::read::{read_from, read_log, ReadOptions, RowSink, BATCH_ROWS};
use furrow_analysis::report::analyze::{analyze, analyze_into, AnalysisOptions};
use furrow_analysis::report::write_report;
use furrow_control::msg::PoseMsg;
use polars::prelude::{DataFrame, ParquetReader, SerReader};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

mod support {
    pub mod circle_log;
}
use support::circle_log::{self, channel, put};

/// Two and a half batches of the 100 Hz channels: a batch runs past BATCH_ROWS to the end of
/// its chunk (a 1 MiB chunk of this log holds about 1 500 rows of a channel), so half a batch
/// is left whatever the two batches took.
const STEPS: u64 = 2 * BATCH_ROWS as u64 + BATCH_ROWS as u64 / 2;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("furrow-report-stream-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_log(path: &Path, steps: u64, late_wheels: bool) {
    circle_log::write(path, "stream", steps, late_wheels);
}

fn files(dir: &Path) -> BTreeMap<String, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(p.strip_prefix(dir).unwrap().display().to_string(), p);
            }
        }
    }
    out
}

fn parquet(path: &Path) -> (DataFrame, usize) {
    let mut r = ParquetReader::new(std::fs::File::open(path).unwrap());
    let groups = r.get_metadata().unwrap().row_groups.len();
    (r.finish().unwrap(), groups)
}

fn same_frames(a: &DataFrame, b: &DataFrame, what: &str) {
    assert_eq!(a.get_column_names(), b.get_column_names(), "{what}");
    assert_eq!(a.height(), b.height(), "{what}");
    for (x, y) in a.columns().iter().zip(b.columns()) {
        assert!(x.equals(y), "{what}: column {} differs", x.name());
    }
}

#[test]
fn the_streamed_report_is_the_report_of_the_whole_log() {
    let d = tmp("same");
    let log = d.join("run.mcap");
    write_log(&log, STEPS, false);
    let opts = AnalysisOptions::default();
    let streamed = analyze_into(&log, &opts, None, &d.join("streamed")).unwrap();
    let whole = analyze(&log, &opts, None).unwrap();
    // Only the fields read are kept: the command's wheel speeds are not, its speeds are.
    let cmd = streamed.log.channel("/command").unwrap();
    assert!(cmd.column("v").is_ok() && cmd.column("v_left").is_err());
    assert_eq!(streamed.log.channels["/command"].messages, STEPS as usize);
    assert_eq!(
        streamed.log.channels["/command"].fields,
        whole.log.channel("/command").unwrap().width() - 1
    );
    write_report(&d.join("streamed"), &[streamed]).unwrap();
    write_report(&d.join("whole"), &[whole]).unwrap();
    let (s, w) = (files(&d.join("streamed")), files(&d.join("whole")));
    assert_eq!(s.keys().collect::<Vec<_>>(), w.keys().collect::<Vec<_>>());
    let mut tables = 0;
    for (name, p) in &s {
        if name.ends_with(".parquet") {
            let ((a, groups), (b, _)) = (parquet(p), parquet(&w[name]));
            same_frames(&a, &b, name);
            if name.ends_with("/pose.parquet") || name.ends_with("/errors.parquet") {
                // Written by row groups of a batch each: 3 for 2 batches and a rest.
                assert_eq!(groups, 3, "{name}");
            }
            tables += 1;
        } else {
            let (a, b) = (std::fs::read(p).unwrap(), std::fs::read(&w[name]).unwrap());
            assert!(a == b, "{name} differs");
        }
    }
    // Seven channels and the errors; no staging directory is left behind, in the dataset or
    // beside it.
    assert_eq!(tables, 8, "{:?}", s.keys().collect::<Vec<_>>());
    for dir in [d.join("streamed"), d.join("streamed/parquet")] {
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            names.iter().all(|n| !n.starts_with('.')),
            "{dir:?}: {names:?}"
        );
    }
    assert_eq!(
        std::fs::read_dir(d.join("streamed/parquet"))
            .unwrap()
            .count(),
        1,
        "only robot=stream"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Keeps the rows it is given, per topic.
#[derive(Default)]
struct Rows(std::sync::Mutex<BTreeMap<String, Vec<DataFrame>>>);

impl RowSink for Rows {
    fn rows(&self, topic: &str, rows: DataFrame) -> Result<(), furrow_analysis::Error> {
        self.0
            .lock()
            .unwrap()
            .entry(topic.to_string())
            .or_default()
            .push(rows);
        Ok(())
    }
}

#[test]
fn kept_columns_are_sorted_like_the_whole_table_and_the_sink_gets_every_row() {
    let d = tmp("order");
    let log = d.join("run.mcap");
    let steps = BATCH_ROWS as u64 + 10;
    write_log(&log, steps, true);
    let whole = read_log(&log, &ReadOptions::default()).unwrap();
    let sink = Rows::default();
    let keep = |t: &str, f: &str| t == "/wheels" && (f == "log_time" || f == "seq");
    let bytes = std::fs::metadata(&log).unwrap().len();
    let mut file = std::fs::File::open(&log).unwrap();
    let thin = read_from(
        &mut file,
        bytes,
        &log,
        &ReadOptions {
            keep: Some(&keep),
            sink: Some(&sink),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    // The kept columns of the out-of-order channel, sorted by log time as the whole table is.
    let w = whole.channel("/wheels").unwrap();
    let kept = thin.channel("/wheels").unwrap();
    same_frames(kept, &w.select(["log_time", "seq"]).unwrap(), "/wheels");
    let t: Vec<u64> = kept
        .column("log_time")
        .unwrap()
        .u64()
        .unwrap()
        .into_no_null_iter()
        .collect();
    assert!(t.windows(2).all(|p| p[0] <= p[1]));
    // A channel with nothing kept has no column, but its count.
    assert_eq!(thin.channel("/pose").unwrap().width(), 0);
    assert_eq!(thin.channels["/pose"].messages, steps as usize);
    // The sink got every row of every channel, every field, in file order.
    let got = sink.0.into_inner().unwrap();
    assert_eq!(got.len(), whole.channels.len());
    for (topic, batches) in &got {
        // A batch ends at the first chunk boundary past BATCH_ROWS rows, and a chunk of the
        // writer's default size (1 MiB) holds far fewer than BATCH_ROWS messages.
        let (last, full) = batches.split_last().unwrap();
        assert!(full
            .iter()
            .all(|b| (BATCH_ROWS..2 * BATCH_ROWS).contains(&b.height())));
        assert!(last.height() < 2 * BATCH_ROWS);
        let n: usize = batches.iter().map(DataFrame::height).sum();
        assert_eq!(n, whole.channels[topic].messages, "{topic}");
        assert_eq!(
            batches[0].width(),
            whole.channel(topic).unwrap().width(),
            "{topic}"
        );
    }
    let first = &got["/wheels"][0];
    let seq: Vec<u64> = first
        .column("seq")
        .unwrap()
        .u64()
        .unwrap()
        .into_no_null_iter()
        .take(4)
        .collect();
    assert_eq!(seq, [0, 1, 2, 3], "file order, not time order");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_report_whose_second_log_fails_leaves_no_tables_of_the_first() {
    // The first log is analysed and its tables staged; the second is refused: the report
    // fails and the dataset gets nothing, not the first run's tables without their errors.
    let d = tmp("second");
    let good = d.join("good.mcap");
    write_log(&good, 2_000, false);
    let bad = d.join("bad.mcap");
    std::fs::write(&bad, b"not a log").unwrap();
    let out = d.join("out");
    let e =
        furrow_analysis::report::command::run(&furrow_analysis::report::command::ReportOptions {
            logs: vec![good, bad],
            out: out.clone(),
            settle_s: Some(0.0),
            band_m: 0.05,
            quiet: true,
        })
        .unwrap_err();
    assert!(e.to_string().contains("bad.mcap"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_failed_streamed_analysis_leaves_no_tables() {
    // A log the reader takes but the analysis refuses (no config): the staged tables go.
    let d = tmp("failed");
    let log = d.join("run.mcap");
    let f = BufWriter::new(std::fs::File::create(&log).unwrap());
    let mut w = mcap::WriteOptions::new().create(f).unwrap();
    let c = channel::<PoseMsg>(&mut w, "/pose");
    for k in 0..1000u64 {
        let m = PoseMsg {
            seq: k,
            ..Default::default()
        };
        put(&mut w, c, k as u32, k * 10_000_000, &m, &mut Vec::new());
    }
    w.finish().unwrap();
    let out = d.join("out");
    let e = analyze_into(&log, &AnalysisOptions::default(), None, &out)
        .err()
        .expect("a log without its config is refused");
    assert!(e.to_string().contains("config"), "{e}");
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
    let _ = std::fs::remove_dir_all(&d);
}
