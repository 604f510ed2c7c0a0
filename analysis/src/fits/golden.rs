//! Golden-section search: the minimum of a unimodal function of one variable on a bracket,
//! for the fits with one nonlinear parameter (the Student-t's degrees of freedom, a motor's
//! time constant).

/// Minimises `f` on `[a, b]` in `iters` steps, each shrinking the bracket by `(√5 − 1)/2`.
/// `f` returns the value to minimise and whatever goes with it; the better of the two final
/// interior points is returned as `(x, value, extra)`.
///
/// ```
/// use furrow_analysis::fits::golden::golden_min;
/// let (x, v, _) = golden_min(|x| ((x - 2.0) * (x - 2.0), ()), 0.0, 5.0, 60);
/// assert!((x - 2.0).abs() < 1e-9 && v < 1e-18);
/// ```
pub fn golden_min<T>(
    f: impl Fn(f64) -> (f64, T),
    mut a: f64,
    mut b: f64,
    iters: usize,
) -> (f64, f64, T) {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iters {
        if fc.0 < fd.0 {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    if fc.0 < fd.0 {
        (c, fc.0, fc.1)
    } else {
        (d, fd.0, fd.1)
    }
}
