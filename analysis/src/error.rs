//! The crate's one error type: a log that cannot be read, lacks what the analysis needs, or a
//! report that cannot be written. Every message names the file.

use std::path::PathBuf;

/// Why an analysis failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The log cannot be read: not MCAP, a CRC mismatch, a message that does not match its
    /// schema.
    #[error("{}: {message}", path.display())]
    Read { path: PathBuf, message: String },
    /// A message or schema that does not decode.
    #[error("{0}")]
    Decode(String),
    /// The log lacks or contradicts what the analysis needs (a channel, a field, its config).
    #[error("{0}")]
    Log(String),
    /// A fit that cannot be made (too few points, a singular design).
    #[error("{0}")]
    Fit(String),
    /// An option out of its range.
    #[error("{0}")]
    Usage(String),
    /// A report file that cannot be written.
    #[error("{0}")]
    Output(String),
    /// An error inside a part (`{context}: {inner}`).
    #[error("{context}: {inner}")]
    Within { context: String, inner: Box<Error> },
}

impl Error {
    /// This error as part of `context`.
    pub fn within(self, context: impl Into<String>) -> Self {
        Error::Within {
            context: context.into(),
            inner: Box::new(self),
        }
    }
}
