//! Fuzz campaigns for the parsers of outside input, shared by the crates that own them.
//!
//! A [`Campaign`] mutates real seeds (captures, configs, logs) or draws random bytes, counts
//! *distinct* inputs by a 128-bit hash (two keyed SipHashes) until it has the number asked
//! for, and runs each through the parser inside `catch_unwind`. A panic, including a failed
//! invariant assertion in the callback, is counted and its first input kept; the caller
//! asserts there were none. Built only with the `fuzz` feature (tests and the campaigns).

use crate::rng::Rng;
use std::collections::HashSet;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

/// Distinct inputs per campaign: `FURROW_FUZZ_INPUTS`, else one million.
pub fn inputs_wanted() -> usize {
    std::env::var("FURROW_FUZZ_INPUTS")
        .ok()
        .and_then(|s| s.replace('_', "").parse().ok())
        .unwrap_or(1_000_000)
}

/// Byte strings the grammars give meaning to, spliced in by [`Mutator`].
pub const COMMON_TOKENS: &[&[u8]] = &[
    b",",
    b"*",
    b"$",
    b"!",
    b"\n",
    b"\r\n",
    b"\r",
    b" ",
    b".",
    b"-",
    b"+",
    b"=",
    b"\"",
    b"[",
    b"]",
    b"{",
    b"}",
    b"#",
    b"'",
    b"\0",
    b"\xff",
    b"\xc3\xa9",
    b"0",
    b"-0",
    b"nan",
    b"NaN",
    b"inf",
    b"-inf",
    b"1e308",
    b"1e-320",
    b"-1e309",
    b"18446744073709551616",
    b"9223372036854775807",
    b"-9223372036854775808",
    b"4294967295",
    b"255",
    b"256",
    b"99999999999999999999",
    b"0.000000000000000000001",
    b"00",
    b"*00",
    b"*FF",
    b"*ZZ",
];

/// Little-endian integers that, read as lengths or counts, are at the edges.
const EDGE_INTS: &[u64] = &[
    0,
    1,
    0x7F,
    0x80,
    0xFF,
    0xFFFF,
    0x7FFF_FFFF,
    0xFFFF_FFFF,
    0x1_0000_0000,
    0x7FFF_FFFF_FFFF_FFFF,
    u64::MAX,
];

/// Stacked mutations of seeds, or random bytes, from one [`Rng`].
pub struct Mutator {
    rng: Rng,
    seeds: Vec<Vec<u8>>,
    tokens: Vec<Vec<u8>>,
    /// Longest input produced.
    pub max_len: usize,
    /// Applied to every other mutated input, e.g. to recompute a checksum the mutations broke,
    /// so that they reach the parser behind it.
    pub fixup: Option<fn(&mut Vec<u8>)>,
}

impl Mutator {
    /// A mutator of `seeds` (at least one) that also splices `tokens` and [`COMMON_TOKENS`].
    pub fn new(seed: u64, seeds: Vec<Vec<u8>>, tokens: &[&[u8]], max_len: usize) -> Self {
        assert!(!seeds.is_empty(), "a campaign needs seeds");
        let tokens = COMMON_TOKENS
            .iter()
            .chain(tokens)
            .map(|t| t.to_vec())
            .collect();
        Mutator {
            rng: Rng::new(seed),
            seeds,
            tokens,
            max_len,
            fixup: None,
        }
    }

    /// A number below `n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.rng.next_u64() % n as u64) as usize
    }

    /// The next input, in `out`: one time in sixteen random bytes, else a seed with one to
    /// eight mutations.
    pub fn next_input(&mut self, out: &mut Vec<u8>) {
        out.clear();
        if self.below(16) == 0 {
            let n = self.below(self.max_len.min(256) + 1);
            out.extend((0..n).map(|_| self.rng.next_u64() as u8));
            return;
        }
        let s = self.below(self.seeds.len());
        out.extend_from_slice(&self.seeds[s]);
        for _ in 0..1 + self.below(8) {
            self.mutate(out);
        }
        out.truncate(self.max_len);
        if let Some(f) = self.fixup.filter(|_| self.below(2) == 0) {
            f(out);
            out.truncate(self.max_len);
        }
    }

    fn mutate(&mut self, b: &mut Vec<u8>) {
        let len = b.len();
        let at = self.below(len + 1);
        let span = 1 + self.below(16.min(len - at + 1));
        let end = (at + span).min(len);
        match self.below(12) {
            0 if at < len => b[at] ^= 1 << self.below(8),
            1 if at < len => b[at] = self.rng.next_u64() as u8,
            2 => b.insert(at, self.rng.next_u64() as u8),
            3 => {
                b.drain(at..end);
            }
            4 => b.truncate(at),
            5 => {
                let t = self.below(self.tokens.len());
                let tok = self.tokens[t].clone();
                b.splice(at..at, tok);
            }
            6 => {
                // Replace a run with a token: a number by `nan`, a separator by `*`.
                let t = self.below(self.tokens.len());
                let tok = self.tokens[t].clone();
                b.splice(at..end, tok);
            }
            7 => {
                let copy = b[at..end].to_vec();
                let to = self.below(len + 1);
                b.splice(to..to, copy);
            }
            8 => {
                // Splice: this input's head, another seed's tail.
                let o = self.below(self.seeds.len());
                let from = self.below(self.seeds[o].len() + 1);
                b.truncate(at);
                b.extend_from_slice(&self.seeds[o][from..]);
            }
            9 if len >= at + 4 => {
                let v = EDGE_INTS[self.below(EDGE_INTS.len())];
                let w = if self.below(2) == 0 { 4 } else { 8 }.min(len - at);
                b[at..at + w].copy_from_slice(&v.to_le_bytes()[..w]);
            }
            10 if at < len => {
                // An arithmetic nudge of a byte (a digit, a length's low byte).
                let d = self.below(35) as u8;
                b[at] = b[at].wrapping_add(d).wrapping_sub(17);
            }
            _ => {
                let n = 1 + self.below(4);
                for _ in 0..n {
                    b.insert(at, self.rng.next_u64() as u8);
                }
            }
        }
    }
}

