//! Local east/north ↔ WGS84 geodetic coordinates near an origin.
//!
//! Small-area approximation with the WGS84 radii of curvature at the origin:
//! `lat = lat0 + north / M(lat0)`, `lon = lon0 + east / (N(lat0)·cos lat0)`, where
//! `M = a(1−e²)/(1−e² sin²φ)^{3/2}` (meridian) and `N = a/(1−e² sin²φ)^{1/2}` (prime vertical).
//! Over a field (≤ 1 km) the error is below a millimetre per metre squared of offset / R,
//! i.e. < 0.1 m at 1 km; the views in the log need no more. The NMEA device issue brings the
//! exact geodetic ↔ ECEF ↔ ENU chain.

/// WGS84 semi-major axis (m).
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 first eccentricity squared.
pub const WGS84_E2: f64 = 6.694_379_990_141_33e-3;

/// Latitude and longitude (degrees) of a point `east`, `north` metres from the origin.
pub fn enu_to_lat_lon(lat0_deg: f64, lon0_deg: f64, east: f64, north: f64) -> (f64, f64) {
    let phi = lat0_deg.to_radians();
    let w = 1.0 - WGS84_E2 * phi.sin().powi(2);
    let m = WGS84_A * (1.0 - WGS84_E2) / w.powf(1.5);
    let n = WGS84_A / w.sqrt();
    (
        lat0_deg + (north / m).to_degrees(),
        lon0_deg + (east / (n * phi.cos())).to_degrees(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_degree_of_latitude_at_45_degrees() {
        // The meridian radius at 45° is 6 367 381.8 m, so 1° of latitude there is
        // 111 132.95 m (standard geodesy tables).
        let (lat, lon) = enu_to_lat_lon(45.0, 10.0, 0.0, 111_132.95);
        assert!((lat - 46.0).abs() < 2e-5, "{lat}");
        assert_eq!(lon, 10.0);
        // 1° of longitude at the equator is a = 111 319.49 m.
        let (_, lon) = enu_to_lat_lon(0.0, 0.0, 111_319.49, 0.0);
        assert!((lon - 1.0).abs() < 1e-7, "{lon}");
    }
}
