//! Damaged logs: a log cut mid-chunk (crash, power loss) is read up to its last complete chunk
//! with a warning saying what was recovered; random byte corruption gives a clear error naming
//! the file, never a panic.

mod common;

use common::{fresh_dir, furrow, sim};
use furrow_analysis::report::analyze::{analyze, AnalysisOptions};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Messages per topic in each chunk of a complete log, from the `mcap` crate's indexed reader
/// (the summary's chunk indexes): the independent count of what a cut log still holds.
fn chunk_contents(full: &[u8]) -> Vec<(u64, u64, BTreeMap<String, u64>)> {
    let s = mcap::Summary::read(full)
        .unwrap()
        .expect("complete log has a summary");
    s.chunk_indexes
        .iter()
        .map(|ci| {
            let mut m = BTreeMap::new();
            for msg in s.stream_chunk(full, ci).unwrap() {
                *m.entry(msg.unwrap().channel.topic.clone()).or_insert(0) += 1;
            }
            (ci.chunk_start_offset, ci.chunk_length, m)
        })
        .collect()
}

fn field_log(dir: &str) -> (PathBuf, Vec<u8>) {
    let d = fresh_dir(dir);
    sim(
        "configs/field-circle-7m.toml",
        &d.join("s"),
        &["sim.duration_s=40"],
    );
    let p = d.join("s/run.mcap");
    let bytes = std::fs::read(&p).unwrap();
    (d, bytes)
}

#[test]
fn log_cut_mid_chunk_is_read_to_its_last_complete_chunk() {
    let (d, full) = field_log("report_damage_cut");
    let chunks = chunk_contents(&full);
    assert!(
        chunks.len() >= 4,
        "{} chunks: too few to cut in the middle",
        chunks.len()
    );
    let c = chunks.len() / 2;
    let (start, len, _) = &chunks[c];
    // Half-way through chunk c: chunks 0..c are complete, chunk c is not.
    let cut = (start + len / 2) as usize;
    let kept: Vec<&BTreeMap<String, u64>> = chunks
        .iter()
        .filter(|(s, l, _)| (s + l) as usize <= cut)
        .map(|(_, _, m)| m)
        .collect();
    assert_eq!(kept.len(), c);
    let expect_msgs: u64 = kept.iter().flat_map(|m| m.values()).sum();
    let expect_truth: u64 = kept
        .iter()
        .map(|m| m.get("/pose/truth").copied().unwrap_or(0))
        .sum();
    let cut_path = d.join("cut.mcap");
    std::fs::write(&cut_path, &full[..cut]).unwrap();

    let r = analyze(&cut_path, &AnalysisOptions::default(), None).unwrap();
    let t = r.log.truncation.as_ref().expect("flagged as truncated");
    assert_eq!(t.messages, expect_msgs);
    assert_eq!(t.chunks, c as u64);
    assert_eq!(r.summary.steps, expect_truth);
    assert!(expect_truth > 0 && expect_truth < 4000, "{expect_truth}");

    // The command line warns on stderr, says how much, and still writes the report.
    let out = d.join("rep");
    let o = furrow(&[
        "report",
        cut_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cut.mcap")
            && err.contains(&format!(
                "recovered {expect_msgs} messages in {c} complete chunks"
            )),
        "{err}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(j["log"]["truncated"]["messages_recovered"], expect_msgs);

    // Cut exactly at the end of chunk c: that chunk is complete and kept too.
    let at = (chunks[c].0 + chunks[c].1) as usize;
    std::fs::write(&cut_path, &full[..at]).unwrap();
    let r = analyze(&cut_path, &AnalysisOptions::default(), None).unwrap();
    let plus: u64 = chunks[c].2.values().sum();
    assert_eq!(r.log.truncation.unwrap().messages, expect_msgs + plus);

    // Cut before the first chunk ends: nothing to recover, a clear error.
    std::fs::write(&cut_path, &full[..(chunks[0].0 as usize + 10)]).unwrap();
    let e = analyze(&cut_path, &AnalysisOptions::default(), None)
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("cut.mcap") && e.to_string().contains("not one complete chunk"),
        "{e}"
    );
}

#[test]
fn foreign_and_empty_files_are_clear_errors() {
    let d = fresh_dir("report_damage_foreign");
    let p = d.join("notes.mcap");
    std::fs::write(&p, b"these are field notes, not a log\n").unwrap();
    let e = analyze(&p, &AnalysisOptions::default(), None)
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("notes.mcap") && e.to_string().contains("not an MCAP file"),
        "{e}"
    );
    std::fs::write(&p, b"").unwrap();
    let e = analyze(&p, &AnalysisOptions::default(), None)
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("notes.mcap") && e.to_string().contains("empty"),
        "{e}"
    );
}

