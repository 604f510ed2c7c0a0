//! Fuzz campaign of the ODrive replies (and requests, the emulator's input) as they arrive:
//! bytes through the serial [`LineSplitter`], then every line through the reply parsers, with
//! and without required checksums, and the request parser. Seeded from a session of the driver's
//! requests with the emulated device's replies, with and without checksums. Ignored in CI;
//! `docs/fuzz.sh` runs it.

use super::protocol::*;
use crate::emulator::odrive_device::OdriveDevice;
use crate::serial::LineSplitter;
use furrow_control::fuzz::{self, Mutator};

const TOKENS: &[&[u8]] = &[
    b"invalid property",
    b"unknown command",
    b"invalid command format",
    b"*0",
    b"*255",
    b"*256",
    b"*-1",
    b" ; ",
    b"\t",
    b"1e-7",
    b"0x1F",
    b"axis0.",
    b"requested_state",
];

/// The requests the driver sends, the emulator's replies to each, one to three lines a seed.
fn seeds() -> Vec<Vec<u8>> {
    let p = |s| Property::new(s).unwrap();
    let reqs = [
        Request::ClearErrors,
        Request::Read(p("vbus_voltage")),
        Request::Read(p("axis0.error")),
        Request::Read(p("axis1.current_state")),
        Request::Write(p("axis0.config.watchdog_timeout"), 0.5),
        Request::Write(p("axis0.config.enable_watchdog"), 1.0),
        Request::Write(p("axis0.requested_state"), 8.0),
        Request::Write(p("axis1.requested_state"), 8.0),
        Request::Velocity {
            axis: 0,
            turns_per_s: 2.75,
            torque_ff: 0.0,
        },
        Request::Velocity {
            axis: 1,
            turns_per_s: -2.75,
            torque_ff: 0.125,
        },
        Request::Feedback { axis: 0 },
        Request::Feedback { axis: 1 },
        Request::FeedWatchdog { axis: 0 },
        Request::Read(p("axis7.nothing")),
    ];
    let mut dev = OdriveDevice::new();
    let mut lines: Vec<String> = Vec::new();
    for (i, cs) in [false, true].into_iter().enumerate() {
        for (k, r) in reqs.iter().enumerate() {
            let mut req = String::new();
            r.encode(cs, &mut req);
            lines.push(req.clone());
            let mut reply = String::new();
            let t = (i * reqs.len() + k) as f64 * 0.01;
            dev.handle(req.trim_end(), t, |a| (12.5 + a as f64, -0.25), &mut reply);
            lines.extend(reply.split_inclusive('\n').map(str::to_string));
        }
    }
    (0..lines.len())
        .map(|i| {
            lines[i..(i + 1 + i % 3).min(lines.len())]
                .concat()
                .into_bytes()
        })
        .collect()
}

/// XOR checksums the mutations broke, recomputed (decimal, after the last `*` of each line).
fn fix_checksums(b: &mut Vec<u8>) {
    let mut out = Vec::with_capacity(b.len() + 8);
    for line in b.split_inclusive(|&c| c == b'\n') {
        match line.iter().rposition(|&c| c == b'*') {
            Some(star) => {
                let end =
                    line.len() - line.ends_with(b"\r\n") as usize - line.ends_with(b"\n") as usize;
                out.extend_from_slice(&line[..=star]);
                out.extend_from_slice(checksum(&line[..star]).to_string().as_bytes());
                out.extend_from_slice(&line[end.max(star + 1)..]);
            }
            None => out.extend_from_slice(line),
        }
    }
    *b = out;
}

/// One input; accepted when a line parsed as a reply or a request.
fn check(bytes: &[u8]) -> bool {
    let mut ok = false;
    let mut each = |line: &str| {
        for cs in [false, true] {
            if let Ok(f) = parse_feedback(line, cs) {
                assert!(f.pos_turns.is_finite() && f.vel_turns_per_s.is_finite());
                ok = true;
            }
            if let Ok(v) = parse_value(line, cs) {
                assert!(v.is_finite());
                ok = true;
            }
        }
        if let Ok((r, cs)) = Request::parse(line) {
            // What the emulator understood, it can write back and read again.
            let mut again = String::new();
            r.encode(cs, &mut again);
            assert!(Request::parse(again.trim_end()).is_ok(), "{again:?}");
            ok = true;
        }
    };
    let mut lines = LineSplitter::new();
    lines.push(bytes, |l| each(l.as_str()));
    let c = *lines.counters();
    let ends = bytes.iter().filter(|&&b| b == b'\n').count() as u64;
    assert_eq!(c.lines + c.garbage + c.empty + c.too_long, ends);
    // And the whole input as one line, as a parser's direct caller could pass it.
    each(&String::from_utf8_lossy(bytes));
    // The emulator's side of the same bytes.
    let mut dev = OdriveDevice::new();
    let mut reply = String::new();
    for line in String::from_utf8_lossy(bytes).lines() {
        dev.handle(line, 0.0, |_| (0.0, 0.0), &mut reply);
    }
    ok
}

#[test]
#[ignore = "fuzz campaign: docs/fuzz.sh"]
fn fuzz_campaign_odrive() {
    let wanted = fuzz::inputs_wanted();
    let mut m = Mutator::new(0x0D21_7E00, seeds(), TOKENS, 512);
    m.fixup = Some(fix_checksums);
    let r = fuzz::run("ODrive replies", wanted, &mut m, check);
    fuzz::check(&r, wanted);
}

#[test]
fn checksums_are_fixed_up() {
    let mut b = b"f 0*0\n12.5 -0.25*7\r\nunknown command\r\n".to_vec();
    fix_checksums(&mut b);
    assert_eq!(b, b"f 0*118\n12.5 -0.25*12\r\nunknown command\r\n");
}
