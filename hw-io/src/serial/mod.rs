//! Device transports: serial ports, TCP and UDP streams, reopened when they fail.
//!
//! - [`Link`]: a byte link over a [`Connector`] ([`SerialConnector`] over the `serialport`
//!   crate, [`TcpConnector`], [`UdpConnector`]) that opens lazily, closes on any I/O error
//!   (USB unplugged: `EIO`/hang-up), and reopens with exponential [`Backoff`]; every event is
//!   counted in [`LinkCounters`].
//! - [`LineSplitter`] / [`LineLink`]: text lines of printable ASCII (motor-controller replies),
//!   with over-long and garbage lines dropped and counted.
//! - [`NmeaInput`]: a link feeding the NMEA [`crate::nmea::Reader`].
//!
//! Nothing a device sends can make these panic, and no call blocks longer than its timeout.
//!
//! ```no_run
//! use furrow_hw_io::serial::{Backoff, NmeaInput, SerialConnector};
//! use std::time::Duration;
//! let mut gps = NmeaInput::new(SerialConnector { path: "/dev/ttyACM0".into(), baud: 115_200 },
//!                              Backoff::default());
//! gps.poll(Duration::from_millis(100), |sentence| println!("{sentence:?}"));
//! println!("{:?}", gps.link_status().counters);
//! ```

pub mod backoff;
pub mod connectors;
pub mod lines;
pub mod link;

pub use backoff::Backoff;
pub use connectors::{SerialConnector, TcpConnector, UdpConnector};
pub use lines::{LineCounters, LineSplitter, TextLine, MAX_TEXT_LINE};
pub use link::{Connector, Link, LinkCounters, LinkStatus, ReadOutcome};

use crate::error::Error;
use crate::nmea::{Reader, Sentence};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Lines kept when read ahead of the caller; older ones are dropped (and counted).
pub const LINE_QUEUE: usize = 32;

/// A [`Link`] read and written as text lines.
pub struct LineLink<C: Connector> {
    link: Link<C>,
    splitter: LineSplitter,
    queue: VecDeque<TextLine>,
    dropped: u64,
    was_up: bool,
}

impl<C: Connector> LineLink<C> {
    /// Lines over `connector`, reopened with `backoff`.
    pub fn new(connector: C, backoff: Backoff) -> Self {
        LineLink {
            link: Link::new(connector, backoff),
            splitter: LineSplitter::new(),
            queue: VecDeque::with_capacity(LINE_QUEUE),
            dropped: 0,
            was_up: false,
        }
    }

    /// Reads once (`timeout: None`: only what has already arrived) and queues the lines.
    fn pump(&mut self, timeout: Option<Duration>) -> ReadOutcome {
        let mut buf = [0u8; 256];
        let r = match timeout {
            Some(t) => self.link.read(&mut buf, t),
            None => self.link.read_available(&mut buf),
        };
        let up = self.link.is_up();
        if up && !self.was_up {
            // A new connection: a partial line belongs to the old one.
            self.splitter.reset_line();
        }
        self.was_up = up;
        if let ReadOutcome::Data(n) = r {
            let (queue, dropped) = (&mut self.queue, &mut self.dropped);
            self.splitter.push(&buf[..n], |l| {
                if queue.len() == LINE_QUEUE {
                    queue.pop_front();
                    *dropped += 1;
                }
                queue.push_back(*l);
            });
        }
        r
    }

    /// The next line, waiting at most `timeout`. `None` on timeout or while the device is down.
    pub fn read_line(&mut self, timeout: Duration) -> Option<TextLine> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(l) = self.queue.pop_front() {
                return Some(l);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return None;
            }
            if self.pump(Some(left)) == ReadOutcome::Down {
                return None;
            }
        }
    }

    /// Discards queued lines and whatever the device has already sent (a late reply to an
    /// earlier request), waiting for nothing. Returns how many lines were discarded.
    pub fn discard_input(&mut self) -> usize {
        let mut n = self.queue.len();
        self.queue.clear();
        while self.link.is_up() {
            match self.pump(None) {
                ReadOutcome::Data(_) => {
                    n += self.queue.len();
                    self.queue.clear();
                }
                _ => break,
            }
        }
        n
    }

    /// Writes `bytes` (one or more complete lines).
    pub fn write(&mut self, bytes: &[u8]) -> Result<(), Error> {
        self.link.write(bytes)
    }

    /// The byte link's state and counters.
    pub fn link_status(&self) -> LinkStatus {
        self.link.status()
    }

    /// Whether the device is open, and the link's counters, without copying the last error.
    pub fn link_state(&self) -> (bool, LinkCounters) {
        (self.link.is_up(), self.link.counters())
    }

    /// Line counters.
    pub fn line_counters(&self) -> LineCounters {
        *self.splitter.counters()
    }

    /// Lines dropped because more than [`LINE_QUEUE`] arrived unread.
    pub fn dropped_lines(&self) -> u64 {
        self.dropped
    }

    /// The underlying link.
    pub fn link_mut(&mut self) -> &mut Link<C> {
        &mut self.link
    }
}

/// NMEA sentences from a serial port, a TCP stream or UDP datagrams.
pub struct NmeaInput<C: Connector> {
    link: Link<C>,
    reader: Reader,
}

impl<C: Connector> NmeaInput<C> {
    /// An input over `connector`, reopened with `backoff`.
    pub fn new(connector: C, backoff: Backoff) -> Self {
        NmeaInput {
            link: Link::new(connector, backoff),
            reader: Reader::new(),
        }
    }

    /// Reads for at most `timeout` (one read: returns as soon as bytes arrive) and calls
    /// `on_sentence` for every sentence parsed. Returns how many were parsed; rejected lines
    /// are counted in [`NmeaInput::nmea_counters`].
    pub fn poll(&mut self, timeout: Duration, mut on_sentence: impl FnMut(Sentence)) -> usize {
        let mut buf = [0u8; 512];
        let mut n = 0;
        if let ReadOutcome::Data(len) = self.link.read(&mut buf, timeout) {
            for item in self.reader.push(&buf[..len]).flatten() {
                n += 1;
                on_sentence(item);
            }
        }
        n
    }

    /// Opens the device now if it is closed and an attempt is due; whether it is open.
    /// (Opening flushes what the kernel buffered, so a caller that must not miss the first
    /// sentence opens before the sender starts.)
    pub fn ensure_open(&mut self) -> bool {
        self.link.ensure_open()
    }

    /// Line outcomes (accepted, bad checksum, too long, …).
    pub fn nmea_counters(&self) -> crate::nmea::Counters {
        *self.reader.counters()
    }

    /// Bytes the framer skipped outside sentences.
    pub fn skipped_bytes(&self) -> u64 {
        self.reader.framer().skipped_bytes()
    }

    /// The link's state and counters.
    pub fn link_status(&self) -> LinkStatus {
        self.link.status()
    }

    /// Whether the device is open, and the link's counters, without copying the last error.
    pub fn link_state(&self) -> (bool, LinkCounters) {
        (self.link.is_up(), self.link.counters())
    }
}
