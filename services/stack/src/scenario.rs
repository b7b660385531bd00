//! Scenarios: the mission (waypoints, depth, start pose, duration), the ocean current, the sensor
//! noise, the energy constants, the plant's departures from the nominal model (`[plant]`,
//! `[actuators]`) and the controller's settings, as a TOML file or one of the paper's built-in
//! scenarios. Every table deserializes straight into its settings struct
//! (`[mpc]` into `MpcConfig`, `[observer]` into `ObserverConfig`, `[estimator]` into
//! `CurrentEstimation`); a missing key keeps the default, an unknown key or a value out of range
//! is an error that names it. Each table's keys, units and ranges are listed next to its struct
//! (`KEYS`); `eddy config show` prints them (see [`crate::settings`]).

use std::f64::consts::PI;

use eddy_guidance::Turns;
use eddy_model::settings::{range_of, Key, OutOfRange};
use eddy_model::{ActuatorDynamics, PlantFactors};
use eddy_mpc::{CurrentEstimation, MpcConfig};
use eddy_observer::ObserverConfig;
use serde::{Deserialize, Deserializer, Serialize};

use eddy_simulator::suite::{AhrsSpec, DepthSpec, DvlSpec, PositionSpec, Profile, SuiteSpec};

use crate::metrics::EnergyConstants;
use crate::navigation::NavigationSettings;
use crate::runner::DEFAULT_SPEED;
use crate::stage::controller::VelocitySource;

/// The paper's 9 waypoints, (East, North) in metres (Sec. 3.1).
pub const PAPER_WAYPOINTS_EN: [[f64; 2]; 9] = [
    [0.0, 0.0],
    [900.0, 450.0],
    [1100.0, 650.0],
    [1200.0, 1000.0],
    [1450.0, 1150.0],
    [1500.0, 1550.0],
    [1850.0, 1950.0],
    [1850.0, 2400.0],
    [1850.0, 2600.0],
];

/// The time limit (s) of a built-in scenario: the paper's 2500 s, raised where the current
/// opposes the path. At the guidance's 2.6 m/s through the water (the speed the roll limit
/// allows, see `runner::DEFAULT_SPEED`), flying the polyline with the ideal crab angle takes
/// 832 s toward 30°, 2171 s toward 120° and 2862 s in the vortex (test below). The closed loop
/// needs more (the dive, the turns, the crab angle settling; the flown times are in
/// `docs/departures.md`, 6.2). So 3000 s toward 120° and 4000 s in the vortex.
fn builtin_duration(name: &str) -> f64 {
    match name {
        "current120" => 3000.0,
        "vortex" => 4000.0,
        _ => 2500.0,
    }
}

/// A closed-loop mission. Every field has the paper's value as its default, so a scenario file
/// names only what it changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    pub name: String,
    /// (East, North) waypoints (m), as the paper lists them.
    pub waypoints_en: Vec<[f64; 2]>,
    /// Depth reference (m, positive down).
    pub depth_m: f64,
    /// Initial pose η0 = [x, y, z, φ, θ, ψ] (m, rad); the vehicle starts at rest.
    pub start_eta: [f64; 6],
    /// Mission time limit (s). The mission also ends when the last waypoint is passed.
    pub duration_s: f64,
    pub current: CurrentSpec,
    pub noise: NoiseSpec,
    /// The navigation sensors, `[sensors]`: `profile = "ideal"` (every value exact each period,
    /// `[noise]` on top) or `"remus100"`, one table per sensor overriding the profile.
    pub sensors: SensorsSpec,
    /// The navigation filter between a sensor suite and the controllers, `[navigation]`.
    pub navigation: NavigationSettings,
    pub energy: EnergyConstants,
    /// The simulated vehicle's parameters apart from the nominal model, `[plant]`: the plant
    /// alone, the observers and the MPC keep the nominal model.
    pub plant: PlantFactors,
    /// The plant's actuator dynamics, `[actuators]` (the MPC predicts with `[mpc.limits]`).
    pub actuators: ActuatorDynamics,
    pub controller: ControllerSettings,
    /// The MPC's settings, `[mpc]`: `preset = "default" | "paper"` ([`MpcConfig::preset`]) is
    /// the starting point, the other keys override its fields. Its `current` is not used:
    /// the estimator's settings are `estimator`.
    #[serde(deserialize_with = "mpc_from_preset")]
    pub mpc: MpcConfig,
    /// The observer's settings, `[observer]`; its `kind` is the controller's.
    pub observer: ObserverConfig,
    /// The current estimator's settings, `[estimator]`; its `response` follows the observer.
    pub estimator: CurrentEstimation,
}

impl Scenario {
    /// The keys of the file's top level, in order (see [`eddy_model::settings`]).
    pub const KEYS: &'static [Key] = &[
        Key::new("name", "the scenario's name, for the results", "any"),
        Key::new("waypoints_en", "(East, North) m", "at least 2 waypoints, finite, |value| <= 1e6 m"),
        Key::new("depth_m", "m, positive down", "0 to 6000 m"),
        Key::new("start_eta", "x, y, z (m), roll, pitch, yaw (rad)", "finite, |roll| and |pitch| below 90°"),
        Key::new("duration_s", "s", "greater than 0, at most 1e6 s"),
    ];
}

