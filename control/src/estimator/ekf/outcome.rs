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
    /// Failed the gate after a coherent run of rejections and re-anchored the filter on it;
    /// counted in [`EkfStatus::reanchors`] and [`EkfStatus::accepted_fixes`].
    Reanchored,
}

impl UpdateOutcome {
    /// `true` for [`UpdateOutcome::Accepted`].
    ///
    /// ```
    /// use furrow_control::estimator::ekf::UpdateOutcome;
    /// assert!(UpdateOutcome::Accepted { nis: 1.0 }.is_accepted());
    /// assert!(UpdateOutcome::Reanchored.is_accepted());
    /// assert!(!UpdateOutcome::TooOld.is_accepted());
    /// ```
    pub fn is_accepted(&self) -> bool {
        matches!(
            self,
            UpdateOutcome::Accepted { .. } | UpdateOutcome::Reanchored
        )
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
    /// GPS fixes applied (re-anchorings included).
    pub accepted_fixes: u64,
    /// Times the filter re-anchored on a coherent run of rejected fixes.
    pub reanchors: u64,
    /// Fixes accepted only with the covariance scaled up (fading memory).
    pub inflations: u64,
    /// A re-anchoring happened within the last `gps_timeout_s`.
    pub reanchored: bool,
}

/// The slip part of the state, for the pose message and slip-adaptive control.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Slip {
    /// Longitudinal slip of each wheel: `v_ground = (1 − s)·v_wheel`.
    pub left: f64,
    pub right: f64,
    /// Side-slip gain `k_β` (rad per m/s² of lateral acceleration).
    pub side_slip_gain: f64,
    /// Side-slip angle of the last prediction's twist, `β = −k_β·|v|·ω` (rad).
    pub side_slip_rad: f64,
    /// Gyro bias (rad/s); 0 without a gyro.
    pub gyro_bias_radps: f64,
    /// 1-σ of each slip estimate.
    pub left_std: f64,
    pub right_std: f64,
}
