//! The crate's one error type: a benchmark that could not run or measure.

use std::fmt::Display;

/// Why a benchmark failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The OS refused something (a file, a socket, a child process).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The stack under test failed.
    #[error(transparent)]
    Runtime(#[from] furrow_runtime::Error),
    /// A scenario that does not load.
    #[error(transparent)]
    Scenario(#[from] furrow_control::Error),
    /// The simulated hardware that cannot be built.
    #[error(transparent)]
    Hardware(#[from] furrow_hw_io::Error),
    /// A log that cannot be written.
    #[error(transparent)]
    Log(#[from] furrow_log::Error),
    /// A log's summary section that cannot be read.
    #[error(transparent)]
    Mcap(#[from] mcap::McapError),
    /// A log that cannot be read back.
    #[error(transparent)]
    Analysis(#[from] furrow_analysis::Error),
    /// A worker's result or a results file that is not the JSON expected.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// The benchmark could not measure, and why.
    #[error("{0}")]
    Failed(String),
    /// An error while doing something (`{context}: {inner}`).
    #[error("{context}: {inner}")]
    Within { context: String, inner: Box<Error> },
}

/// The crate's result.
pub type Result<T> = std::result::Result<T, Error>;

/// Says what was being done when an error happened.
pub trait Context<T> {
    /// `what: error`.
    fn context(self, what: impl Display) -> Result<T>;
    /// As [`Context::context`], the description made only on error.
    fn with_context<S: Display>(self, what: impl FnOnce() -> S) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for std::result::Result<T, E> {
    fn context(self, what: impl Display) -> Result<T> {
        self.map_err(|e| Error::Within {
            context: what.to_string(),
            inner: Box::new(e.into()),
        })
    }
    fn with_context<S: Display>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.map_err(|e| Error::Within {
            context: what().to_string(),
            inner: Box::new(e.into()),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, what: impl Display) -> Result<T> {
        self.ok_or_else(|| Error::Failed(what.to_string()))
    }
    fn with_context<S: Display>(self, what: impl FnOnce() -> S) -> Result<T> {
        self.ok_or_else(|| Error::Failed(what().to_string()))
    }
}

/// `Error::Failed(format!(…))`.
macro_rules! failed {
    ($($t:tt)*) => { $crate::error::Error::Failed(format!($($t)*)) };
}

/// Returns `Err(failed!(…))`.
macro_rules! bail {
    ($($t:tt)*) => { return Err($crate::error::failed!($($t)*)) };
}

pub(crate) use {bail, failed};