/// `[mpc]`: the preset named by `preset` (default `"default"`), its fields overridden by the
/// table's other keys; the `weights`, `soft` and `limits` sub-tables override key by key. An
/// error names the dotted key (`mpc.limits.thrust_max`) and its value.
fn mpc_from_preset<'de, D: Deserializer<'de>>(d: D) -> Result<MpcConfig, D::Error> {
    use serde::de::Error;
    let mut given = toml::Table::deserialize(d)?;
    migrate_thrust_lag(&mut given).map_err(D::Error::custom)?;
    let preset = match given.remove("preset") {
        None => "default".to_owned(),
        Some(toml::Value::String(name)) => name,
        Some(other) => return Err(D::Error::custom(format!("mpc.preset = {other}: must be a string"))),
    };
    let base = MpcConfig::preset(&preset).ok_or_else(|| {
        D::Error::custom(format!("mpc.preset = \"{preset}\": must be one of {}", MpcConfig::PRESETS.join(", ")))
    })?;
    let base = toml::Table::try_from(&base).map_err(D::Error::custom)?;
    MpcConfig::deserialize(merged(&base, &given)).map_err(|e| {
        D::Error::custom(blame(&base, &given).unwrap_or_else(|| format!("[mpc]: {}", e.message().trim_end())))
    })
}

/// `[mpc.limits] thrust_lag_s`, the name of `thrust_tau_s` before `[actuators] thrust_tau_s`
/// came, read as `thrust_tau_s` (docs/departures.md).
fn migrate_thrust_lag(given: &mut toml::Table) -> Result<(), String> {
    let Some(toml::Value::Table(limits)) = given.get_mut("limits") else { return Ok(()) };
    let Some(value) = limits.remove("thrust_lag_s") else { return Ok(()) };
    if limits.contains_key("thrust_tau_s") {
        return Err("mpc.limits.thrust_lag_s is the old name of thrust_tau_s: give one of them".into());
    }
    limits.insert("thrust_tau_s".into(), value);
    Ok(())
}

/// `base` with the keys of `given`; a sub-table of `[mpc]` is merged key by key.
fn merged(base: &toml::Table, given: &toml::Table) -> toml::Value {
    let mut merged = base.clone();
    for (key, value) in given {
        let sub = MpcConfig::SUBTABLES.iter().any(|(name, _)| name == key);
        match (merged.get_mut(key), value) {
            (Some(toml::Value::Table(base)), toml::Value::Table(given)) if sub => {
                base.extend(given.iter().map(|(k, v)| (k.clone(), v.clone())))
            }
            _ => {
                merged.insert(key.clone(), value.clone());
            }
        }
    }
    toml::Value::Table(merged)
}

/// The first key of `given` that `MpcConfig` refuses, alone on `base`: `mpc.key = value: why`.
fn blame(base: &toml::Table, given: &toml::Table) -> Option<String> {
    let mut one_by_one = Vec::new();
    for (key, value) in given {
        match value {
            toml::Value::Table(t) if MpcConfig::SUBTABLES.iter().any(|(name, _)| name == key) => {
                for (k, v) in t {
                    let one = toml::Table::from_iter([(k.clone(), v.clone())]);
                    one_by_one.push((format!("{key}.{k}"), v, toml::Table::from_iter([(key.clone(), one.into())])));
                }
            }
            _ => one_by_one.push((key.clone(), value, toml::Table::from_iter([(key.clone(), value.clone())]))),
        }
    }
    one_by_one.into_iter().find_map(|(dotted, value, one)| {
        let e = MpcConfig::deserialize(merged(base, &one)).err()?;
        Some(format!("mpc.{dotted} = {value}: {}", e.message().trim_end()))
    })
}

/// A TOML parse error of `text` with the dotted key and the line it is on: serde's messages
/// (`unknown variant`, `invalid type`) do not name the key.
fn parse_error(text: &str, e: &toml::de::Error) -> ScenarioError {
    let message = e.message().trim_end();
    let Some(span) = e.span() else { return ScenarioError::Parse(message.to_owned()) };
    let before = &text[..span.start.min(text.len())];
    let line_no = before.lines().count().max(1);
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("").trim();
    let table = before[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_start_matches('[').split(']').next().unwrap_or("").trim());
    let key = match line.split_once('=') {
        Some((key, value)) if !line.starts_with('[') && !message.starts_with("mpc.") => {
            let key = key.trim();
            let dotted = table.map_or(key.to_owned(), |t| format!("{t}.{key}"));
            let value = value.split(" #").next().unwrap_or(value).trim();
            format!("{dotted} = {value}: ")
        }
        _ => String::new(),
    };
    ScenarioError::Parse(format!("{key}{message} (line {line_no})"))
}

/// The ocean current of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum CurrentSpec {
    None,
    /// Constant speed toward `direction_deg` (from north toward east).
    Constant {
        speed_m_s: f64,
        direction_deg: f64,
    },
    /// The paper's vortex, Eq. (20).
    Vortex {
        north_m: f64,
        east_m: f64,
        radius_m: f64,
        v_max_m_s: f64,
    },
}

impl CurrentSpec {
    /// The keys of `[current]`, in order: `kind` and the kind's own.
    pub const KEYS: &'static [Key] = &[
        Key::new("kind", "\"none\" | \"constant\" | \"vortex\"", "one of those"),
        Key::new("speed_m_s", "m/s (constant)", "0 to 5 m/s"),
        Key::new("direction_deg", "° toward, from north toward east (constant)", "-360 to 360 degrees"),
        Key::new("north_m", "m, the vortex's centre (vortex, Eq. 20)", "finite"),
        Key::new("east_m", "m, the vortex's centre (vortex)", "finite"),
        Key::new("radius_m", "m (vortex)", "greater than 0, at most 1e6 m"),
        Key::new("v_max_m_s", "m/s, the peak speed (vortex)", "0 to 5 m/s"),
    ];
}

