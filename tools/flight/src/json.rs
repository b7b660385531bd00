//! The samples as JSON messages, each type with its JSON Schema, for Foxglove's `jsonschema` +
//! `json` channels (no plugin needed). One field list per sample type drives the schema, the
//! encoding and the decoding, so a field added to a sample is one line here.
//!
//! Numbers are written in serde_json's shortest round-trip form and read back with
//! `float_roundtrip`, so a decoded sample equals the recorded one to the bit; a non-finite
//! float (JSON has none) is written as `null` and read back as NaN.

use eddy_shared_types::{Command, Cycle, Estimate, Header, Measurement, StageStamps};
use serde_json::{json, Map, Value};

/// A value of a JSON message: its schema, how it is written and read back.
pub trait Field: Sized {
    /// The JSON Schema of the value, with `description`.
    fn schema(description: &str) -> Value;
    /// Appends the value as JSON.
    fn write(&self, out: &mut Vec<u8>);
    /// The value back from JSON.
    fn read(value: &Value) -> Result<Self, String>;
}

impl Field for f64 {
    fn schema(description: &str) -> Value {
        json!({ "type": ["number", "null"], "description": description })
    }

    fn write(&self, out: &mut Vec<u8>) {
        if self.is_finite() {
            serde_json::to_writer(out, self).expect("a number is written to memory");
        } else {
            out.extend_from_slice(b"null");
        }
    }

    fn read(value: &Value) -> Result<Self, String> {
        match value {
            Value::Null => Ok(f64::NAN),
            v => v.as_f64().ok_or_else(|| format!("{v} is not a number")),
        }
    }
}

macro_rules! integer_field {
    ($($t:ty),*) => {$(
        impl Field for $t {
            fn schema(description: &str) -> Value {
                json!({ "type": "integer", "minimum": 0, "description": description })
            }

            fn write(&self, out: &mut Vec<u8>) {
                serde_json::to_writer(out, self).expect("a number is written to memory");
            }

            fn read(value: &Value) -> Result<Self, String> {
                value.as_u64().and_then(|v| <$t>::try_from(v).ok()).ok_or_else(|| format!("{value} is not a {}", stringify!($t)))
            }
        }
    )*};
}
integer_field!(u32, u64);

impl<const N: usize> Field for [f64; N] {
    fn schema(description: &str) -> Value {
        json!({ "type": "array", "items": f64::schema(""), "minItems": N, "maxItems": N, "description": description })
    }

    fn write(&self, out: &mut Vec<u8>) {
        out.push(b'[');
        for (i, v) in self.iter().enumerate() {
            if i > 0 {
                out.push(b',');
            }
            v.write(out);
        }
        out.push(b']');
    }

    fn read(value: &Value) -> Result<Self, String> {
        let items = value.as_array().filter(|a| a.len() == N).ok_or_else(|| format!("not an array of {N}"))?;
        let mut out = [0.0; N];
        for (o, v) in out.iter_mut().zip(items) {
            *o = f64::read(v)?;
        }
        Ok(out)
    }
}

/// The schema of the field `_field` picks, with `description`: lets the field list name a field
/// without its type.
pub fn schema_of<S, T: Field>(_field: fn(&S) -> &T, description: &str) -> Value {
    T::schema(description)
}

/// `"key":` after a comma unless it is the first.
pub fn key(out: &mut Vec<u8>, name: &str, first: &mut bool) {
    if !std::mem::take(first) {
        out.push(b',');
    }
    out.push(b'"');
    out.extend_from_slice(name.as_bytes());
    out.extend_from_slice(b"\":");
}

/// [`Field`] for a struct from its field list: `record!(Type, "title" { field: "description", ... })`.
/// The struct must be `Default` (what decoding starts from).
macro_rules! record {
    ($t:ty, $title:literal { $($field:ident: $doc:literal),* $(,)? }) => {
        impl Field for $t {
            fn schema(description: &str) -> Value {
                let mut properties = Map::new();
                $(properties.insert(stringify!($field).into(), schema_of(|s: &$t| &s.$field, $doc));)*
                json!({
                    "title": $title,
                    "description": description,
                    "type": "object",
                    "properties": properties,
                    "required": [$(stringify!($field)),*],
                })
            }

            fn write(&self, out: &mut Vec<u8>) {
                let mut first = true;
                out.push(b'{');
                $(key(out, stringify!($field), &mut first); self.$field.write(out);)*
                out.push(b'}');
            }

            fn read(value: &Value) -> Result<Self, String> {
                let mut s = <$t>::default();
                $(
                    let v = value.get(stringify!($field)).ok_or(concat!("no field ", stringify!($field)))?;
                    s.$field = Field::read(v).map_err(|e| format!("{}: {e}", stringify!($field)))?;
                )*
                Ok(s)
            }
        }
    };
}

record!(StageStamps, "eddy.StageStamps" {
    measurement_published_ns: "simulator published the measurement (CLOCK_MONOTONIC ns; 0: not passed)",
    observer_received_ns: "observer received the measurement",
    estimate_published_ns: "observer published the estimate",
    mpc_received_ns: "MPC had both inputs of the cycle",
    command_published_ns: "MPC published the command",
    command_received_ns: "simulator received the command",
});

record!(Header, "eddy.Header" {
    seq: "control cycle k",
    sim_time_s: "simulated time of the cycle's measurement (s)",
    stamps: "when the cycle passed each stage",
    generation: "observer generation (0: not from an observer)",
    layout_version: "sample layout version of the writer",
});

record!(Measurement, "eddy.Measurement" {
    header: "the cycle",
    eta: "measured pose (x, y, z, phi, theta, psi), NED: m, rad",
    nu: "measured body velocity (u, v, w, p, q, r): m/s, rad/s",
    nu_r: "velocity through the water: m/s, rad/s",
    actuators: "actuators standing: thrust (N), delta_s, delta_r (rad)",
    flags: "1: failsafe",
    reserved: "always 0",
});

