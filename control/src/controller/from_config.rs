//! The `[controller]` section of a scenario turned into a control law, with each law's default
//! gains (the paper's for xue2018, Furrow's tuned ones for the others).

use super::{AnyController, Kanayama, PurePursuit, Smc, SmcAdaptive, Stanley, Switching, Xue2018};
use crate::config::{ControllerConfig, ControllerKind, SwitchingKind};
use crate::error::Error;

impl AnyController {
    /// The law a `[controller]` section describes; gains it leaves out take the law's
    /// defaults. The section is validated first, so an error names the field.
    ///
    /// ```
    /// use furrow_control::config::{ControllerConfig, ControllerKind};
    /// use furrow_control::controller::{AnyController, Xue2018};
    /// let mut c: ControllerConfig = toml::from_str("kind = \"xue2018\"").unwrap();
    /// assert!(matches!(
    ///     AnyController::from_config(&c).unwrap(),
    ///     AnyController::Xue2018(Xue2018 { k1: 50.0, k2: 1.0, k3: 50.0, .. })
    /// ));
    /// c.k1 = Some(-3.0);
    /// assert_eq!(
    ///     AnyController::from_config(&c).unwrap_err().to_string(),
    ///     "controller.k1 must be > 0, got -3"
    /// );
    /// ```
    pub fn from_config(c: &ControllerConfig) -> Result<Self, Error> {
        c.validate()?;
        use ControllerKind as K;
        // Every name below is in `default_gain`'s table for its law; the error guards that.
        let g = |kind: K, field: &str, v: Option<f64>| {
            v.or_else(|| default_gain(kind, field)).ok_or_else(|| {
                Error::invalid(format!(
                    "controller.{field}: {} has no default for it; set it",
                    kind.name()
                ))
            })
        };
        let switching = |kind: K| -> Result<Switching, Error> {
            let default = ControllerConfig::default_switching(c.kind).unwrap_or(SwitchingKind::Sat);
            Ok(match c.switching.unwrap_or(default) {
                SwitchingKind::Sign => Switching::Sign,
                SwitchingKind::Sat => Switching::Saturation {
                    phi: g(kind, "phi", c.phi)?,
                },
            })
        };
        // smc_adaptive is smc with slip compensation: the same gains.
        let smc = Smc {
            k1: g(K::Smc, "k1", c.k1)?,
            k2: g(K::Smc, "k2", c.k2)?,
            k3: g(K::Smc, "k3", c.k3)?,
            c: g(K::Smc, "c", c.c)?,
            switching: switching(K::Smc)?,
        };
        Ok(match c.kind {
            K::Xue2018 => AnyController::Xue2018(Xue2018 {
                k1: g(K::Xue2018, "k1", c.k1)?,
                k2: g(K::Xue2018, "k2", c.k2)?,
                k3: g(K::Xue2018, "k3", c.k3)?,
                switching: switching(K::Xue2018)?,
            }),
            K::Smc => AnyController::Smc(smc),
            K::SmcAdaptive => AnyController::SmcAdaptive(SmcAdaptive { smc }),
            K::Kanayama => AnyController::Kanayama(Kanayama {
                kx: g(K::Kanayama, "kx", c.kx)?,
                ky: g(K::Kanayama, "ky", c.ky)?,
                ktheta: g(K::Kanayama, "ktheta", c.ktheta)?,
            }),
            K::PurePursuit => AnyController::PurePursuit(PurePursuit {
                lookahead_min_m: g(K::PurePursuit, "lookahead_min_m", c.lookahead_min_m)?,
                lookahead_time_s: g(K::PurePursuit, "lookahead_time_s", c.lookahead_time_s)?,
            }),
            K::Stanley => AnyController::Stanley(Stanley {
                k: g(K::Stanley, "k", c.k)?,
                k_soft: g(K::Stanley, "k_soft", c.k_soft)?,
                k_yaw: g(K::Stanley, "k_yaw", c.k_yaw)?,
            }),
        })
    }
}

/// The default of a gain `kind` reads when `[controller]` leaves it out (`phi`: the boundary
/// layer of the sliding-mode laws with `switching = "sat"`); `None` for a gain the law does not
/// read. The paper's gains for xue2018 (k1 = 50, k2 = 1, k3 = 50); Furrow's tuned ones for the
/// others.
///
/// ```
/// use furrow_control::config::ControllerKind;
/// use furrow_control::controller::default_gain;
/// assert_eq!(default_gain(ControllerKind::Xue2018, "k1"), Some(50.0));
/// assert_eq!(default_gain(ControllerKind::Kanayama, "k1"), None);
/// ```
pub fn default_gain(kind: ControllerKind, field: &str) -> Option<f64> {
    use ControllerKind as K;
    Some(match (kind, field) {
        (K::Xue2018, "k1") => 50.0,
        (K::Xue2018, "k2") => 1.0,
        (K::Xue2018, "k3") => 50.0,
        (K::Xue2018, "phi") => 0.05,
        (K::Smc | K::SmcAdaptive, "k1") => 0.5,
        (K::Smc | K::SmcAdaptive, "k2" | "k3" | "c") => 2.0,
        (K::Smc | K::SmcAdaptive, "phi") => 0.1,
        (K::Kanayama, "kx") => 1.0,
        (K::Kanayama, "ky" | "ktheta") => 4.0,
        (K::PurePursuit, "lookahead_min_m") => 0.5,
        (K::PurePursuit, "lookahead_time_s") => 1.0,
        (K::Stanley, "k") => 1.0,
        (K::Stanley, "k_soft") => 0.5,
        (K::Stanley, "k_yaw") => 2.0,
        _ => return None,
    })
}
