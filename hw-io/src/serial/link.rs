//! A byte link to a device that may disappear: opened lazily, reopened with backoff.

use super::backoff::Backoff;
use crate::error::Error;
use std::io;
use std::time::{Duration, Instant};

/// How to open a device and move bytes over it: a serial port, a TCP stream, a UDP socket.
pub trait Connector {
    /// An open connection.
    type Conn;
    /// Opens the device.
    fn connect(&mut self) -> io::Result<Self::Conn>;
    /// Reads what is available, waiting at most `timeout` (> 0). `Ok(0)` means "nothing";
    /// an end of stream is reported as an error of kind `UnexpectedEof`.
    fn read(
        &mut self,
        conn: &mut Self::Conn,
        buf: &mut [u8],
        timeout: Duration,
    ) -> io::Result<usize>;
    /// Writes all of `bytes`.
    fn write(&mut self, conn: &mut Self::Conn, bytes: &[u8]) -> io::Result<()>;
    /// What the device is, for messages: `serial port /dev/ttyACM0 (115200 baud)`.
    fn describe(&self) -> String;
    /// What to check when it cannot be opened.
    fn hint(&self) -> &'static str;
}

/// Result of one [`Link::read`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadOutcome {
    /// This many bytes were read into the buffer (> 0).
    Data(usize),
    /// Nothing arrived within the timeout.
    Timeout,
    /// The device is not open (unplugged, refused); a reopen is scheduled.
    Down,
}

/// Counts of everything a [`Link`] went through, for the status channel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Successful opens, the first one included.
    pub opens: u64,
    /// Successful opens after a loss of the device (`opens − 1` once it has been up).
    pub reopens: u64,
    /// Open attempts that failed.
    pub open_failures: u64,
    /// Times an open device failed (read/write error, end of stream) and was closed.
    pub disconnects: u64,
    /// Reads that returned nothing within their timeout.
    pub read_timeouts: u64,
    /// Bytes read.
    pub bytes_read: u64,
    /// Bytes written.
    pub bytes_written: u64,
    /// Writes refused because the device was down or failed.
    pub write_failures: u64,
}

/// A snapshot of a [`Link`]'s state.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkStatus {
    /// The device is open now.
    pub up: bool,
    /// Failed opens since the last success.
    pub consecutive_failures: u32,
    /// Counters since construction.
    pub counters: LinkCounters,
    /// The last error, with the device and what to check.
    pub last_error: Option<String>,
}

/// A device connection that is reopened with [`Backoff`] whenever it fails.
///
/// No call blocks longer than the timeout it is given; a device that is absent makes reads
/// return [`ReadOutcome::Down`] (after sleeping until the timeout or the next attempt,
/// whichever is first) and writes return an error naming the device, never a panic.
pub struct Link<C: Connector> {
    connector: C,
    conn: Option<C::Conn>,
    backoff: Backoff,
    failures: u32,
    next_attempt: Instant,
    ever_up: bool,
    counters: LinkCounters,
    last_error: Option<String>,
}

impl<C: Connector> Link<C> {
    /// A link that opens on first use.
    pub fn new(connector: C, backoff: Backoff) -> Self {
        Link {
            connector,
            conn: None,
            backoff,
            failures: 0,
            next_attempt: Instant::now(),
            ever_up: false,
            counters: LinkCounters::default(),
            last_error: None,
        }
    }

    /// Opens now if closed and an attempt is due. Returns whether the device is open.
    pub fn ensure_open(&mut self) -> bool {
        if self.conn.is_some() {
            return true;
        }
        if Instant::now() < self.next_attempt {
            return false;
        }
        match self.connector.connect() {
            Ok(c) => {
                self.conn = Some(c);
                self.counters.opens += 1;
                if self.ever_up {
                    self.counters.reopens += 1;
                }
                self.ever_up = true;
                self.failures = 0;
                true
            }
            Err(e) => {
                self.counters.open_failures += 1;
                self.failures = self.failures.saturating_add(1);
                let delay = self.backoff.delay(self.failures);
                self.next_attempt = Instant::now() + delay;
                self.last_error = Some(format!(
                    "cannot open {}: {e}; retrying in {} ms ({})",
                    self.connector.describe(),
                    delay.as_millis(),
                    self.connector.hint()
                ));
                false
            }
        }
    }

