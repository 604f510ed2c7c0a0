//! What the EKF did with a measurement, and its health.

/// What became of a measurement offered to the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UpdateOutcome {
    /// Applied; `nis` is the normalised innovation squared `d²`.
    Accepted { nis: f64 },
    /// Rejected by the Mahalanobis gate (`d² > gate_chi2`); counted in
    /// [`EkfStatus::rejected_fixes`] (GPS) or [`EkfStatus::rejected_headings`].
    Outlier { nis: f64 },
    /// The epoch is older than the history (latency above [`HISTORY`](super::HISTORY) periods).
    TooOld,
    /// The epoch is more than one sample period after the last prediction.
    FromFuture,
    /// A measurement of the same kind was already applied at that history entry.
    Duplicate,
    /// A non-finite or implausible argument (σ ≤ 0, |coordinate| > 10⁸ m, …).
    Invalid,
}

impl UpdateOutcome {
    /// `true` for [`UpdateOutcome::Accepted`].
    ///
    /// ```
    /// use furrow_control::estimator::ekf::UpdateOutcome;
    /// assert!(UpdateOutcome::Accepted { nis: 1.0 }.is_accepted());
    /// assert!(!UpdateOutcome::TooOld.is_accepted());
    /// ```
    pub fn is_accepted(&self) -> bool {
        matches!(self, UpdateOutcome::Accepted { .. })
    }
}

/// Health of the filter, for the pose message and the controller's stale-pose logic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfStatus {
    /// √ of the largest eigenvalue of the 2×2 position covariance (m): the worst direction.
    pub position_std_m: f64,
    /// √P_θθ (rad).
    pub heading_std_rad: f64,
    /// Time since the epoch of the last accepted fix, or since `t0` before the first (s).
    pub time_since_gps_s: f64,
    /// `time_since_gps_s > gps_timeout_s`.
    pub gps_lost: bool,
    /// `position_std_m > position_std_alarm_m`.
    pub covariance_growing: bool,
    /// GPS fixes rejected by the gate.
    pub rejected_fixes: u64,
    /// GPS fixes not applied for another reason (too old, from the future, duplicate, invalid).
    pub dropped_fixes: u64,
    /// Heading measurements rejected by the gate.
    pub rejected_headings: u64,
    /// GPS fixes applied.
    pub accepted_fixes: u64,
}
