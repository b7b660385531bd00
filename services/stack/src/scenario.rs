//! Scenarios: the mission (waypoints, depth, start pose, duration), the ocean current, the sensor
//! noise and controller overrides, as a TOML file or one of the paper's built-in scenarios.
//! A wrong key or value is an error that names it.

use std::f64::consts::PI;

use eddy_mpc::MpcConfig;
use eddy_observer::Exponents;
use serde::{Deserialize, Serialize};

use crate::metrics::EnergyConstants;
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
/// needs 10–20 % more (the dive, the turns, the crab angle settling): measured toward 120°
/// 2438–2500+ s, in the vortex 3334–3406 s. So 3000 s toward 120° and 4000 s in the vortex.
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
    pub energy: EnergyConstants,
    pub controller: ControllerOverrides,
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

/// Controller settings a scenario may override; unset fields keep the controller's defaults.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerOverrides {
    /// Nominal speed of the guidance (m/s).
    pub speed_m_s: Option<f64>,
    /// Observer bandwidth ω0 (rad/s): β = (3ω0, 3ω0², ω0³).
    pub omega0: Option<f64>,
    /// MPC prediction horizon N_p (steps).
    pub n_p: Option<usize>,
    /// MPC control horizon N_c (moves).
    pub n_c: Option<usize>,
    /// Threads of the MPC's linearisation (1 to 3 N_c); plans are the same for any count.
    pub linearise_threads: Option<usize>,
    /// Fewest RK4 sub-steps per prediction step of the MPC's linearisation (1 to 2; 2 is the
    /// exact Jacobian of its 2-sub-step prediction).
    pub linearise_substeps: Option<u32>,
    /// The FTESO's exponents: α of the homogeneous set (α, 2α − 1, 3α − 2), in (2/3, 1), or
    /// `"table2"` for Table 2's printed (0.5, 0.25, 0.125). Unset: α = 0.95.
    pub fteso_exponents: Option<FtesoExponents>,
    /// The ν of the MPC's state: `"measured"` (the ground velocity, default with an observer),
    /// `"through-water"` (ν_r, no current: default without one) or `"observer"` (ν̂).
    pub velocity: Option<VelocitySource>,
}

/// `fteso_exponents` as written in a scenario file: a number (α) or a name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum FtesoExponents {
    Alpha(f64),
    Named(String),
}

impl FtesoExponents {
    /// The observer's exponents, or why the value is not one.
    pub fn exponents(&self) -> Result<Exponents, ScenarioError> {
        match self {
            FtesoExponents::Alpha(alpha) if *alpha > 2.0 / 3.0 && *alpha < 1.0 => {
                Ok(Exponents::Homogeneous { alpha: *alpha })
            }
            FtesoExponents::Named(name) if name == "table2" => Ok(Exponents::PaperTable),
            FtesoExponents::Alpha(alpha) => Err(invalid("controller.fteso_exponents", *alpha, FTESO_EXPONENTS_ALLOWED)),
            FtesoExponents::Named(name) => Err(ScenarioError::Invalid {
                field: "controller.fteso_exponents",
                value: format!("\"{name}\""),
                allowed: FTESO_EXPONENTS_ALLOWED,
            }),
        }
    }
}

const FTESO_EXPONENTS_ALLOWED: &str = "α of the homogeneous set, in (2/3, 1), or \"table2\"";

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
            energy: EnergyConstants::default(),
            controller: ControllerOverrides::default(),
        }
    }
}

/// A scenario that cannot be used: names the field and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    #[error("unknown scenario `{0}`: use current30, current120, vortex or a .toml file")]
    Unknown(String),
    #[error("scenario file: {0}")]
    Parse(String),
    #[error("scenario field `{field}` = {value}: {allowed}")]
    Invalid { field: &'static str, value: String, allowed: &'static str },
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

    /// Parses and validates a scenario from TOML text.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let s: Self = toml::from_str(text).map_err(|e| ScenarioError::Parse(e.message().to_owned()))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks every value against its allowed range.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let bad = |field, value: &dyn std::fmt::Display, allowed| {
            Err(ScenarioError::Invalid { field, value: value.to_string(), allowed })
        };
        if self.waypoints_en.len() < 2 {
            return bad("waypoints_en", &self.waypoints_en.len(), "at least 2 waypoints");
        }
        if !self.waypoints_en.iter().flatten().all(|v| v.is_finite() && v.abs() <= 1e6) {
            return bad("waypoints_en", &"a non-finite or huge value", "finite, |value| <= 1e6 m");
        }
        if !(0.0..=6000.0).contains(&self.depth_m) {
            return bad("depth_m", &self.depth_m, "0 to 6000 m");
        }
        if !(self.duration_s > 0.0 && self.duration_s <= 1e6) {
            return bad("duration_s", &self.duration_s, "greater than 0, at most 1e6 s");
        }
        if !self.start_eta.iter().all(|v| v.is_finite())
            || self.start_eta[3].abs() >= PI / 2.0
            || self.start_eta[4].abs() >= PI / 2.0
        {
            return bad("start_eta", &format!("{:?}", self.start_eta), "finite, |roll| and |pitch| below 90°");
        }
        self.current.validate()?;
        if !self.noise.sigma_eta.iter().chain(&self.noise.sigma_nu).all(|s| s.is_finite() && *s >= 0.0 && *s <= 100.0) {
            return bad("noise.sigma_eta/sigma_nu", &"a negative or non-finite value", "0 to 100");
        }
        if !(self.energy.eta_prop > 0.0 && self.energy.eta_prop <= 1.0) {
            return bad("energy.eta_prop", &self.energy.eta_prop, "greater than 0, at most 1");
        }
        if !(self.energy.k_s >= 0.0 && self.energy.k_s.is_finite()) {
            return bad("energy.k_s", &self.energy.k_s, "0 or more");
        }
        self.controller.validate()
    }
}

