//! Exact WGS84 geodesy: geodetic ↔ ECEF ↔ local ENU (east/north/up) frames.
//!
//! Ellipsoid: `a = 6 378 137 m`, `f = 1/298.257223563`, `b = a(1−f)`, `e² = f(2−f)`,
//! `e'² = e²/(1−e²)`. Angles in the public API are degrees, lengths metres.

use nalgebra::{Matrix3, Vector3};

/// WGS84 semi-major axis `a` (m).
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening `f = 1/298.257223563`.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 semi-minor axis `b = a(1−f)` (m).
pub const WGS84_B: f64 = WGS84_A * (1.0 - WGS84_F);
/// WGS84 first eccentricity squared `e² = f(2−f)`.
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS84 second eccentricity squared `e'² = e²/(1−e²) = (a²−b²)/b²`.
pub const WGS84_EP2: f64 = WGS84_E2 / (1.0 - WGS84_E2);

/// Prime-vertical radius of curvature `N = a/√(1−e² sin²φ)`.
fn prime_vertical_radius(sin_phi: f64) -> f64 {
    WGS84_A / (1.0 - WGS84_E2 * sin_phi * sin_phi).sqrt()
}

/// Geodetic (latitude °, longitude °, ellipsoidal height m) → ECEF (m).
///
/// `N = a/√(1−e² sin²φ)`; `X = (N+h) cosφ cosλ`, `Y = (N+h) cosφ sinλ`,
/// `Z = (N(1−e²)+h) sinφ`.
pub fn geodetic_to_ecef(lat_deg: f64, lon_deg: f64, h_m: f64) -> Vector3<f64> {
    let (sp, cp) = lat_deg.to_radians().sin_cos();
    let (sl, cl) = lon_deg.to_radians().sin_cos();
    let n = prime_vertical_radius(sp);
    Vector3::new(
        (n + h_m) * cp * cl,
        (n + h_m) * cp * sl,
        (n * (1.0 - WGS84_E2) + h_m) * sp,
    )
}

/// ECEF (m) → geodetic (latitude °, longitude °, ellipsoidal height m).
///
/// Bowring's method, iterated to convergence: with `p = √(X²+Y²)`, start from the reduced
/// latitude `tan β = (a/b)·Z/p`, then repeat
/// `tan φ = (Z + e'² b sin³β) / (p − e² a cos³β)`, `tan β = (1−f) tan φ`
/// until φ changes by less than 1e-15 rad (two or three rounds on Earth).
/// `λ = atan2(Y, X)`. Height by the form valid everywhere, poles included:
/// `h = p cosφ + Z sinφ − a√(1−e² sin²φ)` (= `p cosφ + Z sinφ − a²/N`).
pub fn ecef_to_geodetic(ecef: &Vector3<f64>) -> (f64, f64, f64) {
    let (x, y, z) = (ecef.x, ecef.y, ecef.z);
    let p = x.hypot(y);
    let lon = y.atan2(x);
    let mut beta = (WGS84_A * z).atan2(WGS84_B * p);
    let mut phi = beta;
    for _ in 0..16 {
        let (sb, cb) = beta.sin_cos();
        let next =
            (z + WGS84_EP2 * WGS84_B * sb * sb * sb).atan2(p - WGS84_E2 * WGS84_A * cb * cb * cb);
        let done = (next - phi).abs() < 1e-15;
        phi = next;
        beta = ((1.0 - WGS84_F) * phi.sin()).atan2(phi.cos());
        if done {
            break;
        }
    }
    let (sp, cp) = phi.sin_cos();
    let h = p * cp + z * sp - WGS84_A * (1.0 - WGS84_E2 * sp * sp).sqrt();
    (phi.to_degrees(), lon.to_degrees(), h)
}

/// A local east/north/up tangent frame at a geodetic origin.
///
/// ECEF → ENU rotation `R` has rows `e = (−sinλ, cosλ, 0)`,
/// `n = (−sinφ cosλ, −sinφ sinλ, cosφ)`, `u = (cosφ cosλ, cosφ sinλ, sinφ)`;
/// `enu = R (X − X₀)` and `X = X₀ + Rᵀ enu`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    origin_ecef: Vector3<f64>,
    rot: Matrix3<f64>,
}

