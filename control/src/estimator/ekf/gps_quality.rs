//! The σ of a GPS fix from its NMEA quality and the receiver's own estimate.

use crate::msg::fix_quality;

/// The GPS quality hook: the σ (m) to use for a fix of NMEA GGA `quality` with the receiver's
/// own estimate `gst_sigma_m` (GST; NaN or ≤ 0 when the receiver gives none), falling back to
/// `configured_sigma_m`. `None` for "no fix" and unknown quality codes, which must not be
/// offered to [`Ekf::update_gps`](super::Ekf::update_gps).
///
/// ```
/// use furrow_control::estimator::ekf::gps_sigma;
/// use furrow_control::msg::fix_quality;
/// assert_eq!(gps_sigma(fix_quality::RTK_FIXED, 0.02, 0.5), Some(0.02));
/// assert_eq!(gps_sigma(fix_quality::GPS, f64::NAN, 2.5), Some(2.5));
/// assert_eq!(gps_sigma(fix_quality::NONE, 0.02, 0.5), None);
/// ```
pub fn gps_sigma(quality: u32, gst_sigma_m: f64, configured_sigma_m: f64) -> Option<f64> {
    match quality {
        fix_quality::GPS | fix_quality::DGPS | fix_quality::RTK_FIXED | fix_quality::RTK_FLOAT => {
            if gst_sigma_m.is_finite() && gst_sigma_m > 0.0 {
                Some(gst_sigma_m)
            } else if configured_sigma_m.is_finite() && configured_sigma_m > 0.0 {
                Some(configured_sigma_m)
            } else {
                None
            }
        }
        _ => None,
    }
}

/// σ (m) per axis of a fix without GST, by NMEA GGA quality: RTK fixed 2 cm, float 25 cm,
/// DGPS 0.5 m, others 2 m (typical receiver specifications).
pub fn typical_gps_sigma_m(quality: u32) -> f64 {
    use crate::msg::fix_quality as f;
    match quality {
        f::RTK_FIXED => 0.02,
        f::RTK_FLOAT => 0.25,
        f::DGPS => 0.5,
        _ => 2.0,
    }
}
