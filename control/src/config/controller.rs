//! `[controller]`: the control law and its gains.

use serde::{Deserialize, Serialize};

use crate::error::{positive, Error};

/// Which control law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    Xue2018,
    Smc,
    SmcAdaptive,
    Kanayama,
    PurePursuit,
    Stanley,
}

impl ControllerKind {
    /// Every law, in the order the docs list them.
    pub const ALL: [ControllerKind; 6] = [
        ControllerKind::Xue2018,
        ControllerKind::Smc,
        ControllerKind::SmcAdaptive,
        ControllerKind::Kanayama,
        ControllerKind::PurePursuit,
        ControllerKind::Stanley,
    ];

    /// The law named `name` (as in `controller.kind`).
    ///
    /// ```
    /// use furrow_control::config::ControllerKind;
    /// assert_eq!(ControllerKind::from_name("smc"), Some(ControllerKind::Smc));
    /// assert_eq!(ControllerKind::from_name("lqr"), None);
    /// ```
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The name in `controller.kind`.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Xue2018 => "xue2018",
            ControllerKind::Smc => "smc",
            ControllerKind::SmcAdaptive => "smc_adaptive",
            ControllerKind::Kanayama => "kanayama",
            ControllerKind::PurePursuit => "pure_pursuit",
            ControllerKind::Stanley => "stanley",
        }
    }
}

/// `switching` of the sliding-mode laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SwitchingKind {
    /// The literal `sgn(s)`.
    Sign,
    /// Boundary layer `sat(s/φ)`.
    Sat,
}

/// `[controller]`: the law and its gains. Gains of other laws may stay in the table, so that
/// `--set controller.kind=smc` switches law without editing the file; `k1`, `k2`, `k3` mean the
/// same thing (switching, reaching and along-track gain) in `xue2018` and `smc`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    pub kind: ControllerKind,
    pub k1: Option<f64>,
    pub k2: Option<f64>,
    pub k3: Option<f64>,
    pub switching: Option<SwitchingKind>,
    /// Boundary-layer width φ (rad) for `switching = "sat"`.
    pub phi: Option<f64>,
    /// `smc`: lateral weight c of the surface θ_e + arctan(c·y_e) (1/m).
    pub c: Option<f64>,
    /// `kanayama`: Kx (1/s), Ky (1/m²), Kθ (1/m).
    pub kx: Option<f64>,
    pub ky: Option<f64>,
    pub ktheta: Option<f64>,
    /// `pure_pursuit`: minimum look-ahead (m) and look-ahead time (s).
    pub lookahead_min_m: Option<f64>,
    pub lookahead_time_s: Option<f64>,
    /// `stanley`: cross-track gain k, softening speed k_s (m/s), heading-to-yaw-rate gain (1/s).
    pub k: Option<f64>,
    pub k_soft: Option<f64>,
    pub k_yaw: Option<f64>,
}

impl ControllerConfig {
    /// The switching function the sliding-mode laws use unless `switching` says otherwise
    /// (xue2018: the paper's literal sign; smc: the boundary layer); `None` for the others.
    pub fn default_switching(kind: ControllerKind) -> Option<SwitchingKind> {
        match kind {
            ControllerKind::Xue2018 => Some(SwitchingKind::Sign),
            ControllerKind::Smc | ControllerKind::SmcAdaptive => Some(SwitchingKind::Sat),
            _ => None,
        }
    }

    /// The gains the chosen law reads, by field name, in the order it reads them.
    pub fn gains(&self) -> Vec<(&'static str, Option<f64>)> {
        match self.kind {
            ControllerKind::Xue2018 => vec![("k1", self.k1), ("k2", self.k2), ("k3", self.k3)],
            ControllerKind::Smc | ControllerKind::SmcAdaptive => vec![
                ("k1", self.k1),
                ("k2", self.k2),
                ("k3", self.k3),
                ("c", self.c),
            ],
            ControllerKind::Kanayama => {
                vec![("kx", self.kx), ("ky", self.ky), ("ktheta", self.ktheta)]
            }
            ControllerKind::PurePursuit => vec![
                ("lookahead_min_m", self.lookahead_min_m),
                ("lookahead_time_s", self.lookahead_time_s),
            ],
            ControllerKind::Stanley => {
                vec![
                    ("k", self.k),
                    ("k_soft", self.k_soft),
                    ("k_yaw", self.k_yaw),
                ]
            }
        }
    }

    /// Every gain in the table, by its config key, whichever law reads it.
    fn all_gains(&self) -> [(&'static str, Option<f64>); 13] {
        [
            ("controller.k1", self.k1),
            ("controller.k2", self.k2),
            ("controller.k3", self.k3),
            ("controller.phi", self.phi),
            ("controller.c", self.c),
            ("controller.kx", self.kx),
            ("controller.ky", self.ky),
            ("controller.ktheta", self.ktheta),
            ("controller.lookahead_min_m", self.lookahead_min_m),
            ("controller.lookahead_time_s", self.lookahead_time_s),
            ("controller.k", self.k),
            ("controller.k_soft", self.k_soft),
            ("controller.k_yaw", self.k_yaw),
        ]
    }

    /// The gain named `field` (`k1`, `kx`, …: a name of [`Self::gains`]), to be set.
    pub fn gain_mut(&mut self, field: &str) -> Option<&mut Option<f64>> {
        Some(match field {
            "k1" => &mut self.k1,
            "k2" => &mut self.k2,
            "k3" => &mut self.k3,
            "phi" => &mut self.phi,
            "c" => &mut self.c,
            "kx" => &mut self.kx,
            "ky" => &mut self.ky,
            "ktheta" => &mut self.ktheta,
            "lookahead_min_m" => &mut self.lookahead_min_m,
            "lookahead_time_s" => &mut self.lookahead_time_s,
            "k" => &mut self.k,
            "k_soft" => &mut self.k_soft,
            "k_yaw" => &mut self.k_yaw,
            _ => return None,
        })
    }

    /// Checks every gain in the table, the chosen law's and the others': a gain kept for
    /// `--set controller.kind=…` must be one that law can run with, found now rather than when
    /// the law is switched to in the field.
    pub fn validate(&self) -> Result<(), Error> {
        for (field, v) in self.all_gains() {
            if let Some(v) = v {
                // A static name: a law built again while the robot drives allocates nothing.
                positive(field, v)?;
            }
        }
        Ok(())
    }
}