impl LocalFrame {
    /// Frame at latitude/longitude (°) and ellipsoidal height (m).
    pub fn new(lat0_deg: f64, lon0_deg: f64, h0_m: f64) -> Self {
        let (sp, cp) = lat0_deg.to_radians().sin_cos();
        let (sl, cl) = lon0_deg.to_radians().sin_cos();
        #[rustfmt::skip]
        let rot = Matrix3::new(
            -sl,       cl,       0.0,
            -sp * cl, -sp * sl,  cp,
             cp * cl,  cp * sl,  sp,
        );
        Self {
            origin_ecef: geodetic_to_ecef(lat0_deg, lon0_deg, h0_m),
            rot,
        }
    }

    /// Origin in ECEF (m).
    pub fn origin_ecef(&self) -> Vector3<f64> {
        self.origin_ecef
    }

    /// ECEF (m) → ENU (m): `enu = R (X − X₀)`.
    pub fn ecef_to_enu(&self, ecef: &Vector3<f64>) -> Vector3<f64> {
        self.rot * (ecef - self.origin_ecef)
    }

    /// ENU (m) → ECEF (m): `X = X₀ + Rᵀ enu`.
    pub fn enu_to_ecef(&self, enu: &Vector3<f64>) -> Vector3<f64> {
        self.origin_ecef + self.rot.transpose() * enu
    }

    /// Geodetic (°, °, m) → ENU (m).
    pub fn to_enu(&self, lat_deg: f64, lon_deg: f64, h_m: f64) -> Vector3<f64> {
        self.ecef_to_enu(&geodetic_to_ecef(lat_deg, lon_deg, h_m))
    }

    /// ENU (m) → geodetic (°, °, m).
    pub fn from_enu(&self, enu: &Vector3<f64>) -> (f64, f64, f64) {
        ecef_to_geodetic(&self.enu_to_ecef(enu))
    }
}

