//! The sweep file and its expansion into the run list (`runs.jsonl`).
//!
//! Each axis sets one scenario key by its dotted path on the base scenario's serialized form
//! (every field present, unset options as null), which is then deserialized into a
//! [`Scenario`] and validated: any scenario key can be an axis, and a key the scenario does
//! not have, or a value of the wrong type or out of range, is an error that names it.
//! `current_direction_deg` and `current_speed_m_s` set a constant current, `seed` the
//! sensor noise's seed (`sensors.seed` with a sensor suite, else `noise.seed`).

use std::fmt;
use std::path::Path;

use eddy_stack::{ControllerKind, Scenario};
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;

/// The sweep file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: String,
    scenario: String,
    controllers: Vec<String>,
    duration_s: Option<f64>,
    #[serde(default)]
    axes: toml::Table,
}

/// One axis: a scenario key (dotted path, or one of the aliases) and its values.
#[derive(Debug, Clone)]
pub struct Axis {
    pub key: String,
    pub values: Vec<Value>,
}

/// The axis values of one run, in the sweep file's order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AxisValues(pub Vec<(String, Value)>);

impl Serialize for AxisValues {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for AxisValues {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Ordered;
        impl<'de> Visitor<'de> for Ordered {
            type Value = AxisValues;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a map of axis values")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<AxisValues, A::Error> {
                let mut out = Vec::new();
                while let Some(entry) = map.next_entry()? {
                    out.push(entry);
                }
                Ok(AxisValues(out))
            }
        }
        d.deserialize_map(Ordered)
    }
}

/// One run of the list: a line of `runs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    pub index: usize,
    /// Its folder under `runs/`: `<index>-<controller>-<axis values>`.
    pub name: String,
    pub sweep: String,
    pub controller: String,
    pub axes: AxisValues,
    /// FNV-1a (64 bits, hex) of the scenario's canonical JSON and the controller.
    pub hash: String,
    pub scenario: Scenario,
}

/// A sweep file, expanded.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub name: String,
    pub runs: Vec<RunSpec>,
}

/// The aliases and the scenario key each one sets.
const SEED: &str = "seed";
const DIRECTION: &str = "current_direction_deg";
const SPEED: &str = "current_speed_m_s";

impl Sweep {
    /// Reads and expands a sweep file; the error names the key at fault.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        Self::parse(&text, path.parent().unwrap_or(Path::new(".")))
            .map_err(|e| format!("sweep file {}: {e}", path.display()))
    }

    /// Expands sweep file `text`; a scenario file it names is relative to `dir`.
    pub fn parse(text: &str, dir: &Path) -> Result<Self, String> {
        let file: SweepFile = toml::from_str(text).map_err(|e| e.message().to_owned())?;
        if file.controllers.is_empty() {
            return Err("`controllers` is empty: name at least one of fteso-mpc, leso-mpc, mpc".into());
        }
        let controllers = file
            .controllers
            .iter()
            .map(|c| c.parse::<ControllerKind>().map_err(|e| format!("`controllers`: {e}")))
            .collect::<Result<Vec<_>, _>>()?;
        let scenario_path = if file.scenario.ends_with(".toml") {
            dir.join(&file.scenario).to_string_lossy().into_owned()
        } else {
            file.scenario.clone()
        };
        let mut base =
            Scenario::load(&scenario_path).map_err(|e| format!("`scenario` = \"{}\": {e}", file.scenario))?;
        base.name = file.name.clone();
        if let Some(d) = file.duration_s {
            base.duration_s = d;
            base.validate().map_err(|e| format!("`duration_s`: {e}"))?;
        }
        let axes = axes(&file.axes, &axis_order(text))?;
        let base_json = serde_json::to_value(&base).map_err(|e| e.to_string())?;
        check_aliases(&axes, &base)?;
        for axis in &axes {
            if ![SEED, DIRECTION, SPEED].contains(&axis.key.as_str()) {
                pointer(&axis.key).and_then(|p| base_json.pointer(&p).map(|_| ())).ok_or_else(|| {
                    format!("axis `{}`: the scenario has no such setting (keys are a scenario file's, dotted: e.g. noise.seed)", axis.key)
                })?;
            }
        }
        let combos: usize = axes.iter().map(|a| a.values.len()).product::<usize>() * controllers.len();
        let width = (combos.max(1) - 1).to_string().len().max(4);
        let mut runs = Vec::with_capacity(combos);
        let mut picks = vec![0usize; axes.len()];
        loop {
            let values: Vec<(String, Value)> =
                axes.iter().zip(&picks).map(|(a, &k)| (a.key.clone(), a.values[k].clone())).collect();
            let scenario = scenario_of(&base_json, &values)?;
            for &controller in &controllers {
                let index = runs.len();
                let name = slug(index, width, controller, &values);
                runs.push(RunSpec {
                    index,
                    name,
                    sweep: file.name.clone(),
                    controller: controller.to_string(),
                    axes: AxisValues(values.clone()),
                    hash: config_hash(&scenario, controller),
                    scenario: scenario.clone(),
                });
            }
            // The next combination, last axis fastest.
            let mut i = axes.len();
            loop {
                if i == 0 {
                    return Ok(Self { name: file.name, runs });
                }
                i -= 1;
                picks[i] += 1;
                if picks[i] < axes[i].values.len() {
                    break;
                }
                picks[i] = 0;
            }
        }
    }

    /// The run list as `runs.jsonl`: one JSON object per line, in index order.
    pub fn runs_jsonl(&self) -> String {
        let mut out = String::new();
        for run in &self.runs {
            out.push_str(&serde_json::to_string(run).expect("a run serializes"));
            out.push('\n');
        }
        out
    }

    /// Reads a run list back from `runs.jsonl` text.
    pub fn from_jsonl(text: &str) -> Result<Vec<RunSpec>, String> {
        text.lines()
            .enumerate()
            .map(|(i, line)| serde_json::from_str(line).map_err(|e| format!("line {}: {e}", i + 1)))
            .collect()
    }
}

