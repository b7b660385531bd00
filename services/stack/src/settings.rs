//! The effective settings of a mission as the TOML of a scenario file, one comment per key
//! (unit, default, valid range): what `eddy config show` prints, the one place a user reads
//! them.
//!
//! Everything comes from one source: the values and the defaults are the settings structs'
//! own serde output (the scenario's and `Scenario::default()`'s), the units and ranges their
//! `KEYS` tables, which `validate()` quotes too. The text parses back into the same settings
//! (a test holds it to that for every built-in scenario and controller).
//!
//! Options, since TOML has no null: a number whose zero is "off" is written `0` for none
//! (`observer.d_hat_lowpass_tau`, `mpc.time_budget`, `mpc.limits.thrust_tau_s`,
//! `actuators.thrust_tau_s`); an unbounded rate is `inf` (`mpc.thrust_rate_max`);
//! `controller.velocity` left out is the controller's default, which this output prints
//! resolved.

use std::fmt::Write;

use eddy_model::settings::Key;
use eddy_model::{ActuatorDynamics, ActuatorLimits, PlantFactors};
use eddy_mpc::{AdaptiveWeights, CurrentEstimation, MpcConfig, SoftLimits};
use eddy_observer::ObserverConfig;

use crate::controller::ControllerKind;
use crate::navigation::NavigationSettings;
use crate::runner::MissionConfig;
use crate::scenario::{ControllerSettings, CurrentSpec, NoiseSpec, Scenario, SensorsSpec, ENERGY_KEYS};
use eddy_simulator::suite::{AhrsSpec, DepthSpec, DvlSpec, PositionSpec};

/// The tables of a scenario file in the order they are shown: the dotted path (`""`: the top
/// level, the mission) and the key table of the struct it deserializes into.
pub const TABLES: [(&str, &[Key]); 19] = [
    ("", Scenario::KEYS),
    ("current", CurrentSpec::KEYS),
    ("noise", NoiseSpec::KEYS),
    ("sensors", SensorsSpec::KEYS),
    ("sensors.dvl", DvlSpec::KEYS),
    ("sensors.ahrs", AhrsSpec::KEYS),
    ("sensors.depth", DepthSpec::KEYS),
    ("sensors.position", PositionSpec::KEYS),
    ("navigation", NavigationSettings::KEYS),
    ("energy", ENERGY_KEYS),
    ("plant", PlantFactors::KEYS),
    ("actuators", ActuatorDynamics::KEYS),
    ("controller", ControllerSettings::KEYS),
    ("mpc", MpcConfig::KEYS),
    ("mpc.weights", AdaptiveWeights::KEYS),
    ("mpc.soft", SoftLimits::KEYS),
    ("mpc.limits", ActuatorLimits::KEYS),
    ("observer", ObserverConfig::KEYS),
    ("estimator", CurrentEstimation::KEYS),
];

/// The settings `controller` flies `scenario` with, as a scenario: the scenario itself with
/// what the controller decides filled in (`controller.velocity`).
pub fn effective(scenario: &Scenario, controller: ControllerKind) -> Scenario {
    let mut s = scenario.clone();
    s.controller.velocity = Some(MissionConfig::new(scenario.clone(), controller).velocity);
    s
}

/// `scenario` as annotated TOML (see the module's doc); `header` lines go first, as comments.
pub fn to_toml(scenario: &Scenario, header: &[String]) -> String {
    let values = table_of(scenario);
    let defaults = table_of(&Scenario::default());
    let mut out = String::new();
    for line in header {
        let _ = writeln!(out, "# {line}");
    }
    for (path, keys) in TABLES {
        let Some(table) = lookup(&values, path) else { continue };
        let default = lookup(&defaults, path);
        if !path.is_empty() {
            let _ = writeln!(out, "\n[{path}]");
        }
        if path == "mpc" {
            let presets = MpcConfig::PRESETS.map(|p| format!("\"{p}\"")).join(" | ");
            let _ = writeln!(out, "# preset = {presets}: the values the keys start from; every key is set here");
        }
        for key in keys {
            let Some(value) = table.get(key.name) else { continue };
            let line = format!("{} = {}", key.name, inline(value));
            let default = default.and_then(|d| d.get(key.name)).map_or(String::new(), |d| {
                if d == value {
                    "; default".to_owned()
                } else {
                    format!("; default {}", inline(d))
                }
            });
            let _ = writeln!(out, "{line:<40} # {}{default}; {}", key.unit, key.range);
        }
    }
    out
}

