//! Counts of what happened to every framed line, for the status channel.

use super::sentence::{Error, Sentence};

/// One counter per outcome; every item the framer and parser produce increments exactly one.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Sentences of a known type (GGA, RMC, VTG, HDT, GST) parsed without error.
    pub accepted: u64,
    /// Parsed and used, with a field left out that the standard requires (see
    /// [`super::Rmc::irregular`]).
    pub irregular: u64,
    /// Checksummed correctly but of a type not parsed here ([`Sentence::Other`]).
    pub unknown: u64,
    /// `*hh` present but wrong, or not two hex digits ([`Error::BadChecksum`],
    /// [`Error::BadChecksumField`]).
    pub bad_checksum: u64,
    /// No `*hh` at all ([`Error::NoChecksum`]).
    pub no_checksum: u64,
    /// Checksum right, content wrong ([`Error::Malformed`], [`Error::BadAddress`]).
    pub malformed: u64,
    /// Longer than [`super::MAX_LINE`] ([`Error::TooLong`]).
    pub too_long: u64,
    /// Cut off by a new `$`/`!` or a non-printable byte before its line end
    /// ([`Error::Interrupted`]).
    pub interrupted: u64,
}

impl Counters {
    /// Counts one framer/parser outcome.
    pub fn record(&mut self, item: &Result<Sentence, Error>) {
        let c = match item {
            Ok(Sentence::Other) => &mut self.unknown,
            Ok(Sentence::Rmc(r)) if r.irregular => &mut self.irregular,
            Ok(_) => &mut self.accepted,
            Err(Error::BadChecksum { .. } | Error::BadChecksumField) => &mut self.bad_checksum,
            Err(Error::NoChecksum) => &mut self.no_checksum,
            Err(Error::Malformed { .. } | Error::BadAddress) => &mut self.malformed,
            Err(Error::TooLong { .. }) => &mut self.too_long,
            Err(Error::Interrupted { .. }) => &mut self.interrupted,
        };
        *c += 1;
    }

    /// All outcomes counted.
    pub fn total(&self) -> u64 {
        self.accepted
            + self.irregular
            + self.unknown
            + self.bad_checksum
            + self.no_checksum
            + self.malformed
            + self.too_long
            + self.interrupted
    }
}