/// The stable hash of one run's configuration: FNV-1a over the scenario's JSON (fields in
/// declaration order, floats in shortest round-trip form) and the controller's name.
pub fn config_hash(scenario: &Scenario, controller: ControllerKind) -> String {
    let json = serde_json::to_string(scenario).expect("a scenario serializes");
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in json.bytes().chain([0]).chain(controller.name().bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The positions of the `[axes]` keys in the file (dotted keys of nested tables included), so
/// that the run list follows the file's order rather than the alphabet.
fn axis_order(text: &str) -> Vec<(String, usize)> {
    fn walk(prefix: &str, table: &toml::de::DeTable, out: &mut Vec<(String, usize)>) {
        for (k, v) in table.iter() {
            let key = if prefix.is_empty() { k.get_ref().to_string() } else { format!("{prefix}.{}", k.get_ref()) };
            out.push((key.clone(), k.span().start));
            if let toml::de::DeValue::Table(t) = v.get_ref() {
                walk(&key, t, out);
            }
        }
    }
    let mut out = Vec::new();
    if let Ok(doc) = toml::de::DeTable::parse(text) {
        for (k, v) in doc.get_ref().iter() {
            if k.get_ref() == "axes" {
                if let toml::de::DeValue::Table(t) = v.get_ref() {
                    walk("", t, &mut out);
                }
            }
        }
    }
    out
}

/// The axes of `[axes]`, in file order: a list, a range `{ from, to, step }`, or a table of
/// further keys (TOML's unquoted dotted keys).
fn axes(table: &toml::Table, order: &[(String, usize)]) -> Result<Vec<Axis>, String> {
    fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<Axis>) -> Result<(), String> {
        for (k, v) in table {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            match v {
                toml::Value::Table(t) if !t.contains_key("from") && !t.contains_key("to") => flatten(&key, t, out)?,
                _ => out.push(Axis { values: values(&key, v)?, key }),
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    flatten("", table, &mut out)?;
    let position = |key: &str| order.iter().find(|(k, _)| k == key).map_or(usize::MAX, |(_, p)| *p);
    out.sort_by_key(|a| position(&a.key));
    Ok(out)
}

/// An axis's values: a non-empty list, or `{ from, to, step }` (step 1 by default; integers
/// if all three are).
fn values(key: &str, v: &toml::Value) -> Result<Vec<Value>, String> {
    let json = |v: &toml::Value| serde_json::to_value(v).map_err(|e| format!("axis `{key}`: {e}"));
    match v {
        toml::Value::Array(a) if a.is_empty() => Err(format!("axis `{key}` is empty: give it at least one value")),
        toml::Value::Array(a) => a.iter().map(json).collect(),
        toml::Value::Table(t) => {
            if let Some(bad) = t.keys().find(|k| !["from", "to", "step"].contains(&k.as_str())) {
                return Err(format!("axis `{key}`: unknown key `{bad}` (a range has from, to and step)"));
            }
            let (Some(from), Some(to)) = (t.get("from"), t.get("to")) else {
                return Err(format!("axis `{key}`: a range needs both `from` and `to`"));
            };
            let step = t.get("step").cloned().unwrap_or(toml::Value::Integer(1));
            let values: Vec<Value> = match (from, to, &step) {
                (toml::Value::Integer(a), toml::Value::Integer(b), toml::Value::Integer(s)) if *s > 0 => {
                    (*a..=*b).step_by(*s as usize).map(Value::from).collect()
                }
                _ => {
                    let num = |v: &toml::Value, name: &str| {
                        v.as_float()
                            .or_else(|| v.as_integer().map(|i| i as f64))
                            .ok_or_else(|| format!("axis `{key}`: `{name}` is not a number"))
                    };
                    let (a, b, s) = (num(from, "from")?, num(to, "to")?, num(&step, "step")?);
                    if !(s > 0.0 && s.is_finite() && a.is_finite() && b.is_finite()) {
                        return Err(format!("axis `{key}`: `step` must be greater than 0"));
                    }
                    let n = ((b - a) / s + 1e-9).floor();
                    if n < 0.0 {
                        vec![]
                    } else {
                        (0..=n as usize).map(|k| Value::from(((a + k as f64 * s) * 1e9).round() / 1e9)).collect()
                    }
                }
            };
            if values.is_empty() {
                return Err(format!("axis `{key}` is empty: `from` is past `to`"));
            }
            Ok(values)
        }
        _ => Err(format!("axis `{key}`: give a list of values or {{ from, to, step }}")),
    }
}

/// `current_direction_deg` alone or `current_speed_m_s` alone takes the other from the base
/// scenario's constant current; with another current it needs both.
fn check_aliases(axes: &[Axis], base: &Scenario) -> Result<(), String> {
    let has = |k| axes.iter().any(|a| a.key == k);
    let constant = matches!(base.current, eddy_stack::CurrentSpec::Constant { .. });
    for (k, other) in [(DIRECTION, SPEED), (SPEED, DIRECTION)] {
        if has(k) && !has(other) && !constant {
            return Err(format!("axis `{k}`: the base scenario's current is not constant, so `{other}` is needed too"));
        }
    }
    Ok(())
}

/// The JSON pointer of a dotted key, e.g. `noise.seed` → `/noise/seed`.
fn pointer(key: &str) -> Option<String> {
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return None;
    }
    Some(key.split('.').map(|k| format!("/{}", k.replace('~', "~0").replace('/', "~1"))).collect())
}

/// The base scenario with one combination of axis values applied.
fn scenario_of(base: &Value, values: &[(String, Value)]) -> Result<Scenario, String> {
    let mut json = base.clone();
    let what = || values.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ");
    for (key, value) in values {
        match key.as_str() {
            DIRECTION | SPEED => {
                let current = &mut json["current"];
                if current["kind"] != "constant" {
                    *current = serde_json::json!({ "kind": "constant", "speed_m_s": 0.0, "direction_deg": 0.0 });
                }
                current[if key == DIRECTION { "direction_deg" } else { "speed_m_s" }] = value.clone();
            }
            // The seed of whichever noise the scenario has: the sensor suite's, or `[noise]`'s.
            SEED if json["sensors"]["profile"] != "ideal" => json["sensors"]["seed"] = value.clone(),
            SEED => json["noise"]["seed"] = value.clone(),
            _ => {
                let slot = pointer(key)
                    .and_then(|p| json.pointer_mut(&p))
                    .ok_or_else(|| format!("axis `{key}`: the scenario has no such setting here ({})", what()))?;
                *slot = value.clone();
            }
        }
    }
    let scenario: Scenario = serde_json::from_value(json).map_err(|e| format!("axes {}: {e}", what()))?;
    scenario.validate().map_err(|e| format!("axes {}: {e}", what()))?;
    Ok(scenario)
}

/// A run's folder name: its index (zero-padded to `width`), the controller and the axis values.
fn slug(index: usize, width: usize, controller: ControllerKind, values: &[(String, Value)]) -> String {
    let mut name = format!("{index:0width$}-{controller}");
    for (_, v) in values {
        name.push('-');
        let text = match v {
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        name.extend(text.chars().map(|c| if c.is_ascii_alphanumeric() || c == '.' || c == '_' { c } else { '_' }));
    }
    name.truncate(120);
    name
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Sweep, String> {
        Sweep::parse(text, Path::new("."))
    }

    const BASE: &str =
        "name = \"t\"\nscenario = \"current30\"\ncontrollers = [\"fteso-mpc\", \"mpc\"]\nduration_s = 60\n";

    #[test]
    fn axes_expand_in_file_order_last_axis_fastest() {
        let s = parse(&format!(
            "{BASE}[axes]\ncurrent_speed_m_s = [0.5, 1.0]\ncurrent_direction_deg = {{ from = 0, to = 90, step = 45 }}\n"
        ))
        .unwrap();
        assert_eq!(s.runs.len(), 2 * 3 * 2);
        let r = &s.runs[3];
        assert_eq!(r.index, 3);
        assert_eq!(r.controller, "mpc");
        assert_eq!(r.axes.0[0], ("current_speed_m_s".to_string(), Value::from(0.5)));
        assert_eq!(r.axes.0[1], ("current_direction_deg".to_string(), Value::from(45)));
        assert_eq!(r.name, "0003-mpc-0.5-45");
        assert_eq!(r.scenario.current, eddy_stack::CurrentSpec::Constant { speed_m_s: 0.5, direction_deg: 45.0 });
        assert_eq!(r.scenario.duration_s, 60.0);
        // Deterministic, and the jsonl reads back as it was.
        let again = parse(&format!(
            "{BASE}[axes]\ncurrent_speed_m_s = [0.5, 1.0]\ncurrent_direction_deg = {{ from = 0, to = 90, step = 45 }}\n"
        ))
        .unwrap();
        assert_eq!(s.runs_jsonl(), again.runs_jsonl());
        assert_eq!(Sweep::from_jsonl(&s.runs_jsonl()).unwrap(), s.runs);
        let hashes: std::collections::HashSet<_> = s.runs.iter().map(|r| &r.hash).collect();
        assert_eq!(hashes.len(), s.runs.len());
    }

    #[test]
    fn seeds_dotted_keys_and_float_ranges() {
        let s = parse(&format!(
            "{BASE}[axes]\nseed = {{ from = 1, to = 3 }}\n\"mpc.n_p\" = [40, 60]\ndepth_m = {{ from = 10.0, to = 10.3, step = 0.1 }}\n"
        ))
        .unwrap();
        assert_eq!(s.runs.len(), 3 * 2 * 4 * 2);
        assert_eq!(s.runs[0].scenario.noise.seed, 1);
        assert_eq!(s.runs[0].scenario.mpc.n_p, 40);
        let depths: Vec<f64> = s.runs.iter().take(8).step_by(2).map(|r| r.scenario.depth_m).collect();
        assert_eq!(depths, [10.0, 10.1, 10.2, 10.3]);
    }

    #[test]
    fn the_seed_axis_seeds_the_sensor_suite_when_there_is_one() {
        let dir = std::env::temp_dir().join(format!("eddy-sweep-seed-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scenario = dir.join("suite.toml");
        std::fs::write(&scenario, "[sensors]\nprofile = \"remus100\"\n").unwrap();
        let text = "name = \"s\"\nscenario = \"suite.toml\"\ncontrollers = [\"mpc\"]\n[axes]\nseed = [4, 5]\n";
        let s = Sweep::parse(text, &dir);
        std::fs::remove_dir_all(&dir).unwrap();
        let s = s.unwrap();
        let seeds: Vec<_> = s.runs.iter().map(|r| (r.scenario.sensors.seed, r.scenario.noise.seed)).collect();
        assert_eq!(seeds, [(4, 0), (5, 0)]);
    }

    #[test]
    fn unknown_keys_and_empty_axes_are_named() {
        let cases = [
            ("colour = 1\n", "colour"),
            ("[axes]\n\"plant.dampin\" = [0.8, 1.0]\n", "plant.dampin"),
            ("[axes]\nseed = []\n", "seed"),
            ("[axes]\nseed = { from = 5, to = 1 }\n", "seed"),
            ("[axes]\nseed = { from = 1, stop = 3 }\n", "stop"),
            ("[axes]\ndepth_m = [\"deep\"]\n", "depth_m"),
            ("[axes]\ndepth_m = [-5.0]\n", "depth_m"),
        ];
        for (extra, key) in cases {
            let e = parse(&format!("{BASE}{extra}")).unwrap_err();
            assert!(e.contains(key), "{extra}: {e}");
        }
        let e =
            parse("name = \"t\"\nscenario = \"vortex\"\ncontrollers = [\"mpc\"]\n[axes]\ncurrent_speed_m_s = [1.0]\n")
                .unwrap_err();
        assert!(e.contains("current_direction_deg"), "{e}");
        let e = parse("name = \"t\"\nscenario = \"vortex\"\ncontrollers = [\"pid\"]\n").unwrap_err();
        assert!(e.contains("controllers"), "{e}");
    }

    #[test]
    fn no_axes_is_one_run_per_controller() {
        let s = parse(BASE).unwrap();
        assert_eq!(s.runs.len(), 2);
        assert_eq!(s.runs[0].name, "0000-fteso-mpc");
    }
}
