//! Settling time: the first time after which `|cross-track|` stays inside a band.

/// The settling time for `band` (m): the time of the sample after the last sample with
/// `|e| ≥ band`, i.e. the first `t*` with `|e(t)| < band` for every sample `t ≥ t*`.
/// `None` when the last sample is outside the band (not settled by the end); the first
/// sample's time when every sample is inside. `t` and `e` have the same length.
pub fn settling_time(t: &[f64], e: &[f64], band: f64) -> Option<f64> {
    let n = t.len().min(e.len());
    if n == 0 {
        return None;
    }
    match (0..n).rev().find(|&i| !(e[i].abs() < band)) {
        None => Some(t[0]),
        Some(i) if i + 1 < n => Some(t[i + 1]),
        Some(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_time_after_the_last_excursion() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        // Outside at t = 0 and again at t = 2 (NaN counts as outside): settled at 3.
        assert_eq!(
            settling_time(&t, &[0.5, 0.01, f64::NAN, 0.01, 0.0], 0.05),
            Some(3.0)
        );
        assert_eq!(settling_time(&t, &[0.0; 5], 0.05), Some(0.0));
        assert_eq!(settling_time(&t, &[0.0, 0.0, 0.0, 0.0, 0.2], 0.05), None);
        assert_eq!(settling_time(&[], &[], 0.05), None);
    }
}