impl CurrentSpec {
    fn validate(&self) -> Result<(), ScenarioError> {
        let speed_ok = |v: f64| (0.0..=5.0).contains(&v);
        match *self {
            CurrentSpec::None => Ok(()),
            CurrentSpec::Constant { speed_m_s, direction_deg } => {
                if !speed_ok(speed_m_s) {
                    Err(invalid("current.speed_m_s", speed_m_s, "0 to 5 m/s"))
                } else if !(direction_deg.is_finite() && direction_deg.abs() <= 360.0) {
                    Err(invalid("current.direction_deg", direction_deg, "-360 to 360 degrees"))
                } else {
                    Ok(())
                }
            }
            CurrentSpec::Vortex { north_m, east_m, radius_m, v_max_m_s } => {
                if !speed_ok(v_max_m_s) {
                    Err(invalid("current.v_max_m_s", v_max_m_s, "0 to 5 m/s"))
                } else if !(radius_m > 0.0 && radius_m <= 1e6) {
                    Err(invalid("current.radius_m", radius_m, "greater than 0, at most 1e6 m"))
                } else if !(north_m.is_finite() && east_m.is_finite()) {
                    Err(invalid("current.north_m/east_m", f64::NAN, "finite"))
                } else {
                    Ok(())
                }
            }
        }
    }
}

impl ControllerOverrides {
    fn validate(&self) -> Result<(), ScenarioError> {
        if let Some(v) = self.speed_m_s.filter(|v| !(*v > 0.0 && *v <= 3.0)) {
            return Err(invalid("controller.speed_m_s", v, "greater than 0, at most 3 m/s"));
        }
        if let Some(v) = self.omega0.filter(|v| !(*v > 0.0 && *v <= 100.0)) {
            return Err(invalid("controller.omega0", v, "greater than 0, at most 100 rad/s"));
        }
        if let Some(v) = self.n_p.filter(|v| !(1..=1000).contains(v)) {
            return Err(invalid("controller.n_p", v as f64, "1 to 1000"));
        }
        if let Some(v) = self.n_c.filter(|v| !(1..=50).contains(v)) {
            return Err(invalid("controller.n_c", v as f64, "1 to 50"));
        }
        let columns = 3 * self.n_c.unwrap_or(MpcConfig::default().n_c);
        if let Some(v) = self.linearise_threads.filter(|v| !(1..=columns).contains(v)) {
            return Err(invalid("controller.linearise_threads", v as f64, "1 to 3 n_c"));
        }
        let pred_substeps = MpcConfig::default().pred_substeps;
        if let Some(v) = self.linearise_substeps.filter(|v| !(1..=pred_substeps).contains(v)) {
            return Err(invalid("controller.linearise_substeps", f64::from(v), "1 to 2 (the prediction's sub-steps)"));
        }
        self.fteso_exponents.as_ref().map_or(Ok(()), |e| e.exponents().map(|_| ()))
    }
}

fn invalid(field: &'static str, value: f64, allowed: &'static str) -> ScenarioError {
    ScenarioError::Invalid { field, value: value.to_string(), allowed }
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
        assert_eq!(s.controller.omega0, Some(1.5));
        assert_eq!(s.controller.velocity, Some(VelocitySource::Measured));
    }

    #[test]
    fn wrong_keys_and_values_are_named() {
        let unknown = Scenario::from_toml("depht_m = 40\n").unwrap_err().to_string();
        assert!(unknown.contains("depht_m"), "{unknown}");
        let range = Scenario::from_toml("duration_s = -1\n").unwrap_err().to_string();
        assert!(range.contains("duration_s"), "{range}");
        let current = Scenario::from_toml("[current]\nkind = \"constant\"\nspeed_m_s = 9\ndirection_deg = 0\n")
            .unwrap_err()
            .to_string();
        assert!(current.contains("current.speed_m_s"), "{current}");
        let kind = Scenario::from_toml("[current]\nkind = \"tidal\"\n").unwrap_err().to_string();
        assert!(kind.contains("tidal"), "{kind}");
        let velocity = Scenario::from_toml("[controller]\nvelocity = \"doppler\"\n").unwrap_err().to_string();
        assert!(velocity.contains("doppler") && velocity.contains("through-water"), "{velocity}");
        for bad in ["0", "3"] {
            let e =
                Scenario::from_toml(&format!("[controller]\nlinearise_substeps = {bad}\n")).unwrap_err().to_string();
            assert!(e.contains("controller.linearise_substeps"), "{e}");
        }
        for bad in ["0.5", "1.0", "\"table3\""] {
            let e = Scenario::from_toml(&format!("[controller]\nfteso_exponents = {bad}\n")).unwrap_err().to_string();
            assert!(e.contains("controller.fteso_exponents") && e.contains("table2"), "{e}");
        }
    }

    #[test]
    fn fteso_exponents_take_an_alpha_or_table2() {
        let exponents = |v: &str| {
            Scenario::from_toml(&format!("[controller]\nfteso_exponents = {v}\n"))
                .unwrap()
                .controller
                .fteso_exponents
                .unwrap()
                .exponents()
                .unwrap()
        };
        assert_eq!(exponents("0.9"), Exponents::Homogeneous { alpha: 0.9 });
        assert_eq!(exponents("\"table2\""), Exponents::PaperTable);
    }
}
