//! The estimator process's step: sensor messages in, one pose per control period out.

use super::seconds;
use crate::config::{Config, EstimatorKind};
use crate::ekf::{Ekf, EkfParams};
use crate::estimator::GpsOdometry;
use crate::geometry::Pose2;
use crate::msg::{pose_source, GpsFixMsg, PoseMsg, WheelsMsg};

enum Filter {
    Truth,
    GpsOdometry(GpsOdometry),
    Ekf(Box<Ekf>),
}

/// Estimator state of one run.
pub struct EstimatorNode {
    filter: Filter,
    origin_ns: u64,
    /// Encoder period assumed before the second reading.
    first_period: f64,
    last_wheels_ns: Option<u64>,
    /// Sensor messages rejected for non-finite fields.
    pub rejected: u64,
}

impl EstimatorNode {
    /// The configured estimator, starting at the configured start pose.
    pub fn new(cfg: &Config, origin_ns: u64) -> Result<Self, String> {
        let start = Pose2 {
            x: cfg.start.x_m,
            y: cfg.start.y_m,
            theta: cfg.start.theta_deg.to_radians(),
        };
        let b = cfg.robot.track_width_m;
        let filter = match cfg.estimator.kind {
            EstimatorKind::Truth => Filter::Truth,
            EstimatorKind::GpsOdometry => Filter::GpsOdometry(GpsOdometry::new(
                start,
                b,
                cfg.estimator.position_gain,
                cfg.estimator.heading_gain,
            )),
            EstimatorKind::Ekf => Filter::Ekf(Box::new(Ekf::new(
                EkfParams::with_track_width(b),
                start,
                0.0,
            )?)),
        };
        Ok(EstimatorNode {
            filter,
            origin_ns,
            first_period: 1.0
                / cfg
                    .encoders
                    .rate_hz
                    .unwrap_or(1.0 / cfg.sim.control_period_s),
            last_wheels_ns: None,
            rejected: 0,
        })
    }

    /// Dead-reckons with an encoder reading.
    pub fn on_wheels(&mut self, w: &WheelsMsg) {
        use crate::msg::Stamped;
        if !w.is_finite() {
            self.rejected += 1;
            return;
        }
        let period = self.last_wheels_ns.map_or(self.first_period, |p| {
            w.valid_ns.saturating_sub(p) as f64 * 1e-9
        });
        self.last_wheels_ns = Some(w.valid_ns);
        let t = seconds(w.valid_ns, self.origin_ns);
        match &mut self.filter {
            Filter::Truth => {}
            Filter::GpsOdometry(f) => f.predict(t, w.left_mps, w.right_mps, period),
            Filter::Ekf(f) => {
                let _ = f.predict(t, w.left_mps, w.right_mps, period);
            }
        }
    }

    /// Corrects with a GPS fix (at its epoch).
    pub fn on_gps(&mut self, g: &GpsFixMsg) {
        use crate::msg::Stamped;
        if !g.is_finite() {
            self.rejected += 1;
            return;
        }
        let t = seconds(g.valid_ns, self.origin_ns);
        match &mut self.filter {
            Filter::Truth => {}
            Filter::GpsOdometry(f) => f.correct(t, g.east, g.north),
            Filter::Ekf(f) => {
                let _ = f.update_gps(t, g.east, g.north, g.sigma_m.max(0.005));
            }
        }
    }

    /// Health flags ([`crate::msg::status_flags`]) at `now_ns`: the EKF's GPS-loss and
    /// covariance alarms; always 0 for the other estimators.
    pub fn flags(&self, now_ns: u64) -> u32 {
        use crate::msg::status_flags::{COVARIANCE_GROWING, GPS_LOST};
        match &self.filter {
            Filter::Ekf(f) => {
                let s = f.status(seconds(now_ns, self.origin_ns));
                (if s.gps_lost { GPS_LOST } else { 0 })
                    | (if s.covariance_growing {
                        COVARIANCE_GROWING
                    } else {
                        0
                    })
            }
            _ => 0,
        }
    }

    /// The pose for the period of `truth` (which the simulator publishes last in each period;
    /// on a real robot there is no truth and `stamp` carries the period's time).
    pub fn pose(&self, truth: &PoseMsg) -> PoseMsg {
        let (p, v, w, source) = match &self.filter {
            Filter::Truth => {
                return PoseMsg {
                    source: pose_source::TRUTH,
                    ..*truth
                }
            }
            Filter::GpsOdometry(f) => {
                let (v, w) = f.twist();
                (f.pose(), v, w, pose_source::GPS_ODOMETRY)
            }
            Filter::Ekf(f) => {
                let t = f.twist();
                (f.pose(), t.v, t.omega, pose_source::EKF)
            }
        };
        let (var_x, var_y, var_theta) = match &self.filter {
            Filter::Ekf(f) => {
                let c = f.covariance();
                (c[(0, 0)], c[(1, 1)], c[(2, 2)])
            }
            _ => (0.0, 0.0, 0.0),
        };
        PoseMsg {
            seq: truth.seq,
            valid_ns: truth.valid_ns,
            publish_ns: truth.publish_ns,
            x: p.x,
            y: p.y,
            theta: p.theta,
            v,
            omega: w,
            var_x,
            var_y,
            var_theta,
            source,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::status_flags::GPS_LOST;

    #[test]
    fn ekf_flags_gps_loss_after_its_timeout() {
        // The EKF's default GPS timeout is 1 s: with encoder readings only, the flag is clear
        // at 0.5 s and set at 1.5 s.
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../configs/field-circle-7m.toml"
        ))
        .unwrap();
        let cfg = crate::config::from_str(
            &text,
            "field",
            std::path::Path::new("."),
            &["estimator.kind=ekf".into()],
        )
        .unwrap();
        let mut est = EstimatorNode::new(&cfg, 0).unwrap();
        for k in 0..150u64 {
            let ns = k * 10_000_000;
            est.on_wheels(&WheelsMsg {
                seq: k,
                valid_ns: ns,
                publish_ns: ns,
                left_mps: 1.0,
                right_mps: 1.0,
                ..Default::default()
            });
            if k == 50 {
                assert_eq!(est.flags(ns) & GPS_LOST, 0, "not lost at 0.5 s");
            }
        }
        assert_eq!(
            est.flags(1_500_000_000) & GPS_LOST,
            GPS_LOST,
            "lost at 1.5 s"
        );
    }
}
