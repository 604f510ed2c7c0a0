//! `--param key=lo..hi`: one tuned parameter and the map between its range and the unit
//! interval the search works in.

use crate::error::Error;
use serde::Serialize;

/// A range whose ends differ by this factor or more is searched on a log scale.
pub const LOG_SCALE_RATIO: f64 = 10.0;

/// One tuned parameter.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Param {
    /// Config key, e.g. `controller.k1`.
    pub key: String,
    pub lo: f64,
    pub hi: f64,
    /// Searched on a log scale (the range spans a decade or more, both ends positive).
    pub log: bool,
}

impl Param {
    /// Parses `key=lo..hi`.
    ///
    /// ```
    /// use furrow_analysis::tune::param::Param;
    /// let p = Param::parse("controller.k1=0.1..10").unwrap();
    /// assert!(p.log && p.lo == 0.1 && p.hi == 10.0);
    /// assert!((p.value(0.5) - 1.0).abs() < 1e-12); // the geometric middle
    /// assert!(Param::parse("controller.k1=2..1").unwrap_err().to_string().contains("inverted"));
    /// ```
    pub fn parse(spec: &str) -> Result<Param, Error> {
        let bad = |why: &str| {
            Error::Usage(format!(
                "--param {spec:?}: {why} (write key=lo..hi, e.g. controller.k1=0.1..10)"
            ))
        };
        let (key, range) = spec.split_once('=').ok_or_else(|| bad("no '='"))?;
        let key = key.trim();
        if key.is_empty() || !key.contains('.') {
            return Err(bad("the key must name a config field, section.field"));
        }
        let (a, b) = range
            .split_once("..")
            .ok_or_else(|| bad("no '..' in the range"))?;
        let num = |t: &str| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("{:?} is not a finite number", t.trim())))
        };
        let (lo, hi) = (num(a)?, num(b)?);
        if lo > hi {
            return Err(bad(&format!("the range {lo}..{hi} is inverted")));
        }
        if lo == hi {
            return Err(bad(&format!("the range {lo}..{hi} is empty")));
        }
        Ok(Param {
            key: key.to_string(),
            lo,
            hi,
            log: lo > 0.0 && hi / lo >= LOG_SCALE_RATIO,
        })
    }

    /// The value at `u` in `[0, 1]` of the range.
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log {
            (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + u * (self.hi - self.lo)
        }
    }

    /// Where `v` lies in the range, clamped to `[0, 1]`.
    pub fn unit(&self, v: f64) -> f64 {
        let u = if self.log {
            (v.max(f64::MIN_POSITIVE).ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        u.clamp(0.0, 1.0)
    }
}

/// `y` folded into `[0, 1]` by reflection at both ends: the search distribution is unbounded,
/// the parameters are not, and a reflected step is still a step of the same size.
pub fn reflect(y: f64) -> f64 {
    let t = y.rem_euclid(2.0);
    if t > 1.0 {
        2.0 - t
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_narrow_or_signed_range_is_linear_and_maps_back() {
        let p = Param::parse("controller.phi=0.05..0.4").unwrap();
        assert!(!p.log);
        for u in [0.0, 0.3, 1.0] {
            assert!((p.unit(p.value(u)) - u).abs() < 1e-12);
        }
        assert!(!Param::parse("start.y_m=-1..1").unwrap().log);
    }

    #[test]
    fn bad_specs_say_what_is_wrong() {
        for (spec, why) in [
            ("controller.k1", "no '='"),
            ("k1=1..2", "section.field"),
            ("controller.k1=1", "no '..'"),
            ("controller.k1=1..x", "not a finite number"),
            ("controller.k1=1..1", "empty"),
            ("controller.k1=3..1", "inverted"),
        ] {
            let e = Param::parse(spec).unwrap_err().to_string();
            assert!(e.contains(why), "{spec}: {e}");
        }
    }

    #[test]
    fn reflection_folds_the_line_onto_the_unit_interval() {
        for (y, u) in [
            (0.25, 0.25),
            (1.25, 0.75),
            (-0.25, 0.25),
            (2.5, 0.5),
            (-1.5, 0.5),
        ] {
            assert!((reflect(y) - u).abs() < 1e-12, "{y}");
        }
    }
}
