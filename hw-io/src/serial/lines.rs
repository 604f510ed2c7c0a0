//! Splitting a byte stream into text lines, in a fixed buffer, robust to garbage.

/// Longest line kept (bytes, terminator excluded). Motor-controller replies are a few dozen
/// characters; anything longer is noise or a lost terminator.
pub const MAX_TEXT_LINE: usize = 128;

/// One line of printable ASCII, without its terminator, in a fixed buffer (no allocation).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct TextLine {
    buf: [u8; MAX_TEXT_LINE],
    len: u8,
}

impl TextLine {
    /// The line's bytes (printable ASCII, `0x20..=0x7e`).
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len as usize]
    }

    /// The line as text (always valid: printable ASCII only).
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(self.as_bytes()).unwrap_or("")
    }
}

impl core::fmt::Debug for TextLine {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "TextLine({:?})", self.as_str())
    }
}

/// What [`LineSplitter`] did with every line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LineCounters {
    /// Lines delivered.
    pub lines: u64,
    /// Lines longer than [`MAX_TEXT_LINE`], dropped whole.
    pub too_long: u64,
    /// Lines with a byte outside printable ASCII (other than the CR before LF), dropped.
    pub garbage: u64,
    /// Empty lines (e.g. a bare CR LF), skipped.
    pub empty: u64,
}

/// Cuts bytes, read in arbitrary chunks, into lines ending in LF (a CR before it is removed).
///
/// A line is delivered only if it is printable ASCII and at most [`MAX_TEXT_LINE`] bytes;
/// otherwise it is dropped and counted. Never panics, never allocates.
///
/// ```
/// use furrow_hw_io::serial::LineSplitter;
/// let mut s = LineSplitter::new();
/// let mut got = Vec::new();
/// s.push(b"\xff\x00junk\r\n0.5 1.2", |l| got.push(l.as_str().to_string()));
/// s.push(b"5\r\n", |l| got.push(l.as_str().to_string()));
/// assert_eq!(got, ["0.5 1.25"]);
/// assert_eq!(s.counters().garbage, 1);
/// ```
#[derive(Debug, Clone)]
pub struct LineSplitter {
    line: TextLine,
    overflow: bool,
    dirty: bool,
    counters: LineCounters,
}

impl Default for LineSplitter {
    fn default() -> Self {
        Self::new()
    }
}

impl LineSplitter {
    /// An empty splitter.
    pub fn new() -> Self {
        LineSplitter {
            line: TextLine {
                buf: [0; MAX_TEXT_LINE],
                len: 0,
            },
            overflow: false,
            dirty: false,
            counters: LineCounters::default(),
        }
    }

    /// Feeds `bytes`; calls `on_line` for every complete good line.
    pub fn push(&mut self, bytes: &[u8], mut on_line: impl FnMut(&TextLine)) {
        for &b in bytes {
            if b == b'\n' {
                self.finish(&mut on_line);
                continue;
            }
            if self.overflow {
                continue;
            }
            if !(0x20..=0x7e).contains(&b) && b != b'\r' {
                self.dirty = true;
            }
            let len = self.line.len as usize;
            if len == MAX_TEXT_LINE {
                self.overflow = true;
                continue;
            }
            self.line.buf[len] = b;
            self.line.len += 1;
        }
    }

    fn finish(&mut self, on_line: &mut impl FnMut(&TextLine)) {
        let mut len = self.line.len as usize;
        if len > 0 && self.line.buf[len - 1] == b'\r' {
            len -= 1;
            self.line.len -= 1;
        }
        // A CR inside the line (not just before LF) is garbage too.
        let inner_cr = self.line.buf[..len].contains(&b'\r');
        if self.overflow {
            self.counters.too_long += 1;
        } else if self.dirty || inner_cr {
            self.counters.garbage += 1;
        } else if len == 0 {
            self.counters.empty += 1;
        } else {
            self.counters.lines += 1;
            on_line(&self.line);
        }
        self.line.len = 0;
        self.overflow = false;
        self.dirty = false;
    }

    /// Drops a partial line (after a reconnect: its start belongs to the old connection).
    pub fn reset_line(&mut self) {
        self.line.len = 0;
        self.overflow = false;
        self.dirty = false;
    }

    /// Counts so far.
    pub fn counters(&self) -> &LineCounters {
        &self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(chunks: &[&[u8]]) -> (Vec<String>, LineCounters) {
        let mut s = LineSplitter::new();
        let mut out = Vec::new();
        for c in chunks {
            s.push(c, |l| out.push(l.as_str().to_string()));
        }
        (out, *s.counters())
    }

    #[test]
    fn byte_by_byte_equals_whole() {
        let text = b"a b\r\n\r\nccc\nd\r\r\n";
        let (whole, cw) = lines(&[text]);
        let singles: Vec<&[u8]> = text.chunks(1).collect();
        let (split, cs) = lines(&singles);
        assert_eq!(whole, ["a b", "ccc"]);
        assert_eq!(whole, split);
        assert_eq!(cw, cs);
        // "d\r\r": the last CR is stripped, the inner one makes the line garbage.
        assert_eq!(cw.garbage, 1);
        assert_eq!(cw.empty, 1);
    }

    #[test]
    fn too_long_dropped_and_next_line_kept() {
        let long = vec![b'x'; MAX_TEXT_LINE + 1];
        let (out, c) = lines(&[&long, b"\nok\n"]);
        assert_eq!(out, ["ok"]);
        assert_eq!(c.too_long, 1);
        // Exactly MAX_TEXT_LINE is still fine.
        let exact = vec![b'y'; MAX_TEXT_LINE];
        let (out, c) = lines(&[&exact, b"\n"]);
        assert_eq!(out.len(), 1);
        assert_eq!(c.too_long, 0);
    }
}

#[cfg(test)]
mod props {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 5_000, ..ProptestConfig::default() })]
        /// Any bytes, cut anywhere: no panic, every delivered line is printable ASCII within
        /// the limit, and the cut does not change what is delivered.
        #[test]
        fn any_bytes_any_cut(bytes in proptest::collection::vec(any::<u8>(), 0..600),
                             cut in 0usize..600) {
            let mut whole = Vec::new();
            let mut s = LineSplitter::new();
            s.push(&bytes, |l| whole.push(l.as_bytes().to_vec()));
            let mut split = Vec::new();
            let mut t = LineSplitter::new();
            let c = cut.min(bytes.len());
            t.push(&bytes[..c], |l| split.push(l.as_bytes().to_vec()));
            t.push(&bytes[c..], |l| split.push(l.as_bytes().to_vec()));
            prop_assert_eq!(&whole, &split);
            prop_assert_eq!(s.counters(), t.counters());
            for l in &whole {
                prop_assert!(!l.is_empty() && l.len() <= MAX_TEXT_LINE);
                prop_assert!(l.iter().all(|b| (0x20..=0x7e).contains(b)));
            }
        }
    }
}
