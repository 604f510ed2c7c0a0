//! Fuzz campaign of the MCAP reader, with a memory ceiling: every allocation is watched by a
//! counting allocator, and none may exceed what the input's size allows (a record is bounded
//! by the file, a decompressed chunk by 1024 times its compressed size or 16 MiB), whatever
//! length a corrupt record claims.
//!
//! Seeds: small logs written by Furrow's own writer (`furrow_log::LogWriter`, as `furrow sim`
//! and the logger write them), zstd and plain, several chunks, with a config metadata record;
//! each also with its CRCs zeroed (MCAP's "not computed"), so mutations get past the CRC
//! checks to the records and messages, and cut short (a crash mid-write). Ignored in CI;
//! `docs/fuzz.sh` runs it.

use furrow_analysis::read::{read_from, ReadOptions};
use furrow_control::fuzz::{self, Mutator};
use furrow_control::msg::{CommandMsg, GpsFixMsg, PoseMsg};
use furrow_log::LogWriter;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::path::Path;
use std::rc::Rc;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// The system allocator, remembering the largest single allocation since the last reset.
struct Watch;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Watch {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LARGEST.fetch_max(l.size(), Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        LARGEST.fetch_max(l.size(), Relaxed);
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LARGEST.fetch_max(new, Relaxed);
        unsafe { System.realloc(p, l, new) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Watch = Watch;

/// The reader's bounds, as documented in `analysis/src/read`: a decompressed chunk may reach
/// 16 MiB or 1024 times the input, a record the input's size; 64 KiB for the rest.
fn ceiling(input_len: usize) -> usize {
    (16usize << 20).max(1024 * input_len) + (64 << 10)
}

const CONFIG: &str = "[robot]\nname = \"fuzz\"\ntrack_width_m = 0.6\nwheel_radius_m = 0.2\n";

/// An in-memory file the writer can own while the test keeps a handle.
#[derive(Clone, Default)]
struct Shared(Rc<RefCell<Cursor<Vec<u8>>>>);

impl Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(b)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(to)
    }
}

/// A log of `messages` steps on three channels, a chunk every two steps.
fn log(compress: bool, messages: u64) -> Vec<u8> {
    let file = Shared::default();
    let mut w = LogWriter::new(file.clone(), compress).unwrap();
    w.metadata(
        "furrow.config",
        BTreeMap::from([("config.toml".to_string(), CONFIG.to_string())]),
    )
    .unwrap();
    let mut pose = w.channel::<PoseMsg>("/pose").unwrap();
    let mut cmd = w.channel::<CommandMsg>("/command").unwrap();
    let mut gps = w.channel::<GpsFixMsg>("/gps").unwrap();
    for k in 0..messages {
        let t = 1_777_593_600_000_000_000 + k * 10_000_000;
        let p = PoseMsg {
            seq: k,
            valid_ns: t,
            x: 7.0 * (k as f64 * 0.1).cos(),
            y: 7.0 * (k as f64 * 0.1).sin(),
            theta: k as f64 * 0.1,
            v: 1.0,
            source: 1,
            ..PoseMsg::default()
        };
        w.write(&mut pose, t, t, &p).unwrap();
        let c = CommandMsg {
            seq: k,
            v: 1.0,
            omega: 1.0 / 7.0,
            saturated: k % 2 == 0,
            ..CommandMsg::default()
        };
        w.write(&mut cmd, t, t, &c).unwrap();
        if k % 2 == 0 {
            w.write(&mut gps, t, t, &GpsFixMsg::default()).unwrap();
        }
        if k % 2 == 1 {
            w.flush().unwrap();
        }
    }
    w.finish().unwrap();
    let bytes = file.0.borrow().get_ref().clone();
    bytes
}

/// The log with every CRC zeroed (chunk, data end, summary), which readers take as "not
/// computed"; records are walked by their opcode and length.
fn without_crcs(mut b: Vec<u8>) -> Vec<u8> {
    let mut at = 8;
    while at + 9 <= b.len() {
        let op = b[at];
        let len = u64::from_le_bytes(b[at + 1..at + 9].try_into().unwrap()) as usize;
        let body = at + 9;
        let crc_at = match op {
            mcap::records::op::CHUNK => Some(body + 24),
            mcap::records::op::DATA_END => Some(body),
            mcap::records::op::FOOTER => Some(body + 16),
            _ => None,
        };
        if let Some(c) = crc_at.filter(|c| c + 4 <= b.len()) {
            b[c..c + 4].fill(0);
        }
        at = body + len;
    }
    b
}

fn seeds() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for compress in [true, false] {
        for n in [1, 4] {
            let l = log(compress, n);
            let z = without_crcs(l.clone());
            // Cut inside the last chunk: what a crash leaves.
            out.push(l[..l.len() * 2 / 3].to_vec());
            out.push(z[..z.len() * 2 / 3].to_vec());
            out.push(l);
            out.push(z);
        }
    }
    out
}

const TOKENS: &[&[u8]] = &[
    b"\x89MCAP0\r\n",
    b"zstd",
    b"protobuf",
    b"furrow.PoseMsg",
    b"/pose",
    b"\xff\xff\xff\xff\xff\xff\xff\xff\x01",
    b"\x80\x80\x80\x80\x80\x80\x80\x80\x80\x80\x01",
];

const NAME: &str = "fuzz.mcap";

/// Reads one input; asserts its allocations stayed under the ceiling and an error names the
/// file.
fn read(bytes: &[u8]) -> bool {
    LARGEST.store(0, Relaxed);
    let got = read_from(
        &mut &bytes[..],
        bytes.len() as u64,
        Path::new(NAME),
        &ReadOptions::default(),
    );
    let largest = LARGEST.load(Relaxed);
    assert!(
        largest <= ceiling(bytes.len()),
        "allocated {largest} bytes at once for a {}-byte input",
        bytes.len()
    );
    PEAK.fetch_max(largest, Relaxed);
    match got {
        Ok(log) => {
            if let Some(t) = &log.truncation {
                assert!(t.messages == log.messages && t.messages > 0, "{t:?}");
            }
            true
        }
        Err(e) => {
            assert!(e.to_string().contains(NAME), "{e}");
            false
        }
    }
}

/// Largest single allocation of the campaign.
static PEAK: AtomicUsize = AtomicUsize::new(0);

#[test]
fn seeds_are_read() {
    for s in seeds() {
        assert!(read(&s));
    }
}

#[test]
#[ignore = "fuzz campaign: docs/fuzz.sh"]
fn fuzz_campaign_mcap() {
    let wanted = fuzz::inputs_wanted();
    let seeds = seeds();
    let longest = seeds.iter().map(Vec::len).max().unwrap_or(0);
    let mut m = Mutator::new(0x3CA9_0001, seeds, TOKENS, 2 * longest);
    let r = fuzz::run("MCAP reader", wanted, &mut m, read);
    println!(
        "fuzz MCAP reader: largest allocation {} KiB (ceiling {} KiB for the longest input)",
        PEAK.load(Relaxed) >> 10,
        ceiling(2 * longest) >> 10
    );
    fuzz::check(&r, wanted);
}