/// Latitude and longitude (degrees) of the point `east`, `north` metres from the origin in
/// the origin's tangent plane (origin height 0, up 0), exact via [`LocalFrame`].
pub fn enu_to_lat_lon(lat0_deg: f64, lon0_deg: f64, east: f64, north: f64) -> (f64, f64) {
    let (lat, lon, _) =
        LocalFrame::new(lat0_deg, lon0_deg, 0.0).from_enu(&Vector3::new(east, north, 0.0));
    (lat, lon)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dms(d: f64, m: f64, s: f64) -> f64 {
        d + m / 60.0 + s / 3600.0
    }

    #[test]
    fn epsg_guidance_note_7_2_geographic_to_geocentric() {
        // IOGP/EPSG Guidance Note 7-2, §2.2.1 (EPSG method 9602) worked example, WGS 84:
        // 53°48'33.82"N, 2°07'46.38"E, h = 73.0 m → X = 3771793.968, Y = 140253.342,
        // Z = 5124304.349 m.
        let (lat, lon) = (dms(53.0, 48.0, 33.82), dms(2.0, 7.0, 46.38));
        let x = geodetic_to_ecef(lat, lon, 73.0);
        let want = Vector3::new(3_771_793.968, 140_253.342, 5_124_304.349);
        assert!((x - want).abs().max() < 1e-3, "{x} vs {want}");
        // Back from our ECEF: 1e-9° and 1 mm.
        let (la, lo, h) = ecef_to_geodetic(&x);
        assert!((la - lat).abs() < 1e-9, "{la}");
        assert!((lo - lon).abs() < 1e-9, "{lo}");
        assert!((h - 73.0).abs() < 1e-3, "{h}");
        // Back from the published (mm-rounded) ECEF, as in the note's reverse example: the
        // 0.5 mm rounding alone is ~5e-9°, so check 1e-8° (≈1 mm) and 1 mm in height.
        let (la, lo, h) = ecef_to_geodetic(&want);
        assert!((la - lat).abs() < 1e-8, "{la}");
        assert!((lo - lon).abs() < 1e-8, "{lo}");
        assert!((h - 73.0).abs() < 1e-3, "{h}");
    }

    #[test]
    fn equator_and_pole() {
        // Definitions: (0,0,0) lies at (a,0,0); the north pole at (0,0,b).
        let x = geodetic_to_ecef(0.0, 0.0, 0.0);
        assert!(
            (x - Vector3::new(WGS84_A, 0.0, 0.0)).abs().max() < 1e-6,
            "{x}"
        );
        let x = geodetic_to_ecef(90.0, 0.0, 0.0);
        assert!(
            (x - Vector3::new(0.0, 0.0, WGS84_B)).abs().max() < 1e-6,
            "{x}"
        );
        let (lat, _, h) = ecef_to_geodetic(&Vector3::new(0.0, 0.0, -WGS84_B - 5.0));
        assert!(
            (lat + 90.0).abs() < 1e-12 && (h - 5.0).abs() < 1e-6,
            "{lat} {h}"
        );
    }

    #[test]
    fn round_trip_grid() {
        let lats = [
            -90.0, -89.9, -75.0, -45.0, -10.0, 0.0, 0.5, 30.0, 53.8, 60.0, 89.9, 90.0,
        ];
        for &lat in &lats {
            for &lon in &[-179.5, -60.0, 0.0, 2.13, 120.0, 180.0] {
                for &h in &[-100.0, 0.0, 73.0, 1000.0, 10_000.0] {
                    let (la, lo, hh) = ecef_to_geodetic(&geodetic_to_ecef(lat, lon, h));
                    assert!((la - lat).abs() < 1e-9, "lat {lat} {lon} {h}: {la}");
                    assert!((hh - h).abs() < 1e-3, "h {lat} {lon} {h}: {hh}");
                    if lat.abs() < 90.0 {
                        let dl = (lo - lon + 540.0).rem_euclid(360.0) - 180.0;
                        assert!(dl.abs() < 1e-9, "lon {lat} {lon} {h}: {lo}");
                    }
                }
            }
        }
    }

    #[test]
    fn unit_offsets_map_to_enu_axes() {
        // 1 m along the meridian is 1/M rad of latitude, 1 m along the parallel is
        // 1/(N cosφ) rad of longitude; the tangent plane departs from the ellipsoid by
        // d²/2R ≈ 8e-8 m at 1 m, well inside 1e-6 m.
        let (lat0, lon0, h0) = (52.2, 5.1, 20.0);
        let f = LocalFrame::new(lat0, lon0, h0);
        let phi: f64 = f64::to_radians(lat0);
        let w = 1.0 - WGS84_E2 * phi.sin().powi(2);
        let m = WGS84_A * (1.0 - WGS84_E2) / w.powf(1.5) + h0;
        let n = WGS84_A / w.sqrt() + h0;
        let cases = [
            (
                f.to_enu(lat0 + (1.0 / m).to_degrees(), lon0, h0),
                Vector3::new(0.0, 1.0, 0.0),
            ),
            (
                f.to_enu(lat0, lon0 + (1.0 / (n * phi.cos())).to_degrees(), h0),
                Vector3::x(),
            ),
            (f.to_enu(lat0, lon0, h0 + 1.0), Vector3::z()),
        ];
        for (got, want) in cases {
            assert!((got - want).abs().max() < 1e-6, "{got} vs {want}");
        }
        let back = f.from_enu(&Vector3::new(0.0, 0.0, 1.0));
        assert!((back.0 - lat0).abs() < 1e-12 && (back.2 - h0 - 1.0).abs() < 1e-9);
    }

    #[test]
    fn enu_to_lat_lon_matches_small_area_formula() {
        // Small-area formula with the radii of curvature at the origin:
        // lat = lat0 + north/M, lon = lon0 + east/(N cos lat0),
        // M = a(1−e²)/(1−e² sin²φ)^{3/2}, N = a/(1−e² sin²φ)^{1/2}.
        for &(lat0, lon0) in &[(0.0, 0.0), (45.0, 10.0), (52.2, 5.1), (-33.9, 151.2)] {
            let phi: f64 = f64::to_radians(lat0);
            let w = 1.0 - WGS84_E2 * phi.sin().powi(2);
            let m = WGS84_A * (1.0 - WGS84_E2) / w.powf(1.5);
            let n = WGS84_A / w.sqrt();
            for &(e, nn) in &[(100.0, 0.0), (0.0, 100.0), (-100.0, 0.0), (0.0, -100.0)] {
                let (lat, lon) = enu_to_lat_lon(lat0, lon0, e, nn);
                let lat_s = lat0 + (nn / m).to_degrees();
                let lon_s = lon0 + (e / (n * phi.cos())).to_degrees();
                assert!((lat - lat_s).abs() < 1e-8, "{lat0}: {lat} vs {lat_s}");
                assert!((lon - lon_s).abs() < 1e-8, "{lat0}: {lon} vs {lon_s}");
            }
        }
    }
}
