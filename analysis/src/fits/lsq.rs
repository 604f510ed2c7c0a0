//! Ordinary least squares with faer's QR decomposition, with the statistics a fit is judged by.
//!
//! For `y = X·β + ε` (`n` rows, `p` columns): `β̂ = argmin ‖y − Xβ‖²` from the thin QR
//! factorisation `X = Q·R`; residuals `r = y − Xβ̂`; `σ̂² = Σr²/(n − p)`; the standard errors are
//! `√diag(σ̂²·(XᵀX)⁻¹)` with `(XᵀX)⁻¹ = R⁻¹R⁻ᵀ`; `R² = 1 − Σr²/Σ(y − ȳ)²` (with an intercept
//! column; without one, the same formula is reported and may be negative).
//!
//! Shapes and values are checked before faer sees them (faer asserts on bad shapes): at least
//! `p + 1` rows, every value finite, and `R` not singular (collinear regressors are an error that
//! names the column).

use crate::error::Error;
use faer::linalg::solvers::SolveLstsq;
use faer::Mat;
use serde::Serialize;

/// A fitted linear model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinearFit {
    /// Names of the regressors, in the order of `coefficients`.
    pub terms: Vec<String>,
    pub coefficients: Vec<f64>,
    pub std_errors: Vec<f64>,
    pub r_squared: f64,
    /// Samples used.
    pub n: u64,
    /// Residual mean, population std, RMS and max |r|.
    pub residual_mean: f64,
    pub residual_std: f64,
    pub residual_rms: f64,
    pub residual_max_abs: f64,
    /// The coefficients' covariance `σ²·(XᵀX)⁻¹` (row-major, `p × p`), for quantities derived
    /// from several coefficients; not written to `summary.json` (the standard errors are).
    #[serde(skip)]
    pub covariance: Vec<Vec<f64>>,
}

impl LinearFit {
    /// The coefficient of `term`.
    pub fn coef(&self, term: &str) -> Option<f64> {
        self.terms
            .iter()
            .position(|t| t == term)
            .map(|i| self.coefficients[i])
    }

    /// The standard error of `term`.
    pub fn se(&self, term: &str) -> Option<f64> {
        self.terms
            .iter()
            .position(|t| t == term)
            .map(|i| self.std_errors[i])
    }
}

