//! The three controllers of the paper's comparison.

use std::fmt;
use std::str::FromStr;

use eddy_observer::ObserverKind;

/// `mpc` (no observer: measured pose, velocity through the water, d̂ = 0), `leso-mpc`,
/// `fteso-mpc`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    Mpc,
    LesoMpc,
    FtesoMpc,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 3] = [Self::FtesoMpc, Self::LesoMpc, Self::Mpc];

    /// The observer that feeds this controller.
    pub fn observer(self) -> ObserverKind {
        match self {
            Self::Mpc => ObserverKind::None,
            Self::LesoMpc => ObserverKind::Leso,
            Self::FtesoMpc => ObserverKind::Fteso,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Mpc => "mpc",
            Self::LesoMpc => "leso-mpc",
            Self::FtesoMpc => "fteso-mpc",
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ControllerKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown controller `{s}`: use mpc, leso-mpc or fteso-mpc"))
    }
}
