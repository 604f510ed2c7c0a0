//! An identified value with its uncertainty.

use serde::Serialize;

/// A value fitted from a log, with its standard error and the 95 % interval half-width
/// (`1.96·std_error`, a normal approximation) that "within the reported uncertainty" means.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    pub value: f64,
    pub std_error: f64,
    pub ci95: f64,
    /// Samples the fit used.
    pub n: u64,
}

impl Estimate {
    /// From a value and its standard error.
    pub fn new(value: f64, std_error: f64, n: usize) -> Self {
        Estimate {
            value,
            std_error,
            ci95: 1.96 * std_error,
            n: n as u64,
        }
    }

    /// Whether `truth` lies in the 95 % interval.
    pub fn covers(&self, truth: f64) -> bool {
        (self.value - truth).abs() <= self.ci95
    }
}