/// Fits `y` on the columns `x` (each `x[j]` as long as `y`), named `terms`.
pub fn fit(terms: &[&str], x: &[Vec<f64>], y: &[f64]) -> Result<LinearFit, Error> {
    let p = x.len();
    let n = y.len();
    if p == 0 || terms.len() != p {
        return Err(Error::Fit(format!(
            "least squares needs one name per regressor: {} names, {p} columns",
            terms.len()
        )));
    }
    if let Some((j, c)) = x.iter().enumerate().find(|(_, c)| c.len() != n) {
        return Err(Error::Fit(format!(
            "regressor `{}` has {} values but y has {n}",
            terms[j],
            c.len()
        )));
    }
    if n < p + 1 {
        return Err(Error::Fit(format!(
            "{n} samples are too few to fit {p} coefficients with an error estimate (need {})",
            p + 1
        )));
    }
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(Error::Fit(format!("y[{i}] is not finite")));
    }
    for (j, c) in x.iter().enumerate() {
        if let Some(i) = c.iter().position(|v| !v.is_finite()) {
            return Err(Error::Fit(format!(
                "regressor `{}` is not finite at sample {i}",
                terms[j]
            )));
        }
    }
    let a = Mat::<f64>::from_fn(n, p, |i, j| x[j][i]);
    let b = Mat::<f64>::from_fn(n, 1, |i, _| y[i]);
    let qr = a.qr();
    let r = qr.thin_R();
    let scale = (0..p).map(|j| r[(j, j)].abs()).fold(0.0, f64::max);
    for j in 0..p {
        if !(r[(j, j)].abs() > 1e-10 * scale.max(f64::MIN_POSITIVE)) {
            return Err(Error::Fit(format!(
                "regressor `{}` is (nearly) a combination of the others: the data do not \
                 separate its effect (drive with more varied speed and turning)",
                terms[j]
            )));
        }
    }
    let beta = qr.solve_lstsq(&b);
    let coef: Vec<f64> = (0..p).map(|j| beta[(j, 0)]).collect();
    let res: Vec<f64> = (0..n)
        .map(|i| y[i] - (0..p).map(|j| x[j][i] * coef[j]).sum::<f64>())
        .collect();
    let rss: f64 = res.iter().map(|r| r * r).sum();
    let ybar = y.iter().sum::<f64>() / n as f64;
    let tss: f64 = y.iter().map(|v| (v - ybar) * (v - ybar)).sum();
    let sigma2 = rss / (n - p) as f64;
    // R⁻¹ by back substitution (R is p×p upper triangular); (XᵀX)⁻¹ = R⁻¹·R⁻ᵀ, so
    // diag = row sums of squares of R⁻¹.
    let mut rinv = vec![vec![0.0; p]; p];
    #[allow(clippy::needless_range_loop)] // triangular index arithmetic reads best as indices
    for c in 0..p {
        for i in (0..=c).rev() {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in i + 1..=c {
                s -= r[(i, k)] * rinv[k][c];
            }
            rinv[i][c] = s / r[(i, i)];
        }
    }
    // (XᵀX)⁻¹ = R⁻¹·R⁻ᵀ: entry (i, j) is the dot product of rows i and j of R⁻¹.
    let covariance: Vec<Vec<f64>> = (0..p)
        .map(|i| {
            (0..p)
                .map(|j| sigma2 * (0..p).map(|k| rinv[i][k] * rinv[j][k]).sum::<f64>())
                .collect()
        })
        .collect();
    let se: Vec<f64> = (0..p).map(|i| covariance[i][i].sqrt()).collect();
    let nf = n as f64;
    let mean = res.iter().sum::<f64>() / nf;
    Ok(LinearFit {
        terms: terms.iter().map(|s| s.to_string()).collect(),
        coefficients: coef,
        std_errors: se,
        // R² compares with the intercept-only model, so that model itself has R² = 0 (not
        // the rounding noise of 1 − rss/tss).
        r_squared: if p == 1 && x[0].iter().all(|&v| v == x[0][0]) {
            0.0
        } else if tss > 0.0 {
            1.0 - rss / tss
        } else {
            f64::NAN
        },
        n: n as u64,
        residual_mean: mean,
        residual_std: (res.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / nf).sqrt(),
        residual_rms: (rss / nf).sqrt(),
        residual_max_abs: res.iter().map(|r| r.abs()).fold(0.0, f64::max),
        covariance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_line_and_known_standard_errors() {
        // y = 2 + 3x exactly: coefficients exact, residuals 0, R² = 1.
        let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|x| 2.0 + 3.0 * x).collect();
        let f = fit(&["1", "x"], &[vec![1.0; 10], x.clone()], &y).unwrap();
        assert!((f.coefficients[0] - 2.0).abs() < 1e-12 && (f.coefficients[1] - 3.0).abs() < 1e-12);
        assert!(f.residual_rms < 1e-12 && (f.r_squared - 1.0).abs() < 1e-12);
        // Alternating ±1 noise on x = 0..9 (mean 0, Σr² ≈ 10 after the fit): the slope's
        // standard error is σ̂/√Σ(x − x̄)², Σ(x − x̄)² = 82.5, checked against that formula.
        let yn: Vec<f64> = y
            .iter()
            .enumerate()
            .map(|(i, v)| v + if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let f = fit(&["1", "x"], &[vec![1.0; 10], x.clone()], &yn).unwrap();
        let rss: f64 = (0..10)
            .map(|i| yn[i] - f.coefficients[0] - f.coefficients[1] * x[i])
            .map(|r| r * r)
            .sum();
        let expect = (rss / 8.0 / 82.5).sqrt();
        assert!(
            (f.std_errors[1] - expect).abs() < 1e-12,
            "{} vs {expect}",
            f.std_errors[1]
        );
    }

    #[test]
    fn bad_shapes_and_collinear_columns_are_errors() {
        assert!(fit(&["a"], &[vec![1.0, 2.0]], &[1.0, 2.0, 3.0]).is_err());
        assert!(fit(&["a", "b"], &[vec![1.0; 2], vec![2.0; 2]], &[1.0, 2.0]).is_err());
        let e = fit(&["a", "b"], &[vec![1.0; 5], vec![2.0; 5]], &[1.0; 5])
            .unwrap_err()
            .to_string();
        assert!(e.to_string().contains("`b`"), "{e}");
        assert!(fit(&["a"], &[vec![1.0, f64::NAN, 1.0]], &[1.0; 3]).is_err());
    }
}
