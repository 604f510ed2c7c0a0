//! The crate's one error type: what is wrong with a scenario, a path or a filter's parameters,
//! worded so the message names the field, the value and the fix.

use std::fmt;

/// Something in a scenario or in the parameters of a path, law or filter that cannot be used.
/// Errors of a scenario file come as [`Error::Within`] the file (or the `--set`) they are in.
///
/// ```
/// use furrow_control::Error;
/// let e = Error::range("controller.k1", "> 0", -3.0);
/// assert_eq!(e.to_string(), "controller.k1 must be > 0, got -3");
/// assert_eq!(e.within("test.toml").to_string(), "test.toml: controller.k1 must be > 0, got -3");
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A number outside its range.
    #[error("{field} must be {rule}, got {got}")]
    Range {
        field: String,
        rule: String,
        got: f64,
    },
    /// A field that the chosen kind needs is not given.
    #[error("{needed_by} needs {field} ({what})")]
    Missing {
        needed_by: String,
        field: String,
        what: String,
    },
    /// A path that cannot be built or driven: why, where, and what to change.
    #[error("{0}")]
    Path(String),
    /// Any other value that cannot be used: the field, the value and the fix.
    #[error("{0}")]
    Invalid(String),
    /// An input a per-period step refused; static, so refusing allocates nothing.
    #[error("{0}")]
    Rejected(&'static str),
    /// A scenario file that cannot be read.
    #[error("cannot read the config file: {0} (check the path)")]
    Read(String),
    /// Not TOML, or not the schema (unknown field or variant, wrong type, missing field): the
    /// TOML parser's message, with the line where it has one.
    #[error("{0}")]
    Syntax(String),
    /// A `--set` that is not `key=value` on a dotted field.
    #[error("{0}")]
    Override(String),
    /// An error inside a part of a scenario (a file, a `--set`, a section).
    #[error("{context}: {inner}")]
    Within { context: String, inner: Box<Error> },
}

impl Error {
    /// `field must be rule, got value`.
    pub fn range(field: impl Into<String>, rule: impl Into<String>, got: f64) -> Self {
        Error::Range {
            field: field.into(),
            rule: rule.into(),
            got,
        }
    }

    /// A sentence that names the field, the value and the fix.
    pub fn invalid(message: impl fmt::Display) -> Self {
        Error::Invalid(message.to_string())
    }

    /// This error as part of `context` (`context: message`).
    pub fn within(self, context: impl Into<String>) -> Self {
        Error::Within {
            context: context.into(),
            inner: Box::new(self),
        }
    }
}

/// A check of a number against its rule: `Ok` when `ok`, else [`Error::Range`].
pub(crate) fn check(ok: bool, field: &str, rule: &str, got: f64) -> Result<(), Error> {
    if ok {
        Ok(())
    } else {
        Err(Error::range(field, rule, got))
    }
}

/// `v`, if it is finite and > 0.
pub(crate) fn positive(field: &str, v: f64) -> Result<f64, Error> {
    check(v.is_finite() && v > 0.0, field, "> 0", v).map(|_| v)
}

/// `v`, if it is finite and >= 0.
pub(crate) fn non_negative(field: &str, v: f64) -> Result<f64, Error> {
    check(v.is_finite() && v >= 0.0, field, ">= 0", v).map(|_| v)
}

/// `v`, if it is finite.
pub(crate) fn finite(field: &str, v: f64) -> Result<f64, Error> {
    check(v.is_finite(), field, "a finite number", v).map(|_| v)
}