/// Measurement noise standard deviations and seed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseSpec {
    /// σ of η = [x, y, z (m), φ, θ, ψ (rad)].
    pub sigma_eta: [f64; 6],
    /// σ of ν = [u, v, w (m/s), p, q, r (rad/s)].
    pub sigma_nu: [f64; 6],
    pub seed: u64,
}

impl NoiseSpec {
    /// The keys of `[noise]`, in order.
    pub const KEYS: &'static [Key] = &[
        Key::new("sigma_eta", "σ of x, y, z (m), φ, θ, ψ (rad)", "0 to 100"),
        Key::new("sigma_nu", "σ of u, v, w (m/s), p, q, r (rad/s)", "0 to 100"),
        Key::new("seed", "the noise's random seed", "any integer >= 0"),
    ];
}

/// `[sensors]`: a profile's sensor settings, each sensor's table overriding it key by key
/// (`[sensors.dvl]`, `[sensors.ahrs]`, `[sensors.depth]`, `[sensors.position]`), and the seed.
/// Settings equal to the ideal profile's are the ideal sensors: no suite, `[noise]` applies.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorsSpec {
    /// The settings the sensor tables start from.
    pub profile: Profile,
    /// The suite's random seed (each sensor draws from its own stream of it).
    pub seed: u64,
    pub dvl: DvlSpec,
    pub ahrs: AhrsSpec,
    pub depth: DepthSpec,
    pub position: PositionSpec,
}

impl Default for SensorsSpec {
    fn default() -> Self {
        Self::of(Profile::Ideal, 0)
    }
}

impl SensorsSpec {
    /// The keys of `[sensors]` itself, in order.
    pub const KEYS: &'static [Key] = &[
        Key::new("profile", "\"ideal\" | \"remus100\": the values the sensor tables start from", "one of those"),
        Key::new("seed", "the sensors' random seed", "any integer >= 0"),
    ];

    /// The sensor tables of `[sensors]`.
    pub const SENSORS: [&'static str; 4] = ["dvl", "ahrs", "depth", "position"];

    /// `profile`'s settings as they are.
    pub fn of(profile: Profile, seed: u64) -> Self {
        let SuiteSpec { dvl, ahrs, depth, position } = profile.suite();
        Self { profile, seed, dvl, ahrs, depth, position }
    }

    /// The sensors' settings.
    pub fn suite(&self) -> SuiteSpec {
        SuiteSpec {
            dvl: self.dvl.clone(),
            ahrs: self.ahrs.clone(),
            depth: self.depth.clone(),
            position: self.position.clone(),
        }
    }

    /// True when every sensor is ideal: the measurement is the state (with `[noise]`).
    pub fn is_ideal(&self) -> bool {
        self.suite() == Profile::Ideal.suite()
    }
}

impl<'de> Deserialize<'de> for SensorsSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut given = toml::Table::deserialize(d)?;
        let profile = match given.remove("profile") {
            None => Profile::Ideal,
            Some(value) => Profile::deserialize(value.clone()).map_err(|_| {
                D::Error::custom(format!("sensors.profile = {value}: must be one of {}", Profile::NAMES.join(", ")))
            })?,
        };
        let seed = match given.remove("seed") {
            None => 0,
            Some(value) => u64::deserialize(value.clone())
                .map_err(|_| D::Error::custom(format!("sensors.seed = {value}: must be an integer >= 0")))?,
        };
        if let Some(key) = given.keys().find(|k| !Self::SENSORS.contains(&k.as_str())) {
            return Err(D::Error::custom(format!(
                "sensors.{key}: unknown sensor or key: [sensors] has profile, seed and the tables {}",
                Self::SENSORS.join(", ")
            )));
        }
        let mut spec = Self::of(profile, seed);
        fn over<T: Serialize + serde::de::DeserializeOwned>(
            base: &mut T,
            name: &str,
            given: &toml::Table,
        ) -> Result<(), String> {
            let Some(value) = given.get(name) else { return Ok(()) };
            let toml::Value::Table(keys) = value else {
                return Err(format!("sensors.{name} = {value}: must be a table"));
            };
            let mut table = toml::Table::try_from(&*base).map_err(|e| e.to_string())?;
            table.extend(keys.iter().map(|(k, v)| (k.clone(), v.clone())));
            *base = T::deserialize(toml::Value::Table(table)).map_err(|e| {
                let key = keys.iter().find(|(k, _)| {
                    T::deserialize(toml::Value::Table(toml::Table::from_iter([((*k).clone(), keys[*k].clone())])))
                        .is_err()
                });
                match key {
                    Some((k, v)) => format!("sensors.{name}.{k} = {v}: {}", e.message().trim_end()),
                    None => format!("sensors.{name}: {}", e.message().trim_end()),
                }
            })?;
            Ok(())
        }
        over(&mut spec.dvl, "dvl", &given).map_err(D::Error::custom)?;
        over(&mut spec.ahrs, "ahrs", &given).map_err(D::Error::custom)?;
        over(&mut spec.depth, "depth", &given).map_err(D::Error::custom)?;
        over(&mut spec.position, "position", &given).map_err(D::Error::custom)?;
        Ok(spec)
    }
}

/// The keys of `[energy]` ([`EnergyConstants`]), in order.
pub const ENERGY_KEYS: &[Key] = &[
    Key::new("eta_prop", "η_prop of Eq. (17)", "greater than 0, at most 1"),
    Key::new("k_s", "J/(rad²·s), Eq. (18)", "0 or more"),
    Key::new("x_uu", "kg/m, |X_u|u|| of Eq. (17)", "0 or more"),
];