/// A small uncompressed and a small compressed log, made once.
fn small_logs() -> &'static [(PathBuf, Vec<u8>, String)] {
    static LOGS: std::sync::OnceLock<Vec<(PathBuf, Vec<u8>, String)>> = std::sync::OnceLock::new();
    LOGS.get_or_init(|| {
        let d = fresh_dir("report_damage_small");
        let mut v = Vec::new();
        for compress in ["true", "false"] {
            let o = d.join(format!("c{compress}"));
            sim(
                "configs/field-circle-7m.toml",
                &o,
                &[
                    "sim.duration_s=2",
                    "metrics.settle_s=0",
                    "log.views=false",
                    &format!("log.compress={compress}"),
                ],
            );
            let p = o.join("run.mcap");
            let bytes = std::fs::read(&p).unwrap();
            let clean = analyze(&p, &AnalysisOptions::default(), None).unwrap();
            let s = format!("{:?}", clean.summary);
            v.push((p, bytes, s));
        }
        v
    })
}

fn damaged_path(i: usize) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("report_damage_small/flipped{i}.mcap"))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, .. ProptestConfig::default() })]

    /// 1 to 4 random bytes changed anywhere in a real log (compressed or not): the reader
    /// returns, without panicking, either an error that names the file, or a result flagged as
    /// truncated (a corrupt length read as the end of the file), or — when the change hit bytes
    /// that no reader uses (e.g. the summary offsets the linear reader does not need) — exactly
    /// the clean log's summary. Corruption that changes any number unnoticed fails the test.
    #[test]
    fn random_corruption_is_an_error_not_a_panic(
        which in 0usize..2,
        flips in proptest::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 1..5),
    ) {
        let (_, bytes, clean) = &small_logs()[which];
        let mut b = bytes.clone();
        for (i, x) in &flips {
            let k = i.index(b.len());
            b[k] ^= x;
        }
        let p = damaged_path(which);
        std::fs::write(&p, &b).unwrap();
        match analyze(&p, &AnalysisOptions::default(), None) {
            Err(e) => prop_assert!(e.to_string().contains(&format!("flipped{which}.mcap")), "{e}"),
            Ok(r) => {
                if r.log.truncation.is_none() {
                    prop_assert_eq!(&format!("{:?}", r.summary), clean);
                }
            }
        }
    }
}

/// One byte changed inside a chunk's data, compressed or not, is caught by the chunk's CRC
/// (or by zstd) and reported as corruption at that chunk.
#[test]
fn a_changed_byte_inside_a_chunk_is_reported_as_corruption() {
    for (i, (_, bytes, _)) in small_logs().iter().enumerate() {
        let chunks = chunk_contents(bytes);
        let (start, len, _) = chunks[chunks.len() / 2];
        let mut b = bytes.clone();
        b[(start + len / 2) as usize] ^= 0x40;
        let p = damaged_path(10 + i);
        std::fs::write(&p, &b).unwrap();
        let e = analyze(&p, &AnalysisOptions::default(), None)
            .err()
            .expect("corruption detected");
        assert!(
            e.to_string().contains(&format!("flipped{}.mcap", 10 + i))
                && e.to_string().contains("corrupt"),
            "{e}"
        );
    }
}

/// A corrupt length is refused before anything is allocated for it, and what precedes it is
/// kept: a chunk whose record length says 512 MiB (more than the file) ends the log there, with
/// every message of the chunks before it recovered; a chunk whose decompressed size says
/// 512 MiB (over 1024 times its compressed size) is reported as corrupt.
#[test]
fn a_corrupt_length_is_capped_by_the_file() {
    let (d, bytes) = field_log("report_damage_length");
    let bytes = &bytes;
    let chunks = chunk_contents(bytes);
    let k = chunks.len() / 2;
    assert!(k > 0, "{} chunks", chunks.len());
    let (start, _, _) = chunks[k];
    let before: u64 = chunks[..k]
        .iter()
        .map(|(_, _, m)| m.values().sum::<u64>())
        .sum();
    let claim: u64 = 1 << 29;
    // The record length: the 8 bytes after the chunk's opcode.
    let mut b = bytes.clone();
    let at = start as usize + 1;
    b[at..at + 8].copy_from_slice(&claim.to_le_bytes());
    let p = d.join("length.mcap");
    std::fs::write(&p, &b).unwrap();
    let r = analyze(&p, &AnalysisOptions::default(), None).unwrap();
    let t = r.log.truncation.expect("flagged as cut");
    assert!(
        t.reason.contains(&format!("claims {claim} bytes")),
        "{}",
        t.reason
    );
    assert_eq!(t.messages, before);
    // The decompressed size: after the opcode, the length and the two time stamps.
    let mut b = bytes.clone();
    let at = start as usize + 1 + 8 + 16;
    b[at..at + 8].copy_from_slice(&claim.to_le_bytes());
    let p = d.join("size.mcap");
    std::fs::write(&p, &b).unwrap();
    let e = analyze(&p, &AnalysisOptions::default(), None)
        .err()
        .expect("refused");
    // Refused for its stated size (the mcap crate's limit), not after allocating it.
    assert!(
        e.to_string().contains("corrupt chunk at byte")
            && e.to_string().contains("length exceeds limit"),
        "{e}"
    );
}
