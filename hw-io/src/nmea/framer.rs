//! Byte stream → NMEA 0183 lines, in a fixed buffer.
//!
//! A line starts at `$` (or `!`, the encapsulation start of AIS-style sentences) and ends at CR
//! or LF; any terminator variant (CRLF, LF, CR, LFCR, CRCRLF) works because line ends outside a
//! line are ignored. Bytes before the first start character (start-up garbage, binary protocol
//! frames) are skipped and counted in [`Framer::skipped_bytes`].
//!
//! Length limit: NMEA 0183 allows 82 characters including `$` and CRLF, i.e. 80 before the
//! terminator. Real receivers exceed it: in the gpsd captures, Trimble RTK GGA with 8-decimal
//! minutes is 89, u-blox high-precision NMEA 85 and Unicore UM621 103 characters. [`MAX_LINE`]
//! is therefore 128 characters before the terminator (130 with CRLF): every navigation sentence
//! seen fits with margin, while a line that lost its terminator is still dropped after about
//! one sentence's length. Longer lines (e.g. MediaTek `$PMTKCHN` at 201, Quectel `$PGLOR`
//! status at 131) are dropped as [`Error::TooLong`]; the bytes up to the next line end
//! are skipped, unless a new `$`/`!` comes first, which starts the next line.
//!
//! A `$` or `!` inside a line, or a byte outside printable ASCII (0x20–0x7E), abandons the line
//! as [`Error::Interrupted`] (a receiver that restarts mid-sentence, or a binary message
//! interleaved); a start character then begins the next line at once.

use super::sentence::Error;

/// Longest line accepted, from the start character to the last checksum digit (terminator
/// excluded). See the module documentation for why 128, not NMEA's 80.
pub const MAX_LINE: usize = 128;

/// One complete line, `$` (or `!`) to the last character before CR/LF, copied out of the
/// framer (fixed size, no allocation).
#[derive(Clone, Copy)]
pub struct Line {
    buf: [u8; MAX_LINE],
    len: u8,
}

impl Line {
    /// The line's bytes, without terminator.
    pub fn as_bytes(&self) -> &[u8] {
        &self.buf[..self.len as usize]
    }
}

impl core::fmt::Debug for Line {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Line({:?})", String::from_utf8_lossy(self.as_bytes()))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum State {
    /// Between lines: skipping until a start character.
    #[default]
    Idle,
    /// Inside a line of `len` bytes.
    InLine,
    /// Inside a line that has already been reported too long: skipping to its end.
    Overflow,
}

/// The line framer. Feed it with [`Framer::push`].
///
/// ```
/// use furrow_hw_io::nmea::Framer;
///
/// let mut framer = Framer::new();
/// assert_eq!(framer.push(b"junk$GPHDT,27").count(), 0);
/// let lines: Vec<_> = framer.push(b"4.07,T*03\r\n$GP").collect();
/// assert_eq!(lines[0].as_ref().unwrap().as_bytes(), b"$GPHDT,274.07,T*03");
/// assert_eq!(framer.skipped_bytes(), 4);
/// ```
#[derive(Debug, Clone)]
pub struct Framer {
    buf: [u8; MAX_LINE],
    len: usize,
    state: State,
    skipped: u64,
    started: u64,
    finished: u64,
    unread: u64,
}

impl Default for Framer {
    fn default() -> Self {
        Framer {
            buf: [0; MAX_LINE],
            len: 0,
            state: State::Idle,
            skipped: 0,
            started: 0,
            finished: 0,
            unread: 0,
        }
    }
}

impl Framer {
    /// A framer waiting for the first start character.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds `bytes`; the returned iterator yields each line they complete, or the reason a line
    /// was dropped. Iterate it to the end: if it is dropped early the remaining bytes are still
    /// framed (state stays consistent), but their lines are only counted, in
    /// [`Framer::unread`].
    pub fn push<'a>(&'a mut self, bytes: &'a [u8]) -> Frames<'a> {
        Frames {
            framer: self,
            bytes,
            pos: 0,
        }
    }

    /// Bytes skipped outside lines (start-up garbage, binary frames, the tail of over-long
    /// lines), not counting CR/LF.
    pub fn skipped_bytes(&self) -> u64 {
        self.skipped
    }

    /// Lines begun (start characters seen).
    pub fn lines_started(&self) -> u64 {
        self.started
    }

    /// Items produced (lines and drop reasons), read or not. Equals `lines_started()` minus
    /// one while a line is in progress ([`Framer::in_line`]).
    pub fn items_produced(&self) -> u64 {
        self.finished
    }

    /// Items produced while no one was iterating (see [`Framer::push`]).
    pub fn unread(&self) -> u64 {
        self.unread
    }

    /// Whether a line has been begun and not yet finished or dropped.
    pub fn in_line(&self) -> bool {
        self.state == State::InLine
    }

    fn start(&mut self, b: u8) {
        self.buf[0] = b;
        self.len = 1;
        self.state = State::InLine;
        self.started += 1;
    }

    /// Advances over one byte; returns an item when the byte completes or drops a line.
    #[inline]
    fn step(&mut self, b: u8) -> Option<Result<Line, Error>> {
        let is_start = b == b'$' || b == b'!';
        let is_end = b == b'\r' || b == b'\n';
        match self.state {
            State::Idle | State::Overflow => {
                if is_start {
                    self.start(b);
                } else {
                    if !is_end {
                        self.skipped += 1;
                    } else {
                        self.state = State::Idle;
                    }
                }
                None
            }
            State::InLine => {
                if is_end {
                    self.state = State::Idle;
                    let mut line = Line {
                        buf: [0; MAX_LINE],
                        len: self.len as u8,
                    };
                    line.buf[..self.len].copy_from_slice(&self.buf[..self.len]);
                    Some(Ok(line))
                } else if is_start || !(0x20..=0x7e).contains(&b) {
                    let len = self.len;
                    if is_start {
                        self.start(b);
                    } else {
                        self.state = State::Idle;
                        self.skipped += 1;
                    }
                    Some(Err(Error::Interrupted { len }))
                } else if self.len == MAX_LINE {
                    self.state = State::Overflow;
                    self.skipped += 1;
                    Some(Err(Error::TooLong { limit: MAX_LINE }))
                } else {
                    self.buf[self.len] = b;
                    self.len += 1;
                    None
                }
            }
        }
    }
}

/// Iterator returned by [`Framer::push`].
#[derive(Debug)]
pub struct Frames<'a> {
    framer: &'a mut Framer,
    bytes: &'a [u8],
    pos: usize,
}

impl Iterator for Frames<'_> {
    type Item = Result<Line, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some(&b) = self.bytes.get(self.pos) {
            self.pos += 1;
            if let Some(item) = self.framer.step(b) {
                self.framer.finished += 1;
                return Some(item);
            }
        }
        None
    }
}

impl Drop for Frames<'_> {
    fn drop(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            self.pos += 1;
            if self.framer.step(b).is_some() {
                self.framer.finished += 1;
                self.framer.unread += 1;
            }
        }
    }
}