/// The mission's wiring around the settings structs: what the MPC is told of the velocity and
/// the guidance's speed (`[controller]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSettings {
    /// The ν of the MPC's state: `"water-track"` (ν_r plus the estimated current: default with
    /// an observer), `"measured"` (the ground velocity), `"through-water"` (ν_r, no current:
    /// default without one) or `"observer"` (ν̂). Unset (`None`): the controller's default.
    pub velocity: Option<VelocitySource>,
    /// Nominal speed U of the guidance through the water (m/s).
    pub speed_m_s: f64,
    /// Where the reference turns onto the next leg: `"at-waypoint"` (default) or `"ahead"`.
    pub turns: Turns,
    /// The most the horizon's heading reference leads the vehicle's heading per second of lead
    /// (°/s): a turn is asked of the MPC as a ramp, not as a step; `inf`: no bound.
    pub heading_ramp_deg_s: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self { velocity: None, speed_m_s: DEFAULT_SPEED, turns: Turns::default(), heading_ramp_deg_s: 8.0 }
    }
}

impl ControllerSettings {
    /// The keys of `[controller]`, in order.
    pub const KEYS: &'static [Key] = &[
        Key::new(
            "velocity",
            "\"water-track\" | \"measured\" | \"through-water\" | \"observer\"",
            "one of those; unset: water-track with an observer, through-water for mpc",
        ),
        Key::new("speed_m_s", "m/s, the guidance's speed", "greater than 0, at most 3 m/s"),
        Key::new(
            "turns",
            "\"at-waypoint\" (turn after the switch) | \"ahead\" (round the corner within the horizon)",
            "one of those",
        ),
        Key::new(
            "heading_ramp_deg_s",
            "°/s, the heading reference's lead per second ahead; inf = none",
            "greater than 0",
        ),
    ];
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: "custom".into(),
            waypoints_en: PAPER_WAYPOINTS_EN.to_vec(),
            depth_m: 50.0,
            start_eta: [0.0, 0.0, 0.0, 0.0, 0.0, 1.107],
            duration_s: 2500.0,
            current: CurrentSpec::None,
            noise: NoiseSpec::default(),
            sensors: SensorsSpec::default(),
            navigation: NavigationSettings::default(),
            energy: EnergyConstants::default(),
            plant: PlantFactors::default(),
            actuators: ActuatorDynamics::default(),
            controller: ControllerSettings::default(),
            mpc: MpcConfig::default(),
            observer: ObserverConfig::default(),
            estimator: CurrentEstimation::default(),
        }
    }
}

/// A scenario that cannot be used: names the key, its value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("unknown scenario `{0}`: use current30, current120, vortex or a .toml file")]
    Unknown(String),
    #[error("scenario file: {0}")]
    Parse(String),
    #[error("{key} = {value}: must be {range}")]
    Invalid { key: String, value: String, range: &'static str },
}

impl ScenarioError {
    /// The key `name` of the table `prefix` (`""`: the top level) out of the range its key
    /// table gives.
    fn invalid(prefix: &str, keys: &[Key], name: &str, value: impl std::fmt::Debug) -> Self {
        let key = if prefix.is_empty() { name.to_owned() } else { format!("{prefix}.{name}") };
        ScenarioError::Invalid { key, value: format!("{value:?}"), range: range_of(keys, name) }
    }
}

impl ScenarioError {
    /// A key of table `table` out of its range.
    fn out_of_range(table: &str, e: OutOfRange) -> Self {
        ScenarioError::Invalid { key: format!("{table}.{}", e.key), value: e.value, range: e.range }
    }
}

impl From<eddy_mpc::MpcConfigError> for ScenarioError {
    fn from(e: eddy_mpc::MpcConfigError) -> Self {
        ScenarioError::Invalid { key: e.key, value: e.value, range: e.range }
    }
}

impl From<eddy_observer::ConfigError> for ScenarioError {
    fn from(e: eddy_observer::ConfigError) -> Self {
        ScenarioError::Invalid { key: format!("observer.{}", e.field), value: e.value, range: e.allowed }
    }
}

/// `Err` of key `name` in table `prefix` unless `ok`.
fn check(prefix: &str, keys: &[Key], name: &str, ok: bool, value: impl std::fmt::Debug) -> Result<(), ScenarioError> {
    if ok {
        Ok(())
    } else {
        Err(ScenarioError::invalid(prefix, keys, name, value))
    }
}

impl Scenario {
    /// One of the paper's scenarios: `current30`, `current120` (2 m/s toward 30° / 120°) or
    /// `vortex` (Eq. 20 with the paper's centre, radius and peak speed).
    pub fn builtin(name: &str) -> Result<Self, ScenarioError> {
        let current = match name {
            "current30" => CurrentSpec::Constant { speed_m_s: 2.0, direction_deg: 30.0 },
            "current120" => CurrentSpec::Constant { speed_m_s: 2.0, direction_deg: 120.0 },
            "vortex" => CurrentSpec::Vortex { north_m: 1500.0, east_m: 1200.0, radius_m: 500.0, v_max_m_s: 2.0 },
            _ => return Err(ScenarioError::Unknown(name.into())),
        };
        Ok(Self { name: name.into(), duration_s: builtin_duration(name), current, ..Default::default() })
    }

    /// A built-in scenario by name, or a scenario file by its path (ending in `.toml`).
    pub fn load(name_or_path: &str) -> Result<Self, ScenarioError> {
        if name_or_path.ends_with(".toml") {
            let text = std::fs::read_to_string(name_or_path)
                .map_err(|e| ScenarioError::Parse(format!("cannot read {name_or_path}: {e}")))?;
            Self::from_toml(&text)
        } else {
            Self::builtin(name_or_path)
        }
    }

