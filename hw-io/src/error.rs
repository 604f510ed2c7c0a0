//! The crate's one error type: a parameter that cannot be used, a device that cannot be
//! reached or understood, or an OS resource the emulator cannot have. Every message says which
//! device or field, and what to check.

/// Why something on the hardware side failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A parameter of the plant, a sensor, a driver or the emulator out of its range.
    #[error("{0}")]
    Param(String),
    /// A scenario field that cannot be used here.
    #[error(transparent)]
    Config(#[from] furrow_control::Error),
    /// A device link is down or a write failed (unplugged, wrong path, permissions).
    #[error("{0}")]
    Link(String),
    /// No reply within the timeout.
    #[error("{0}")]
    Timeout(String),
    /// A reply that could not be understood, or an error reported by the device.
    #[error("{0}")]
    Protocol(String),
    /// The device is not in the state asked for (e.g. closed loop refused).
    #[error("{0}")]
    State(String),
    /// An OS resource that cannot be had: a thread, a pseudo-terminal, a signal handler, a
    /// directory.
    #[error("{what}: {detail}")]
    Os { what: String, detail: String },
    /// A thread of the emulator died.
    #[error("{0}")]
    Thread(String),
    /// An error inside a part (`hw.motor: …`).
    #[error("{context}: {inner}")]
    Within { context: String, inner: Box<Error> },
}

impl Error {
    /// The OS refused `what`.
    pub fn os(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> Self {
        let what = what.into();
        move |e| Error::Os {
            what,
            detail: e.to_string(),
        }
    }

    /// This error as part of `context` (`context: message`).
    pub fn within(self, context: impl Into<String>) -> Self {
        Error::Within {
            context: context.into(),
            inner: Box::new(self),
        }
    }
}
