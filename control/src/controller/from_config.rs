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
        let switching = |phi_default: f64| {
            let default = ControllerConfig::default_switching(c.kind).unwrap_or(SwitchingKind::Sat);
            match c.switching.unwrap_or(default) {
                SwitchingKind::Sign => Switching::Sign,
                SwitchingKind::Sat => Switching::Saturation {
                    phi: c.phi.unwrap_or(phi_default),
                },
            }
        };
        // smc_adaptive is smc with slip compensation: the same gains.
        let smc = Smc {
            k1: c.k1.unwrap_or(0.5),
            k2: c.k2.unwrap_or(2.0),
            k3: c.k3.unwrap_or(2.0),
            c: c.c.unwrap_or(2.0),
            switching: switching(0.1),
        };
        Ok(match c.kind {
            // The paper's gains: k1 = 50, k2 = 1, k3 = 50.
            ControllerKind::Xue2018 => AnyController::Xue2018(Xue2018 {
                k1: c.k1.unwrap_or(50.0),
                k2: c.k2.unwrap_or(1.0),
                k3: c.k3.unwrap_or(50.0),
                switching: switching(0.05),
            }),
            ControllerKind::Smc => AnyController::Smc(smc),
            ControllerKind::SmcAdaptive => AnyController::SmcAdaptive(SmcAdaptive { smc }),
            ControllerKind::Kanayama => AnyController::Kanayama(Kanayama {
                kx: c.kx.unwrap_or(1.0),
                ky: c.ky.unwrap_or(4.0),
                ktheta: c.ktheta.unwrap_or(4.0),
            }),
            ControllerKind::PurePursuit => AnyController::PurePursuit(PurePursuit {
                lookahead_min_m: c.lookahead_min_m.unwrap_or(0.5),
                lookahead_time_s: c.lookahead_time_s.unwrap_or(1.0),
            }),
            ControllerKind::Stanley => AnyController::Stanley(Stanley {
                k: c.k.unwrap_or(1.0),
                k_soft: c.k_soft.unwrap_or(0.5),
                k_yaw: c.k_yaw.unwrap_or(2.0),
            }),
        })
    }
}