/// A 128-bit hash of `bytes`: two SipHashes under different prefixes.
fn hash128(bytes: &[u8]) -> u128 {
    let half = |key: u64| {
        let mut h = DefaultHasher::new();
        key.hash(&mut h);
        bytes.hash(&mut h);
        h.finish()
    };
    (u128::from(half(0x9E37_79B9_7F4A_7C15)) << 64) | u128::from(half(0xC2B2_AE3D_27D4_EB4F))
}

/// What one campaign saw.
#[derive(Debug, Clone, Default)]
pub struct Report {
    pub parser: String,
    pub distinct: u64,
    /// Inputs generated that had been tried already (not run again).
    pub repeats: u64,
    pub panics: u64,
    pub rejected: u64,
    pub accepted: u64,
    pub seconds: f64,
    /// The first input that panicked, in hex, with the panic message.
    pub first_panic: Option<String>,
}

impl Report {
    /// The line `docs/fuzz.sh` prints.
    pub fn line(&self) -> String {
        format!(
            "fuzz {}: {} distinct inputs, {} panics, {} rejected, {} accepted, {:.1} s",
            self.parser, self.distinct, self.panics, self.rejected, self.accepted, self.seconds
        )
    }
}

/// Runs `parse` on `wanted` distinct inputs from `mutator`. `parse` returns whether the input
/// was accepted; it may assert invariants, a failure counts as a panic.
pub fn run(
    parser: &str,
    wanted: usize,
    mutator: &mut Mutator,
    mut parse: impl FnMut(&[u8]) -> bool,
) -> Report {
    let mut seen: HashSet<u128> = HashSet::with_capacity(wanted);
    let mut r = Report {
        parser: parser.to_string(),
        ..Report::default()
    };
    let last_message = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    let hook = std::panic::take_hook();
    let msg = last_message.clone();
    // Quiet: a million panic messages would drown the report; the first is kept.
    std::panic::set_hook(Box::new(move |info| {
        if let Ok(mut m) = msg.lock() {
            *m = info.to_string();
        }
    }));
    let start = Instant::now();
    let mut input = Vec::with_capacity(mutator.max_len);
    // Ends even if the mutator runs out of new inputs.
    let mut attempts = 0usize;
    while seen.len() < wanted && attempts < wanted.saturating_mul(50) {
        attempts += 1;
        mutator.next_input(&mut input);
        if !seen.insert(hash128(&input)) {
            r.repeats += 1;
            continue;
        }
        match catch_unwind(AssertUnwindSafe(|| parse(&input))) {
            Ok(true) => r.accepted += 1,
            Ok(false) => r.rejected += 1,
            Err(_) => {
                r.panics += 1;
                if r.first_panic.is_none() {
                    let m = last_message.lock().map(|m| m.clone()).unwrap_or_default();
                    r.first_panic = Some(format!("{m}\ninput: {}", hex(&input)));
                }
            }
        }
    }
    std::panic::set_hook(hook);
    r.distinct = seen.len() as u64;
    r.seconds = start.elapsed().as_secs_f64();
    r
}

/// Prints the report line (and the first panic) and asserts the campaign was complete and
/// clean.
pub fn check(r: &Report, wanted: usize) {
    println!("{}", r.line());
    if let Some(p) = &r.first_panic {
        println!("first panic: {p}");
    }
    assert_eq!(r.panics, 0, "{}", r.line());
    assert_eq!(
        r.distinct,
        wanted as u64,
        "too few distinct inputs: {}",
        r.line()
    );
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_distinct_inputs_and_catches_panics() {
        let mut m = Mutator::new(1, vec![b"a,b*1".to_vec()], &[], 64);
        let r = run("toy", 2000, &mut m, |b| {
            assert!(b.len() != 3, "three bytes");
            b.first() == Some(&b'a')
        });
        assert_eq!(r.distinct, 2000);
        assert_eq!(r.panics + r.rejected + r.accepted, 2000);
        assert!(r.panics > 0 && r.accepted > 0 && r.rejected > 0, "{r:?}");
        let p = r.first_panic.unwrap();
        assert!(p.contains("three bytes"), "{p}");
    }
}
