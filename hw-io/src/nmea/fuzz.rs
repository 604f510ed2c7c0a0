//! Fuzz campaign of the NMEA input (framer, parser, counters, fix assembler), seeded from the
//! gpsd captures: runs of one to four consecutive lines of every capture, terminators and
//! start-up junk included. Ignored in CI; `docs/fuzz.sh` runs it.

use super::fix::FixAssembler;
use super::tests::{sane, GPSD_DIR};
use super::*;
use furrow_control::fuzz::{self, Mutator};

const TOKENS: &[&[u8]] = &[
    b"$GPGGA,",
    b"$GNRMC,",
    b"$GPVTG,",
    b"$GPHDT,",
    b"$GPGST,",
    b"!AIVDM,",
    b",N,",
    b",S,",
    b",E,",
    b",W,",
    b",A,",
    b",V,",
    b",M,",
    b",T,",
    b",K,",
    b"*47",
    b"235960.999999999",
    b"9959.99999999",
    b"18000.0000",
    b"311299",
    b"290200",
    b"0000000000",
];

fn seeds() -> Vec<Vec<u8>> {
    let mut names: Vec<_> = std::fs::read_dir(GPSD_DIR)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "log"))
        .collect();
    names.sort();
    assert!(names.len() >= 40, "gpsd captures missing from {GPSD_DIR}");
    let mut out = Vec::new();
    for p in names {
        let bytes = std::fs::read(&p).unwrap();
        let lines: Vec<&[u8]> = bytes.split_inclusive(|&b| b == b'\n').collect();
        for (i, _) in lines.iter().enumerate() {
            let n = 1 + i % 4;
            out.push(lines[i..(i + n).min(lines.len())].concat());
        }
    }
    out
}

/// Rewrites the `*hh` of every line to the XOR of its bytes (the mutations break most), so
/// mutated fields reach the field parsers.
fn fix_checksums(b: &mut Vec<u8>) {
    let mut start = None;
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'$' | b'!' => start = Some(i),
            b'*' if start.is_some() => {
                let from = start.take().unwrap_or(i) + 1;
                let x = b[from..i].iter().fold(0u8, |a, &c| a ^ c);
                let hex = format!("{x:02X}");
                let end = (i + 3).min(b.len());
                b.splice(i + 1..end, hex.bytes());
                i += 2;
            }
            b'\r' | b'\n' => start = None,
            _ => {}
        }
        i += 1;
    }
}

/// Everything the reader and the assembler produce from `bytes` pushed in pieces of `piece`.
fn read(bytes: &[u8], piece: usize) -> (Vec<Result<Sentence, Error>>, Counters, usize) {
    let mut reader = Reader::new();
    let mut fixes = FixAssembler::new();
    let mut items = Vec::new();
    let mut n_fixes = 0;
    let mut check_fix = |f: fix::GnssFix| {
        let d = format!("{f:?}");
        assert!(!d.contains("NaN") && !d.contains("inf"), "fix {d}");
        n_fixes += 1;
    };
    for chunk in bytes.chunks(piece.max(1)) {
        for item in reader.push(chunk) {
            if let Ok(s) = &item {
                fixes.push(s, &mut check_fix);
            }
            items.push(item);
        }
    }
    fixes.flush(&mut check_fix);
    let c = *reader.counters();
    let f = reader.framer();
    assert_eq!(c.total(), items.len() as u64);
    assert_eq!(f.items_produced(), items.len() as u64);
    assert_eq!(f.lines_started(), c.total() + f.in_line() as u64);
    (items, c, n_fixes)
}

/// One input: whole, then in pieces of 1–7 bytes, which must give the same sentences.
/// Accepted when at least one line passed its checksum.
fn check(bytes: &[u8]) -> bool {
    let (whole, counters, fixes) = read(bytes, bytes.len());
    let piece = 1 + bytes.iter().fold(0usize, |a, &b| a + b as usize) % 7;
    let (split, counters2, fixes2) = read(bytes, piece);
    assert_eq!((counters, fixes), (counters2, fixes2), "pieces of {piece}");
    assert!(whole == split, "pieces of {piece} read differently");
    let mut any = false;
    for s in whole.iter().flatten() {
        sane(s);
        let d = format!("{s:?}");
        assert!(!d.contains("NaN") && !d.contains("inf"), "{d}");
        any = true;
    }
    any
}

#[test]
#[ignore = "fuzz campaign: docs/fuzz.sh"]
fn fuzz_campaign_nmea() {
    let wanted = fuzz::inputs_wanted();
    let mut m = Mutator::new(0x0183_F022, seeds(), TOKENS, 1024);
    m.fixup = Some(fix_checksums);
    let r = fuzz::run("NMEA", wanted, &mut m, check);
    fuzz::check(&r, wanted);
}

#[test]
fn checksums_are_fixed_up() {
    let mut b = b"junk\r\n$GPHDT,274.07,T*00\r\n$GPHDT,274.07,T*".to_vec();
    fix_checksums(&mut b);
    assert_eq!(b, b"junk\r\n$GPHDT,274.07,T*03\r\n$GPHDT,274.07,T*03");
}