/// The serde form of `scenario`, the table every line is read from.
fn table_of(scenario: &Scenario) -> toml::Table {
    toml::Table::try_from(scenario).expect("a scenario serializes to a table")
}

/// The table at the dotted `path` of `root` (`""`: `root`).
fn lookup<'a>(root: &'a toml::Table, path: &str) -> Option<&'a toml::Table> {
    path.split('.').filter(|p| !p.is_empty()).try_fold(root, |t, part| t.get(part)?.as_table())
}

/// A value on one line: tables inline.
fn inline(value: &toml::Value) -> String {
    match value {
        toml::Value::Table(t) => {
            let fields: Vec<_> = t.iter().map(|(k, v)| format!("{k} = {}", inline(v))).collect();
            format!("{{ {} }}", fields.join(", "))
        }
        toml::Value::Array(a) => format!("[{}]", a.iter().map(inline).collect::<Vec<_>>().join(", ")),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage::controller::VelocitySource;

    fn controllers() -> [ControllerKind; 3] {
        [ControllerKind::Mpc, ControllerKind::LesoMpc, ControllerKind::FtesoMpc]
    }

    #[test]
    fn the_output_parses_back_into_the_same_settings() {
        let paper = Scenario::from_toml("[mpc]\npreset = \"paper\"\n[observer]\nd_hat_lowpass_tau = 0\n").unwrap();
        let example = Scenario::from_toml(include_str!("../scenarios/example.toml")).unwrap();
        let remus =
            Scenario::from_toml("[sensors]\nprofile = \"remus100\"\nseed = 3\n[sensors.dvl]\nrate_hz = 4\n").unwrap();
        let mut scenarios: Vec<_> = Scenario::BUILTIN.iter().map(|n| Scenario::builtin(n).unwrap()).collect();
        scenarios.extend([Scenario::default(), paper, example, remus]);
        for s in &scenarios {
            for c in controllers() {
                let shown = effective(s, c);
                let text = to_toml(&shown, &["header".into()]);
                let back = Scenario::from_toml(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
                assert_eq!(back, shown, "{text}");
                let flown = |s: &Scenario| {
                    let m = MissionConfig::new(s.clone(), c);
                    (m.mpc, m.observer, m.speed, m.velocity)
                };
                assert_eq!(flown(&back), flown(s), "{text}");
            }
        }
    }

    #[test]
    fn every_key_has_one_line_with_its_unit_default_and_range() {
        for current in ["current30", "vortex"] {
            let s = effective(&Scenario::builtin(current).unwrap(), ControllerKind::FtesoMpc);
            let values = table_of(&s);
            for (path, keys) in TABLES {
                let table = lookup(&values, path).unwrap();
                let sub = |k: &str| {
                    TABLES.iter().any(|(p, _)| *p == if path.is_empty() { k.to_owned() } else { format!("{path}.{k}") })
                };
                let shown: Vec<_> = table.keys().filter(|k| !sub(k)).cloned().collect();
                for k in &shown {
                    assert!(keys.iter().any(|key| key.name == k), "{path}.{k} has no entry in its KEYS table");
                }
                if path != "current" {
                    assert_eq!(shown.len(), keys.len(), "{path}: {shown:?}");
                }
            }
        }
        let text = to_toml(&effective(&Scenario::builtin("current30").unwrap(), ControllerKind::FtesoMpc), &[]);
        assert!(text.contains("n_c = 5"), "{text}");
        let line = text.lines().find(|l| l.starts_with("thrust_max = 15.0")).unwrap();
        assert!(line.contains("# N; default; finite and > 0"), "{line}");
        let line = text.lines().find(|l| l.starts_with("depth_m = 50.0")).unwrap();
        assert!(line.contains("# m, positive down; default; 0 to 6000 m"), "{line}");
        let text = to_toml(&effective(&Scenario::builtin("vortex").unwrap(), ControllerKind::FtesoMpc), &[]);
        let line = text.lines().find(|l| l.starts_with("duration_s = 4000.0")).unwrap();
        assert!(line.contains("default 2500.0"), "{line}");
        for table in ["[current]", "[noise]", "[energy]", "[controller]", "[mpc.weights]", "[observer]", "[estimator]"]
        {
            assert!(text.contains(table), "{table}: {text}");
        }
    }

    #[test]
    fn the_velocity_is_shown_resolved() {
        let s = Scenario::builtin("current30").unwrap();
        assert_eq!(effective(&s, ControllerKind::Mpc).controller.velocity, Some(VelocitySource::ThroughWater));
        assert_eq!(effective(&s, ControllerKind::LesoMpc).controller.velocity, Some(VelocitySource::WaterTrack));
    }
}