record!(Estimate, "eddy.Estimate" {
    header: "the cycle",
    kind: "observer: 0 none, 1 LESO, 2 FTESO",
    flags: "1 shadow, 2 take-over announcement, 4 abandon",
    z1: "estimated pose: m, rad",
    z2: "estimated earth-frame velocity: m/s, rad/s",
    z3: "estimated lumped disturbance: m/s², rad/s²",
    d_hat: "disturbance handed to the MPC: m/s², rad/s²",
    rejected_inputs: "measurements this observer has rejected so far",
});

record!(Command, "eddy.Command" {
    header: "the cycle",
    u_c: "commanded thrust (N), delta_s, delta_r (rad)",
    status: "MPC: 0 converged, 1 iteration limit, 2 time budget, 3 failed",
    flags: "1 fallback (no observer), 2 cold start",
    sqp_iterations: "SQP iterations",
    reserved: "always 0",
    solve_ns: "wall-clock time of the solve (ns)",
    q_v: "adaptive state weights (Eq. 13)",
    r_weight: "adaptive input weights (Eq. 14)",
    d_hat_used: "disturbance the MPC used: m/s², rad/s²",
});

record!(Cycle, "eddy.Cycle" {
    header: "the applied command's header (the measurement's without a command in time)",
    flags: "1 failsafe, 2 missed deadline, 4 realtime",
    reserved: "always 0",
});

/// `value` as a JSON message.
pub fn encode<T: Field>(value: &T) -> Vec<u8> {
    let mut out = Vec::with_capacity(1024);
    value.write(&mut out);
    out
}

/// A JSON message back as `T`.
pub fn decode<T: Field>(data: &[u8]) -> Result<T, String> {
    let value: Value = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    T::read(&value)
}

/// The JSON Schema document of a message type.
pub fn schema<T: Field>(description: &str) -> Vec<u8> {
    let mut schema = T::schema(description);
    schema["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    serde_json::to_vec_pretty(&schema).expect("a schema is plain data")
}

/// The telemetry message of a `timeseries.csv` row: one number per column, named by the
/// header, each the row's own text (Rust's shortest round-trip form is a JSON number), so the
/// message holds exactly what the file does; a value that is no finite number is `null`.
pub fn telemetry(columns: &[&str], line: &str) -> Result<Vec<u8>, String> {
    let values: Vec<&str> = line.trim_end().split(',').collect();
    if values.len() != columns.len() {
        return Err(format!("{} values for {} columns", values.len(), columns.len()));
    }
    let mut out = Vec::with_capacity(line.len() + 16 * columns.len());
    let mut first = true;
    out.push(b'{');
    for (name, text) in columns.iter().zip(values) {
        key(&mut out, name, &mut first);
        let finite = text.parse::<f64>().is_ok_and(f64::is_finite);
        out.extend_from_slice(if finite { text.as_bytes() } else { b"null" });
    }
    out.push(b'}');
    Ok(out)
}

/// The schema of [`telemetry`]: every column a number.
pub fn telemetry_schema(columns: &[&str]) -> Vec<u8> {
    let properties: Map<String, Value> = columns.iter().map(|c| ((*c).to_owned(), f64::schema(""))).collect();
    let schema = json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "eddy.Telemetry",
        "description": "one row of timeseries.csv: its columns, README's `What a run writes`",
        "type": "object",
        "properties": properties,
        "required": columns,
    });
    serde_json::to_vec_pretty(&schema).expect("a schema is plain data")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_reads_back_to_the_bit() {
        let mut e = Estimate::default();
        e.header.seq = 7;
        e.header.stamps.estimate_published_ns = u64::MAX - 3;
        e.z1 = [0.1 + 0.2, -1.0 / 3.0, 1e-300, 1e300, -0.0, 5e-324];
        e.z3[2] = f64::NAN;
        e.d_hat[4] = f64::INFINITY;
        e.rejected_inputs = 3;
        let back: Estimate = decode(&encode(&e)).unwrap();
        assert_eq!(back.z1.map(f64::to_bits), e.z1.map(f64::to_bits));
        assert!(back.z3[2].is_nan() && back.d_hat[4].is_nan(), "non-finite values come back as NaN");
        assert_eq!((back.header, back.rejected_inputs), (e.header, 3));
        let c = Command { solve_ns: 12, q_v: [2.5; 6], ..Command::default() };
        assert_eq!(decode::<Command>(&encode(&c)).unwrap(), c);
    }

    #[test]
    fn the_schema_names_every_field_and_the_message_has_them() {
        let schema: Value = serde_json::from_slice(&schema::<Measurement>("m")).unwrap();
        let message: Value = serde_json::from_slice(&encode(&Measurement::default())).unwrap();
        let required: Vec<&str> = schema["required"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
        assert_eq!(required, ["header", "eta", "nu", "nu_r", "actuators", "flags", "reserved"]);
        for name in required {
            assert!(message.get(name).is_some(), "{name}");
        }
        assert_eq!(schema["properties"]["header"]["properties"]["stamps"]["title"], "eddy.StageStamps");
        assert!(decode::<Measurement>(b"{\"eta\":[]}").is_err());
    }

    #[test]
    fn a_telemetry_row_is_its_csv_text() {
        let message = telemetry(&["t", "x", "flags"], "0.05,-1e-7,NaN\n").unwrap();
        assert_eq!(message, b"{\"t\":0.05,\"x\":-1e-7,\"flags\":null}");
        assert!(telemetry(&["t"], "1,2").is_err());
    }
}
