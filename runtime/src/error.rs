//! The crate's one error type: what stopped a process, the launcher or a simulation.

/// Why a process, the launcher or `furrow sim` stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scenario does not load, validate or build.
    #[error(transparent)]
    Scenario(#[from] furrow_control::Error),
    /// An iceoryx2 channel failed: what was being done, and iceoryx2's error.
    #[error("{0}")]
    Ipc(String),
    /// The log or the summary cannot be written.
    #[error(transparent)]
    Log(#[from] furrow_log::Error),
    /// The hardware cannot be set up.
    #[error(transparent)]
    Hw(#[from] furrow_hw_io::Error),
    /// The OS refused something (a directory, a child process).
    #[error("{what}: {source}")]
    Os {
        what: String,
        source: std::io::Error,
    },
    /// The run cannot go on, and why (a process died, a channel never connected, a clock the
    /// hardware cannot run on).
    #[error("{0}")]
    Run(String),
    /// An error while running a scenario file (`{context}: {inner}`).
    #[error("{context}: {inner}")]
    Within { context: String, inner: Box<Error> },
}

impl Error {
    /// The OS refused `what`.
    pub fn os(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> Self {
        let what = what.into();
        move |source| Error::Os { what, source }
    }

    /// This error as part of `context`.
    pub fn within(self, context: impl Into<String>) -> Self {
        Error::Within {
            context: context.into(),
            inner: Box::new(self),
        }
    }
}

/// The crate's result.
pub type Result<T> = std::result::Result<T, Error>;
