//! NMEA 0183 input from a GNSS receiver: framing, checksum, typed sentences, counters.
//!
//! Pure parsing: no I/O, no heap allocation, and no panic on any input bytes.
//!
//! - [`framer`]: cuts a byte stream, read in arbitrary chunks, into sentences
//!   (`$` or `!` … line end) in a fixed buffer; drops over-long and interrupted lines.
//! - [`sentence`]: verifies the `*hh` checksum (XOR of the bytes between the start character and
//!   `*`) and parses GGA, RMC, VTG, HDT and GST from any talker into [`Sentence`].
//! - [`counters`]: what happened to every line, for the status channel.
//! - [`Reader`]: the three together.
//! - [`fix`]: the sentences of one receiver epoch assembled into one [`fix::GnssFix`]
//!   (position, quality, GST σ, course, HDT heading) for the estimator.
//! - [`writer`]: the other direction, typed sentences to checksummed text (for the device
//!   emulator and tests).
//!
//! ```
//! use furrow_hw_io::nmea::{Reader, Sentence};
//!
//! let mut reader = Reader::new();
//! let mut fixes = 0;
//! // A sentence split across two reads, after some start-up garbage.
//! for chunk in [&b"\x00\xff9,M,,*47\r\n$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46"[..],
//!               &b".9,M,,*47\r\n"[..]] {
//!     for item in reader.push(chunk) {
//!         if let Ok(Sentence::Gga(gga)) = item {
//!             assert!((gga.lat_deg.unwrap() - 48.1173).abs() < 1e-9);
//!             fixes += 1;
//!         }
//!     }
//! }
//! assert_eq!(fixes, 1);
//! assert_eq!(reader.counters().accepted, 1);
//! ```

pub mod counters;
pub mod fix;
pub mod framer;
pub mod sentence;
pub mod writer;

#[cfg(test)]
mod fuzz;
#[cfg(test)]
mod tests;

pub use counters::Counters;
pub use framer::{Framer, Frames, Line, MAX_LINE};
pub use sentence::{
    parse, Date, Error, FaaMode, FixQuality, Gga, Gst, Hdt, Rmc, RmcStatus, Sentence, UtcTime, Vtg,
};

/// A [`Framer`], the [`parse`] function and [`Counters`] together.
#[derive(Debug, Clone, Default)]
pub struct Reader {
    framer: Framer,
    counters: Counters,
}

impl Reader {
    /// A reader waiting for the first `$`.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds `bytes` and returns an iterator over what they complete: a parsed sentence or the
    /// reason a line was rejected. Every item is also recorded in [`Reader::counters`].
    /// Iterate it to the end: lines left in it are framed but counted as `unread`.
    pub fn push<'a>(&'a mut self, bytes: &'a [u8]) -> ReaderIter<'a> {
        ReaderIter {
            frames: self.framer.push(bytes),
            counters: &mut self.counters,
        }
    }

    /// What has happened to every line so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The framer, for its byte-level statistics.
    pub fn framer(&self) -> &Framer {
        &self.framer
    }
}

/// Iterator returned by [`Reader::push`].
#[derive(Debug)]
pub struct ReaderIter<'a> {
    frames: Frames<'a>,
    counters: &'a mut Counters,
}

impl Iterator for ReaderIter<'_> {
    type Item = Result<Sentence, Error>;

    fn next(&mut self) -> Option<Self::Item> {
        let item = match self.frames.next()? {
            Ok(line) => parse(line.as_bytes()),
            Err(e) => Err(e),
        };
        self.counters.record(&item);
        Some(item)
    }
}