    /// Names of the built-in scenarios, in the paper's order.
    pub const BUILTIN: [&'static str; 3] = ["current30", "current120", "vortex"];

    /// Parses and validates a scenario from TOML text. A parse error names the key and its
    /// line.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let s: Self = toml::from_str(text).map_err(|e| parse_error(text, &e))?;
        s.validate()?;
        Ok(s)
    }

    /// This scenario with the keys of `fragment`, a scenario file's TOML laid over it (a table
    /// is merged key by key, any other value replaced), validated. An unknown key is named.
    pub fn overlaid(&self, fragment: &str) -> Result<Self, ScenarioError> {
        fn merge(base: &mut toml::Table, over: toml::Table) {
            for (key, value) in over {
                match (base.get_mut(&key), value) {
                    (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
                    (_, value) => {
                        base.insert(key, value);
                    }
                }
            }
        }
        let over: toml::Table = toml::from_str(fragment).map_err(|e| parse_error(fragment, &e))?;
        let mut table = toml::Table::try_from(self).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        // A fragment that names a sensor profile starts the sensor tables from it.
        let new_profile = over.get("sensors").and_then(|s| s.get("profile")).is_some();
        if let (true, Some(toml::Value::Table(sensors))) = (new_profile, table.get_mut("sensors")) {
            sensors.retain(|k, _| !SensorsSpec::SENSORS.contains(&k));
        }
        merge(&mut table, over);
        let s = Self::deserialize(toml::Value::Table(table)).map_err(|e| ScenarioError::Parse(e.message().into()))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks every value against its allowed range, the settings structs' included.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let top = |name, ok, value: &dyn std::fmt::Debug| check("", Self::KEYS, name, ok, value);
        let w = &self.waypoints_en;
        let finite = w.iter().flatten().all(|v| v.is_finite() && v.abs() <= 1e6);
        top("waypoints_en", w.len() >= 2 && finite, w)?;
        top("depth_m", (0.0..=6000.0).contains(&self.depth_m), &self.depth_m)?;
        top("duration_s", self.duration_s > 0.0 && self.duration_s <= 1e6, &self.duration_s)?;
        let e = &self.start_eta;
        top("start_eta", e.iter().all(|v| v.is_finite()) && e[3].abs() < PI / 2.0 && e[4].abs() < PI / 2.0, e)?;
        self.current.validate()?;
        let sigma_ok = |s: &[f64; 6]| s.iter().all(|s| s.is_finite() && (0.0..=100.0).contains(s));
        let n = &self.noise;
        check("noise", NoiseSpec::KEYS, "sigma_eta", sigma_ok(&n.sigma_eta), n.sigma_eta)?;
        check("noise", NoiseSpec::KEYS, "sigma_nu", sigma_ok(&n.sigma_nu), n.sigma_nu)?;
        self.sensors
            .suite()
            .validate()
            .map_err(|(table, e)| ScenarioError::out_of_range(&format!("sensors.{table}"), e))?;
        if !self.sensors.is_ideal() {
            let white = n.sigma_eta.iter().chain(&n.sigma_nu).any(|s| *s != 0.0);
            let profile = Profile::NAMES[self.sensors.profile as usize];
            let why = "0: [noise] is the ideal sensors' white noise, a sensor suite has its own";
            if white {
                let (name, value) = if n.sigma_eta.iter().any(|s| *s != 0.0) {
                    ("sigma_eta", n.sigma_eta)
                } else {
                    ("sigma_nu", n.sigma_nu)
                };
                return Err(ScenarioError::Invalid {
                    key: format!("noise.{name}"),
                    value: format!("{value:?} with sensors.profile = \"{profile}\""),
                    range: why,
                });
            }
        }
        self.navigation.validate().map_err(|e| ScenarioError::out_of_range("navigation", e))?;
        let en = &self.energy;
        check("energy", ENERGY_KEYS, "eta_prop", en.eta_prop > 0.0 && en.eta_prop <= 1.0, en.eta_prop)?;
        check("energy", ENERGY_KEYS, "k_s", en.k_s >= 0.0 && en.k_s.is_finite(), en.k_s)?;
        check("energy", ENERGY_KEYS, "x_uu", en.x_uu >= 0.0 && en.x_uu.is_finite(), en.x_uu)?;
        self.plant.validate().map_err(|e| ScenarioError::out_of_range("plant", e))?;
        self.actuators.validate().map_err(|e| ScenarioError::out_of_range("actuators", e))?;
        let speed = self.controller.speed_m_s;
        check("controller", ControllerSettings::KEYS, "speed_m_s", speed > 0.0 && speed <= 3.0, speed)?;
        let ramp = self.controller.heading_ramp_deg_s;
        check("controller", ControllerSettings::KEYS, "heading_ramp_deg_s", ramp > 0.0, ramp)?;
        self.mpc.validate()?;
        self.observer.validate()?;
        self.estimator.validate()?;
        Ok(())
    }
}

impl CurrentSpec {
    fn validate(&self) -> Result<(), ScenarioError> {
        let c = |name, ok, value: f64| check("current", Self::KEYS, name, ok, value);
        let speed_ok = |v: f64| (0.0..=5.0).contains(&v);
        match *self {
            CurrentSpec::None => Ok(()),
            CurrentSpec::Constant { speed_m_s, direction_deg } => {
                c("speed_m_s", speed_ok(speed_m_s), speed_m_s)?;
                c("direction_deg", direction_deg.is_finite() && direction_deg.abs() <= 360.0, direction_deg)
            }
            CurrentSpec::Vortex { north_m, east_m, radius_m, v_max_m_s } => {
                c("v_max_m_s", speed_ok(v_max_m_s), v_max_m_s)?;
                c("radius_m", radius_m > 0.0 && radius_m <= 1e6, radius_m)?;
                c("north_m", north_m.is_finite(), north_m)?;
                c("east_m", east_m.is_finite(), east_m)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_have_the_paper_values() {
        let s = Scenario::builtin("current120").unwrap();
        assert_eq!(s.current, CurrentSpec::Constant { speed_m_s: 2.0, direction_deg: 120.0 });
        assert_eq!(s.waypoints_en.len(), 9);
        assert_eq!(s.start_eta[5], 1.107);
        assert!(Scenario::builtin("current45").is_err());
    }

    /// Time (s) to fly the scenario's polyline at `speed` through the water with the ideal crab
    /// angle everywhere (no turns, no dive).
    fn ideal_time(s: &Scenario, speed: f64) -> f64 {
        let field = crate::runner::current_field(&s.current);
        let mut time = 0.0;
        for w in s.waypoints_en.windows(2) {
            let (from, to) = (nalgebra::Vector2::new(w[0][1], w[0][0]), nalgebra::Vector2::new(w[1][1], w[1][0]));
            let length = (to - from).norm();
            let course = (to[1] - from[1]).atan2(to[0] - from[0]);
            for k in 0..length.ceil() as usize {
                let p = from + (to - from) * ((k as f64 + 0.5) / length.ceil());
                let v = field.velocity(&nalgebra::Vector3::new(p[0], p[1], s.depth_m), 0.0);
                let ground = eddy_guidance::crab(course, speed, &nalgebra::Vector2::new(v[0], v[1])).ground_speed;
                time += length / length.ceil() / ground;
            }
        }
        time
    }

    #[test]
    fn the_time_limits_leave_room_over_the_ideal_flight() {
        let speed = crate::runner::DEFAULT_SPEED;
        for (name, low, high) in
            [("current30", 800.0, 860.0), ("current120", 2100.0, 2250.0), ("vortex", 2800.0, 2950.0)]
        {
            let s = Scenario::builtin(name).unwrap();
            let ideal = ideal_time(&s, speed);
            println!("{name}: ideal {ideal:.0} s at {speed} m/s, limit {} s", s.duration_s);
            assert!((low..high).contains(&ideal), "{name}: {ideal:.0} s");
            assert!(s.duration_s > 1.1 * ideal, "{name}: limit {} s, ideal {ideal:.0} s", s.duration_s);
        }
    }

    #[test]
    fn a_file_names_only_what_it_changes() {
        let s = Scenario::from_toml(
            "name = \"short\"\nduration_s = 300\n[current]\nkind = \"constant\"\nspeed_m_s = 1.0\ndirection_deg = 90\n",
        )
        .unwrap();
        assert_eq!(s.duration_s, 300.0);
        assert_eq!(s.depth_m, 50.0);
    }

    #[test]
    fn the_documented_example_parses() {
        let s = Scenario::from_toml(include_str!("../scenarios/example.toml")).unwrap();
        assert_eq!(s.current, CurrentSpec::Constant { speed_m_s: 1.0, direction_deg: 90.0 });
        assert_eq!(s.noise.seed, 7);
        assert_eq!(s.observer.beta, [4.5, 6.75, 3.375]);
        assert_eq!(s.controller.velocity, Some(VelocitySource::WaterTrack));
        assert_eq!(s.mpc.linearise_substeps, 1);
        assert_eq!(s.mpc.qp_solver, eddy_mpc::QpSolver::Dense);
    }

    #[test]
    fn wrong_keys_and_values_are_named() {
        let err = |text: &str| Scenario::from_toml(text).unwrap_err().to_string();
        let unknown = err("depht_m = 40\n");
        assert!(unknown.contains("depht_m") && unknown.contains("line 1"), "{unknown}");
        let range = err("duration_s = -1\n");
        assert_eq!(range, "duration_s = -1.0: must be greater than 0, at most 1e6 s");
        let current = err("[current]\nkind = \"constant\"\nspeed_m_s = 9\ndirection_deg = 0\n");
        assert!(current.contains("current.speed_m_s"), "{current}");
        let kind = err("[current]\nkind = \"tidal\"\n");
        assert!(kind.contains("tidal"), "{kind}");
        let velocity = err("[controller]\nvelocity = \"doppler\"\n");
        assert!(velocity.contains("doppler") && velocity.contains("through-water"), "{velocity}");
        let solver = err("[mpc]\nqp_solver = \"osqp\"\n");
        let expected = "mpc.qp_solver = \"osqp\": unknown variant `osqp`, expected `clarabel` or `dense` (line 1)";
        assert_eq!(solver, format!("scenario file: {expected}"));
        for bad in ["0", "3"] {
            let e = err(&format!("[mpc]\nlinearise_substeps = {bad}\n"));
            assert_eq!(e, format!("mpc.linearise_substeps = {bad}: must be 1 to pred_substeps"));
        }
        assert_eq!(err("[mpc]\nn_c = 0\n"), "mpc.n_c = 0: must be 1 to 50");
        assert_eq!(err("[mpc.soft]\nroll_max = -1\n"), "mpc.soft.roll_max = -1.0: must be finite and > 0");
        assert_eq!(err("[estimator]\nd_noise = 0\n"), "estimator.d_noise = 0.0: must be finite and > 0");
        for bad in ["{ homogeneous = { alpha = 0.5 } }", "{ homogeneous = { alpha = 1.0 } }"] {
            let e = err(&format!("[observer]\nexponents = {bad}\n"));
            assert!(e.starts_with("observer.exponents = ") && e.ends_with("alpha in (2/3, 1)"), "{e}");
        }
        let named = err("[observer]\nexponents = \"table2\"\n");
        assert!(named.contains("table2") && named.contains("paper-table"), "{named}");
        let preset = err("[mpc]\npreset = \"fast\"\n");
        assert_eq!(preset, "scenario file: mpc.preset = \"fast\": must be one of default, paper (line 1)");
    }

    #[test]
    fn the_old_controller_overrides_are_refused_by_name() {
        for key in ["omega0", "n_p", "n_c", "linearise_threads", "linearise_substeps", "fteso_exponents"] {
            let e = Scenario::from_toml(&format!("[controller]\n{key} = 1\n")).unwrap_err().to_string();
            assert!(e.contains(&format!("unknown field `{key}`")), "{e}");
        }
    }

    #[test]
    fn a_preset_starts_the_mpc_and_keys_override_it() {
        let s = Scenario::from_toml("[mpc]\npreset = \"paper\"\n").unwrap();
        assert_eq!(s.mpc, MpcConfig::paper());
        let s = Scenario::from_toml("[mpc]\npreset = \"paper\"\nn_p = 80\n[mpc.limits]\nthrust_max = 20.0\n").unwrap();
        let want = MpcConfig { n_p: 80, ..MpcConfig::paper() };
        assert_eq!((s.mpc.n_p, s.mpc.limits.thrust_max, s.mpc.limits.fin_max), (80, 20.0, want.limits.fin_max));
        assert_eq!(s.mpc.mode, MpcConfig::paper().mode);
        let s = Scenario::from_toml("[mpc]\npreset = \"paper\"\nmode = \"real-time-iteration\"\n").unwrap();
        assert_eq!(s.mpc.mode, eddy_mpc::SqpMode::RealTimeIteration);
        assert_eq!(Scenario::from_toml("[mpc]\npreset = \"default\"\n").unwrap().mpc, MpcConfig::default());
        assert_eq!(Scenario::from_toml("").unwrap(), Scenario::default());
    }

    #[test]
    fn options_are_written_as_zero() {
        let s = Scenario::from_toml("[observer]\nd_hat_lowpass_tau = 0\n[mpc]\ntime_budget = 0.03\n").unwrap();
        assert_eq!(s.observer.d_hat_lowpass_tau, None);
        assert_eq!(s.mpc.time_budget, Some(std::time::Duration::from_millis(30)));
        assert_eq!(Scenario::from_toml("[mpc]\ntime_budget = 0\n").unwrap().mpc.time_budget, None);
        let e = Scenario::from_toml("[mpc]\ntime_budget = -1\n").unwrap_err().to_string();
        assert!(e.contains("time_budget = -1"), "{e}");
        let s = Scenario::from_toml("[mpc]\nthrust_rate_max = inf\n").unwrap();
        assert_eq!(s.mpc.thrust_rate_max, f64::INFINITY);
    }

    #[test]
    fn the_plant_and_its_actuators_are_settings() {
        let s = Scenario::from_toml(
            "[plant]\nadded_mass = 1.2\ndamping = 0.8\nlift = 1.1\nbuoyancy_n = -3\nk_prop_scale = 0.5\n\
             [actuators]\nthrust_tau_s = 1.0\nfin_delay_cycles = 2\nfin_rate_deg_s = 3\n",
        )
        .unwrap();
        let plant = PlantFactors { added_mass: 1.2, damping: 0.8, lift: 1.1, buoyancy_n: -3.0, k_prop_scale: 0.5 };
        assert_eq!(s.plant, plant);
        assert_eq!(s.actuators, ActuatorDynamics { thrust_tau_s: 1.0, fin_delay_cycles: 2, fin_rate_deg_s: 3.0 });
        assert_eq!(s.mpc, MpcConfig::default(), "the controllers keep the nominal actuators");
        let err = |text: &str| Scenario::from_toml(text).unwrap_err().to_string();
        assert_eq!(err("[plant]\ndamping = 0\n"), "plant.damping = 0.0: must be greater than 0, at most 5");
        assert_eq!(err("[plant]\nlift = -1.2\n"), "plant.lift = -1.2: must be greater than 0, at most 5");
        assert_eq!(err("[plant]\nbuoyancy_n = 500\n"), "plant.buoyancy_n = 500.0: must be -100 to 100 N");
        assert_eq!(err("[actuators]\nthrust_tau_s = -1\n"), "actuators.thrust_tau_s = -1.0: must be 0 to 60 s");
        assert_eq!(err("[actuators]\nfin_delay_cycles = 21\n"), "actuators.fin_delay_cycles = 21: must be 0 to 20");
        let rate = err("[actuators]\nfin_rate_deg_s = 0\n");
        assert_eq!(rate, "actuators.fin_rate_deg_s = 0.0: must be greater than 0, at most 100 °/s");
        for (text, key) in [
            ("[plant]\ninertia = 1.1\n", "plant.inertia = 1.1: unknown field `inertia`"),
            ("[actuators]\nfin_delay_cycles = -1\n", "actuators.fin_delay_cycles = -1: "),
            ("[actuators]\nthrust_lag_s = 1\n", "actuators.thrust_lag_s = 1: unknown field"),
        ] {
            let e = err(text);
            assert!(e.contains(key), "{e}");
        }
    }

    #[test]
    fn the_old_name_of_the_thrust_lag_is_read() {
        let s = Scenario::from_toml("[mpc.limits]\nthrust_lag_s = 0.5\n").unwrap();
        assert_eq!(s.mpc.limits.thrust_tau_s, Some(0.5));
        let e = Scenario::from_toml("[mpc.limits]\nthrust_lag_s = 0.5\nthrust_tau_s = 0.5\n").unwrap_err().to_string();
        assert!(e.contains("mpc.limits.thrust_lag_s is the old name of thrust_tau_s"), "{e}");
    }

    #[test]
    fn a_fragment_overlays_a_scenario_key_by_key() {
        let base = Scenario::builtin("vortex").unwrap();
        let s = base.overlaid("duration_s = 60\n[plant]\ndamping = 1.2\n[mpc.soft]\nroll_max = 0.3\n").unwrap();
        let want_soft = eddy_mpc::SoftLimits { roll_max: 0.3, ..base.mpc.soft.clone() };
        assert_eq!((s.duration_s, s.plant.damping, &s.mpc.soft), (60.0, 1.2, &want_soft));
        assert_eq!((s.current, s.name.as_str(), s.plant.lift), (base.current.clone(), "vortex", 1.0));
        assert_eq!(base.overlaid("").unwrap(), base);
        let s = base.overlaid("[sensors]\nprofile = \"remus100\"\n").unwrap();
        assert_eq!(s.sensors, SensorsSpec::of(Profile::Remus100, 0));
        let back = s.overlaid("[sensors]\nprofile = \"ideal\"\n").unwrap();
        assert_eq!(back, base, "a profile named again starts its tables afresh");
        let tuned = s.overlaid("[sensors.dvl]\nrate_hz = 2\n").unwrap();
        assert_eq!((tuned.sensors.dvl.rate_hz, tuned.sensors.dvl.latency_s), (2.0, s.sensors.dvl.latency_s));
        let e = base.overlaid("[plant]\nlift = 0\n").unwrap_err().to_string();
        assert_eq!(e, "plant.lift = 0.0: must be greater than 0, at most 5");
    }

    #[test]
    fn the_sensors_start_from_their_profile_and_bad_ones_are_named() {
        let s =
            Scenario::from_toml("[sensors]\nprofile = \"remus100\"\nseed = 4\n[sensors.dvl]\nrate_hz = 2\n").unwrap();
        let remus = Profile::Remus100.suite();
        assert_eq!((s.sensors.seed, s.sensors.dvl.rate_hz, s.sensors.dvl.latency_s), (4, 2.0, remus.dvl.latency_s));
        assert_eq!((&s.sensors.ahrs, &s.sensors.position), (&remus.ahrs, &remus.position));
        assert!(!s.sensors.is_ideal() && Scenario::default().sensors.is_ideal());
        let tuned = Scenario::from_toml("[sensors.depth]\nsigma_m = 0.1\n").unwrap();
        assert!(!tuned.sensors.is_ideal(), "an ideal profile with a noisy depth is a suite");
        let err = |text: &str| Scenario::from_toml(text).unwrap_err().to_string();
        let cases = [
            (
                "[sensors.ahrs]\nsigma_rate_rad_s = -0.1\n",
                "sensors.ahrs.sigma_rate_rad_s = -0.1: must be 0 to 100, finite",
            ),
            ("[sensors.dvl]\nrate_hz = 0\n", "sensors.dvl.rate_hz = 0.0: must be greater than 0, at most 20 Hz"),
            ("[sensors.depth]\nrate_hz = 25\n", "sensors.depth.rate_hz = 25.0: must be greater than 0, at most 20 Hz"),
            ("[sensors.position]\nfix_rate_hz = 0\n", "sensors.position.fix_rate_hz = 0.0"),
            (
                "[sensors.ahrs]\nsigma_attitude_rad = [0.1, -1, 0]\n",
                "sensors.ahrs.sigma_attitude_rad = [0.1, -1.0, 0.0]",
            ),
            ("[sensors.sonar]\nrate_hz = 1\n", "sensors.sonar: unknown sensor or key"),
            ("[sensors]\nrate_hz = 1\n", "sensors.rate_hz: unknown sensor or key"),
            ("[sensors.dvl]\nrate = 1\n", "sensors.dvl.rate = 1: unknown field `rate`"),
            ("[sensors]\nprofile = \"remus600\"\n", "sensors.profile = \"remus600\": must be one of ideal, remus100"),
            ("[sensors.position]\nfix = \"lbl\"\n", "sensors.position.fix = \"lbl\": unknown variant `lbl`"),
            ("[navigation]\nvelocity_gain = 0\n", "navigation.velocity_gain = 0.0: must be greater than 0, at most 1"),
            ("[navigation]\nfix_gain = 1.5\n", "navigation.fix_gain = 1.5"),
        ];
        for (text, want) in cases {
            let e = err(text);
            assert!(e.contains(want), "{text}: {e}");
        }
        let e = err("[sensors]\nprofile = \"remus100\"\n[noise]\nsigma_eta = [0.1, 0.1, 0.1, 0, 0, 0]\n");
        assert!(
            e.starts_with("noise.sigma_eta = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0] with sensors.profile = \"remus100\""),
            "{e}"
        );
        assert!(
            Scenario::from_toml("[sensors]\nprofile = \"ideal\"\n[noise]\nsigma_eta = [0.1, 0, 0, 0, 0, 0]\n").is_ok()
        );
    }
}
