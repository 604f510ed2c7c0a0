//! The estimator process's step: sensor messages in, one pose per control period out.

use super::seconds;
use crate::config::{Config, EstimatorKind, MinFixQuality};
use crate::error::Error;
use crate::estimator::ekf::{Ekf, EkfParams};
use crate::estimator::GpsOdometry;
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
    min_quality: MinFixQuality,
    heading_sigma_rad: f64,
    /// Epoch (s) of the last fix used; the start pose counts as a fix at t = 0.
    last_fix_t: f64,
    /// Sensor messages rejected for non-finite fields.
    pub rejected: u64,
    /// Fixes ignored for their quality (`estimator.min_fix_quality`, or no fix).
    pub low_quality_fixes: u64,
    /// GPS odometry: no fix for this long (s) is GPS loss, as the EKF's default.
    gps_timeout_s: f64,
}

impl EstimatorNode {
    /// The configured estimator, starting at the configured start pose.
    pub fn new(cfg: &Config, origin_ns: u64) -> Result<Self, Error> {
        Self::starting(cfg, origin_ns, cfg.start.pose(), 0.0)
    }

    /// The configured estimator resuming from `last`, the last pose a predecessor published:
    /// that pose and the slip it had learnt, with the covariance of a fresh start, so the next
    /// fix is taken however far the robot went meanwhile. Readings older than `last` (the
    /// channels' history) are ignored.
    pub fn resume(cfg: &Config, origin_ns: u64, last: &PoseMsg) -> Result<Self, Error> {
        let t0 = seconds(last.valid_ns, origin_ns);
        let start = crate::geometry::Pose2 {
            x: last.x,
            y: last.y,
            theta: last.theta,
        };
        let mut n = Self::starting(cfg, origin_ns, start, t0)?;
        if let Filter::Ekf(f) = &mut n.filter {
            f.set_slip(last.slip_left, last.slip_right, last.side_slip_gain);
        }
        n.last_wheels_ns = Some(last.valid_ns);
        n.last_fix_t = t0 - last.fix_age_s.max(0.0);
        Ok(n)
    }

    fn starting(
        cfg: &Config,
        origin_ns: u64,
        start: crate::geometry::Pose2,
        t0: f64,
    ) -> Result<Self, Error> {
        let b = cfg.robot.track_width_m;
        let filter = match cfg.estimator.kind {
            EstimatorKind::Truth => Filter::Truth,
            EstimatorKind::GpsOdometry => Filter::GpsOdometry(GpsOdometry::new(
                start,
                b,
                cfg.estimator.position_gain,
                cfg.estimator.heading_gain,
            )),
            EstimatorKind::Ekf => {
                Filter::Ekf(Box::new(Ekf::new(cfg.estimator.ekf_params(b), start, t0)?))
            }
        };
        Ok(EstimatorNode {
            filter,
            origin_ns,
            first_period: 1.0 / cfg.encoders.rate_hz(cfg.sim.control_period_s),
            last_wheels_ns: None,
            min_quality: cfg.estimator.min_fix_quality,
            heading_sigma_rad: cfg.estimator.heading_sigma_rad,
            last_fix_t: t0,
            rejected: 0,
            low_quality_fixes: 0,
            gps_timeout_s: EkfParams::with_track_width(b).gps_timeout_s,
        })
    }