    fn drop_conn(&mut self, what: &str, e: &io::Error) {
        self.conn = None;
        self.counters.disconnects += 1;
        self.failures = 1;
        let delay = self.backoff.delay(1);
        self.next_attempt = Instant::now() + delay;
        self.last_error = Some(format!(
            "{} failed on {what}: {e}; closed, reopening in {} ms ({})",
            self.connector.describe(),
            delay.as_millis(),
            self.connector.hint()
        ));
    }

    /// Reads what arrives within `timeout` into `buf`; a timeout is counted.
    pub fn read(&mut self, buf: &mut [u8], timeout: Duration) -> ReadOutcome {
        self.read_inner(buf, timeout, true)
    }

    /// Reads what has already arrived (waiting 1 ms at most), without counting a timeout:
    /// for draining input before a request.
    pub fn read_available(&mut self, buf: &mut [u8]) -> ReadOutcome {
        if self.conn.is_none() {
            return ReadOutcome::Down;
        }
        self.read_inner(buf, Duration::from_millis(1), false)
    }

    fn read_inner(&mut self, buf: &mut [u8], timeout: Duration, count: bool) -> ReadOutcome {
        let deadline = Instant::now() + timeout;
        if !self.ensure_open() {
            // Sleep until the next attempt or the timeout, then try once more.
            let wake = self.next_attempt.min(deadline);
            let now = Instant::now();
            if wake > now {
                std::thread::sleep(wake - now);
            }
            if !self.ensure_open() {
                return ReadOutcome::Down;
            }
        }
        let left = deadline
            .saturating_duration_since(Instant::now())
            .max(Duration::from_millis(1));
        let Some(conn) = self.conn.as_mut() else {
            return ReadOutcome::Down;
        };
        match self.connector.read(conn, buf, left) {
            Ok(0) => {
                self.counters.read_timeouts += count as u64;
                ReadOutcome::Timeout
            }
            Ok(n) => {
                self.counters.bytes_read += n as u64;
                ReadOutcome::Data(n.min(buf.len()))
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                        | io::ErrorKind::Interrupted
                ) =>
            {
                self.counters.read_timeouts += count as u64;
                ReadOutcome::Timeout
            }
            Err(e) => {
                self.drop_conn("read", &e);
                ReadOutcome::Down
            }
        }
    }

    /// Writes all of `bytes`, opening the device first if an attempt is due.
    pub fn write(&mut self, bytes: &[u8]) -> Result<(), Error> {
        if !self.ensure_open() {
            self.counters.write_failures += 1;
            return Err(Error::Link(self.down_message()));
        }
        let Some(conn) = self.conn.as_mut() else {
            return Err(Error::Link(self.down_message()));
        };
        match self.connector.write(conn, bytes) {
            Ok(()) => {
                self.counters.bytes_written += bytes.len() as u64;
                Ok(())
            }
            Err(e) => {
                self.counters.write_failures += 1;
                self.drop_conn("write", &e);
                Err(Error::Link(self.down_message()))
            }
        }
    }

    fn down_message(&self) -> String {
        self.last_error
            .clone()
            .unwrap_or_else(|| format!("{} is not open", self.connector.describe()))
    }

    /// Whether the device is open now.
    pub fn is_up(&self) -> bool {
        self.conn.is_some()
    }

    /// The counters alone (no copy of the last error: cheap enough for every period).
    pub fn counters(&self) -> LinkCounters {
        self.counters
    }

    /// State and counters.
    pub fn status(&self) -> LinkStatus {
        LinkStatus {
            up: self.conn.is_some(),
            consecutive_failures: self.failures,
            counters: self.counters,
            last_error: self.last_error.clone(),
        }
    }

    /// The connector (its description, its settings).
    pub fn connector(&self) -> &C {
        &self.connector
    }
}
