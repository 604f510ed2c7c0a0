//! The crate's one error type: what went wrong writing or reading a log or a summary.

use std::path::PathBuf;

/// A log or summary that cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file that cannot be created, written or read.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    /// The MCAP writer refused a record.
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message that cannot be encoded as protobuf.
    #[error("cannot encode a {what} message: {detail}")]
    Encode { what: &'static str, detail: String },
    /// A message type without a usable schema.
    #[error("schema of {what}: {detail}")]
    Schema { what: String, detail: String },
    /// `summary.json` that cannot be written or parsed.
    #[error("{}: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// The thread writing a log stopped: what it failed on.
    #[error("cannot write the MCAP log {}: {detail}", path.display())]
    Writer { path: PathBuf, detail: String },
    /// An error while doing something (`{context}: {inner}`).
    #[error("{context}: {inner}")]
    Within { context: String, inner: Box<Error> },
}

impl Error {
    /// An I/O error while doing `action` on `path`.
    pub fn io(
        action: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Error::Io {
            action,
            path,
            source,
        }
    }
}