    /// Dead-reckons with an encoder reading.
    pub fn on_wheels(&mut self, w: &WheelsMsg) {
        use crate::msg::Stamped;
        if !w.is_finite() {
            self.rejected += 1;
            return;
        }
        if self.last_wheels_ns.is_some_and(|p| w.valid_ns <= p) {
            return; // already applied, or older than the pose resumed from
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
                let gyro = w.has_gyro.then_some(w.gyro_radps);
                let _ = f.predict_with(t, w.left_mps, w.right_mps, gyro, period);
            }
        }
    }

    /// Corrects with a GPS fix (at its epoch), weighted by its own σ (GST) or, without one, a
    /// typical σ of its quality; fixes below `estimator.min_fix_quality` are ignored.
    pub fn on_gps(&mut self, g: &GpsFixMsg) {
        use crate::msg::Stamped;
        if !g.is_finite() {
            self.rejected += 1;
            return;
        }
        let typical = crate::estimator::ekf::typical_gps_sigma_m(g.quality);
        let sigma = match crate::estimator::ekf::gps_sigma(g.quality, g.sigma_m, typical) {
            Some(s) if self.min_quality.accepts(g.quality) => s,
            _ => {
                self.low_quality_fixes += 1;
                return;
            }
        };
        let t = seconds(g.valid_ns, self.origin_ns);
        let heading = (g.has_heading && g.heading_rad.is_finite()).then_some(g.heading_rad);
        let used = match &mut self.filter {
            Filter::Truth => true,
            Filter::GpsOdometry(f) => {
                f.correct(t, g.east, g.north);
                if let Some(h) = heading {
                    f.correct_heading(t, h);
                }
                true
            }
            Filter::Ekf(f) => {
                if let Some(h) = heading {
                    let _ = f.update_heading(t, h, self.heading_sigma_rad);
                }
                f.update_gps(t, g.east, g.north, sigma.max(0.005))
                    .is_accepted()
            }
        };
        if used {
            self.last_fix_t = self.last_fix_t.max(t);
        }
    }

    /// Seconds of dead reckoning at `now_ns`: since the epoch of the last fix used (the start
    /// pose counts as one at t = 0); 0 for the truth.
    pub fn fix_age_s(&self, now_ns: u64) -> f64 {
        match self.filter {
            Filter::Truth => 0.0,
            _ => (seconds(now_ns, self.origin_ns) - self.last_fix_t).max(0.0),
        }
    }

    /// Health flags ([`crate::msg::status_flags`]) at `now_ns`: the EKF's GPS-loss,
    /// covariance and re-anchoring alarms; for GPS odometry, GPS loss after the EKF's default
    /// timeout without a fix; always 0 for the truth.
    pub fn flags(&self, now_ns: u64) -> u32 {
        use crate::msg::status_flags::{COVARIANCE_GROWING, GPS_LOST, REANCHORED};
        let bit = |on: bool, flag: u32| if on { flag } else { 0 };
        match &self.filter {
            Filter::Ekf(f) => {
                let s = f.status(seconds(now_ns, self.origin_ns));
                bit(s.gps_lost, GPS_LOST)
                    | bit(s.covariance_growing, COVARIANCE_GROWING)
                    | bit(s.reanchored, REANCHORED)
            }
            Filter::GpsOdometry(_) => {
                if self.fix_age_s(now_ns) > self.gps_timeout_s {
                    GPS_LOST
                } else {
                    0
                }
            }
            Filter::Truth => 0,
        }
    }

    /// The pose for the period of `truth` (which the simulator publishes last in each period).
    pub fn pose(&self, truth: &PoseMsg) -> PoseMsg {
        self.pose_at(truth.seq, truth.valid_ns, truth.publish_ns, Some(truth))
    }

    /// The pose for period `seq` starting at `valid_ns`, on real hardware (no truth; the
    /// `truth` estimator is refused by the config there).
    pub fn pose_for_tick(&self, tick: &crate::msg::TickMsg) -> PoseMsg {
        self.pose_at(tick.seq, tick.valid_ns, tick.publish_ns, None)
    }

    fn pose_at(
        &self,
        seq: u64,
        valid_ns: u64,
        publish_ns: u64,
        truth: Option<&PoseMsg>,
    ) -> PoseMsg {
        let (p, v, w, source) = match &self.filter {
            Filter::Truth => {
                return PoseMsg {
                    source: pose_source::TRUTH,
                    ..truth.copied().unwrap_or_default()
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
        let slip = match &self.filter {
            Filter::Ekf(f) => f.slip(),
            _ => Default::default(),
        };
        PoseMsg {
            seq,
            valid_ns,
            publish_ns,
            x: p.x,
            y: p.y,
            theta: p.theta,
            v,
            omega: w,
            var_x,
            var_y,
            var_theta,
            fix_age_s: self.fix_age_s(valid_ns),
            source,
            slip_left: slip.left,
            slip_right: slip.right,
            side_slip_gain: slip.side_slip_gain,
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

    #[test]
    fn a_reanchoring_is_flagged_on_status() {
        // Standing still at the start (7.1, 0) with RTK fixes there at 5 Hz for 2 s, then 3 m
        // east of it (the base station moved): each of those fails the gate; after
        // estimator.reanchor_after_s (3 s) of them the filter re-anchors on them, and /status
        // carries REANCHORED for the EKF's 1 s GPS timeout after it.
        use crate::msg::status_flags::REANCHORED;
        let mut est = EstimatorNode::new(&field(&["estimator.kind=ekf"]), 0).unwrap();
        let mut first = None;
        for k in 0..700u64 {
            let ns = k * 10_000_000;
            est.on_wheels(&WheelsMsg {
                seq: k,
                valid_ns: ns,
                publish_ns: ns,
                ..Default::default()
            });
            if k % 20 == 0 {
                let east = if k < 200 { 7.1 } else { 10.1 };
                est.on_gps(&fix(ns, east, crate::msg::fix_quality::RTK_FIXED, 0.01));
            }
            if first.is_none() && est.flags(ns) & REANCHORED != 0 {
                first = Some(k);
            }
        }
        // The run starts with the fix at 2.0 s; the one at 5.0 s is 3 s later.
        assert_eq!(first, Some(500));
        let tick = crate::msg::TickMsg::default();
        assert!((est.pose_for_tick(&tick).x - 10.1).abs() < 0.05);
        assert_eq!(est.flags(6_100_000_000) & REANCHORED, 0);
    }

    #[test]
    fn a_resumed_estimator_starts_from_the_last_pose_and_takes_the_next_fix() {
        // The EKF of field-circle-7m at t = 40 s, as its predecessor last published it: 0.6 m
        // from the configured start, with the slip it had learnt.
        let cfg = field(&["estimator.kind=ekf"]);
        let last = PoseMsg {
            seq: 4000,
            valid_ns: 40_000_000_000,
            x: 6.5,
            y: 1.2,
            theta: 1.9,
            fix_age_s: 0.1,
            slip_left: 0.05,
            slip_right: 0.04,
            side_slip_gain: 0.01,
            ..Default::default()
        };
        let mut est = EstimatorNode::resume(&cfg, 0, &last).unwrap();
        let tick = crate::msg::TickMsg::default();
        let p = est.pose_for_tick(&tick);
        assert_eq!((p.x, p.y, p.theta), (6.5, 1.2, 1.9));
        assert_eq!((p.slip_left, p.slip_right), (0.05, 0.04));
        assert!((p.side_slip_gain - 0.01).abs() < 1e-15);
        // The prior covariance of a fresh start (σ 0.5 m), not the running one.
        assert!((p.var_x - 0.25).abs() < 1e-12, "{}", p.var_x);
        // Dead reckoning counts from the fix before the pose, not from the run's start.
        assert!((est.fix_age_s(40_200_000_000) - 0.3).abs() < 1e-9);
        // Wheel readings of the channel's history, older than the pose, change nothing.
        est.on_wheels(&WheelsMsg {
            valid_ns: 39_990_000_000,
            left_mps: 1.0,
            right_mps: 1.0,
            ..Default::default()
        });
        assert_eq!(est.pose_for_tick(&tick).x, 6.5);
        // The robot moved 0.4 m east while nobody estimated (the wheels now stand): the next
        // RTK fix is taken (the inflated covariance lets it through the gate) and pulls the
        // pose to within a centimetre of it.
        est.on_wheels(&WheelsMsg {
            valid_ns: 40_100_000_000,
            ..Default::default()
        });
        est.on_gps(&GpsFixMsg {
            north: 1.2,
            ..fix(
                40_100_000_000,
                6.9,
                crate::msg::fix_quality::RTK_FIXED,
                0.02,
            )
        });
        let x = est.pose_for_tick(&tick).x;
        assert!((x - 6.9).abs() < 0.01, "{x}");
    }

    fn field(sets: &[&str]) -> Config {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../configs/field-circle-7m.toml"
        ))
        .unwrap();
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        crate::config::from_str(&text, "field", std::path::Path::new("."), &sets).unwrap()
    }

    fn fix(t_ns: u64, east: f64, quality: u32, sigma_m: f64) -> GpsFixMsg {
        GpsFixMsg {
            valid_ns: t_ns,
            publish_ns: t_ns,
            east,
            north: 0.0,
            sigma_m,
            quality,
            ..Default::default()
        }
    }

    /// The start pose of field-circle-7m is (7.1, 0): a fix 1 m east of it, then the pose.
    fn x_after_fix(sets: &[&str], quality: u32, sigma_m: f64) -> (f64, EstimatorNode) {
        let mut est = EstimatorNode::new(&field(sets), 0).unwrap();
        est.on_gps(&fix(0, 8.1, quality, sigma_m));
        let tick = crate::msg::TickMsg::default();
        (est.pose_for_tick(&tick).x, est)
    }

    #[test]
    fn rtk_fixed_only_ignores_float_and_counts_it() {
        use crate::msg::fix_quality::{RTK_FIXED, RTK_FLOAT};
        // GPS odometry moves the position by position_gain = 0.5 of the innovation: 7.6.
        let (x, est) = x_after_fix(&[], RTK_FLOAT, 0.25);
        assert!((x - 7.6).abs() < 1e-12, "float accepted by default: {x}");
        assert_eq!(est.low_quality_fixes, 0);
        let only_fixed = ["estimator.min_fix_quality=rtk_fixed"];
        let (x, est) = x_after_fix(&only_fixed, RTK_FLOAT, 0.25);
        assert_eq!(x, 7.1, "float ignored");
        assert_eq!(est.low_quality_fixes, 1);
        let (x, _) = x_after_fix(&only_fixed, RTK_FIXED, 0.02);
        assert!((x - 7.6).abs() < 1e-12, "fixed used: {x}");
        // No fix (0) and codes that are not a position fix (6: dead reckoning) never are.
        for q in [0, 6] {
            let (x, est) = x_after_fix(&[], q, 0.02);
            assert_eq!((x, est.low_quality_fixes), (7.1, 1), "quality {q}");
        }
    }

    #[test]
    fn ekf_weights_a_fix_by_its_own_sigma() {
        use crate::msg::fix_quality::RTK_FLOAT;
        // Scalar Kalman gain per axis: K = P / (P + σ²), with the EKF's initial position σ
        // (EkfParams::initial_std_m) as √P. The fix 1 m east moves x by K.
        let p0 = EkfParams::with_track_width(0.6).initial_std_m.powi(2);
        for sigma in [0.02, 0.25, 1.0] {
            let (x, _) = x_after_fix(&["estimator.kind=ekf"], RTK_FLOAT, sigma);
            let k = p0 / (p0 + sigma * sigma);
            assert!(
                (x - 7.1 - k).abs() < 1e-9,
                "σ {sigma}: moved {} vs K {k}",
                x - 7.1
            );
        }
        // Without GST (σ 0), float gets the typical 0.25 m.
        let (x0, _) = x_after_fix(&["estimator.kind=ekf"], RTK_FLOAT, 0.0);
        let (x1, _) = x_after_fix(&["estimator.kind=ekf"], RTK_FLOAT, 0.25);
        assert_eq!(x0, x1);
    }

    #[test]
    fn fix_age_counts_dead_reckoning_from_the_last_fix_used() {
        use crate::msg::fix_quality::{RTK_FIXED, RTK_FLOAT};
        let mut est =
            EstimatorNode::new(&field(&["estimator.min_fix_quality=rtk_fixed"]), 0).unwrap();
        let s = 1_000_000_000u64;
        assert_eq!(
            est.fix_age_s(s / 2),
            0.5,
            "the start pose counts as a fix at 0"
        );
        est.on_gps(&fix(s, 7.1, RTK_FIXED, 0.02));
        est.on_gps(&fix(2 * s, 7.1, RTK_FLOAT, 0.25));
        assert_eq!(
            est.fix_age_s(3 * s),
            2.0,
            "the float fix at 2 s was not used"
        );
        let tick = crate::msg::TickMsg {
            seq: 300,
            valid_ns: 3 * s,
            publish_ns: 3 * s,
        };
        assert_eq!(est.pose_for_tick(&tick).fix_age_s, 2.0);
        assert_eq!(est.flags(3 * s) & GPS_LOST, GPS_LOST, "lost after 1 s");
    }

    #[test]
    fn a_dual_antenna_heading_corrects_the_heading() {
        use crate::msg::fix_quality::RTK_FIXED;
        // field-circle-7m starts at 95°; the receiver says 100° (HDT), at the start pose's
        // position so that only the heading is innovated.
        let start = 95f64.to_radians();
        let measured = 100f64.to_radians();
        let g = GpsFixMsg {
            heading_rad: measured,
            has_heading: true,
            ..fix(0, 7.1, RTK_FIXED, 0.02)
        };
        let tick = crate::msg::TickMsg::default();
        // GPS odometry: heading_gain (0.2) of the innovation.
        let mut est = EstimatorNode::new(&field(&[]), 0).unwrap();
        est.on_gps(&g);
        let th = est.pose_for_tick(&tick).theta;
        assert!(
            (th - (start + 0.2 * (measured - start))).abs() < 1e-12,
            "{th}"
        );
        // EKF: the scalar Kalman gain P/(P + σ²) with its initial heading σ and the configured
        // heading σ (0.01 rad).
        let mut est = EstimatorNode::new(&field(&["estimator.kind=ekf"]), 0).unwrap();
        est.on_gps(&g);
        let th = est.pose_for_tick(&tick).theta;
        let p0 = EkfParams::with_track_width(0.6)
            .initial_heading_std_rad
            .powi(2);
        let k = p0 / (p0 + 0.01f64.powi(2));
        assert!((th - (start + k * (measured - start))).abs() < 1e-9, "{th}");
        // Without has_heading the same fix leaves the heading alone.
        let mut est = EstimatorNode::new(&field(&["estimator.kind=ekf"]), 0).unwrap();
        est.on_gps(&GpsFixMsg {
            has_heading: false,
            ..g
        });
        assert!((est.pose_for_tick(&tick).theta - start).abs() < 1e-12);
    }

    /// Non-finite readings and fixes are counted and left out: the pose stays the one the
    /// good inputs give, bit for bit.
    #[test]
    fn non_finite_inputs_are_rejected_and_leave_the_pose_alone() {
        for kind in ["ekf", "gps_odometry"] {
            let k = format!("estimator.kind={kind}");
            let run = |poison: bool| {
                let mut est = EstimatorNode::new(&field(&[&k]), 0).unwrap();
                for i in 0..100u64 {
                    let ns = i * 10_000_000;
                    let w = WheelsMsg {
                        seq: i,
                        valid_ns: ns,
                        publish_ns: ns,
                        left_mps: 1.0,
                        right_mps: 1.0,
                        ..Default::default()
                    };
                    est.on_wheels(&w);
                    if poison && i % 10 == 5 {
                        est.on_wheels(&WheelsMsg {
                            left_mps: f64::NAN,
                            ..w
                        });
                        est.on_wheels(&WheelsMsg {
                            gyro_radps: f64::INFINITY,
                            has_gyro: true,
                            ..w
                        });
                        est.on_gps(&GpsFixMsg {
                            east: f64::NAN,
                            ..fix(ns, 7.1, crate::msg::fix_quality::RTK_FIXED, 0.01)
                        });
                        est.on_gps(&fix(
                            ns,
                            7.1,
                            crate::msg::fix_quality::RTK_FIXED,
                            f64::INFINITY,
                        ));
                    }
                    if i % 20 == 0 {
                        est.on_gps(&fix(
                            ns,
                            7.1 + 0.01 * i as f64,
                            crate::msg::fix_quality::RTK_FIXED,
                            0.01,
                        ));
                    }
                }
                let tick = crate::msg::TickMsg {
                    valid_ns: 990_000_000,
                    ..Default::default()
                };
                (est.pose_for_tick(&tick), est.rejected)
            };
            let (clean, none) = run(false);
            let (poisoned, rejected) = run(true);
            assert_eq!(none, 0);
            assert_eq!(rejected, 40, "{kind}");
            assert!(crate::msg::Stamped::is_finite(&clean));
            assert_eq!(
                (clean.x, clean.y, clean.theta),
                (poisoned.x, poisoned.y, poisoned.theta),
                "{kind}"
            );
        }
    }
}
