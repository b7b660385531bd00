//! Issue 20: flight.mcap read by an independent reader, the PyPI `mcap` package in a venv of
//! its own (tests/python/read_flight.py), for a 60 s realtime stack run, `eddy mission` and
//! `eddy export`: every topic has its JSON Schema, each sample topic holds one message per
//! cycle, every message decodes, and the telemetry equals timeseries.csv. Without
//! python3-venv the reader tests say so and pass without checking (`.ci/run` installs it).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use eddy_tests::{eddy, Run};
use serde_json::Value;

/// The sample topics, one message per cycle each.
const SAMPLES: [&str; 4] = ["/eddy/measurement", "/eddy/estimate", "/eddy/command", "/eddy/cycle"];
const TOPICS: [&str; 6] =
    ["/eddy/measurement", "/eddy/estimate", "/eddy/command", "/eddy/cycle", "/eddy/telemetry", "/eddy/events"];

/// The venv's python with `mcap` installed, made once per machine; None (said on stderr)
/// without python3-venv.
fn python() -> Option<&'static Path> {
    static PYTHON: OnceLock<Option<PathBuf>> = OnceLock::new();
    PYTHON
        .get_or_init(|| {
            let venv = Path::new("/tmp/eddy-tests/mcap-venv");
            let python = venv.join("bin/python");
            let has_mcap = |p: &Path| Command::new(p).args(["-c", "import mcap"]).status().is_ok_and(|s| s.success());
            if has_mcap(&python) {
                return Some(python);
            }
            let made = Command::new("python3").args(["-m", "venv", "--clear"]).arg(venv).output();
            if !made.as_ref().is_ok_and(|o| o.status.success()) {
                let why = made.map_or_else(|e| e.to_string(), |o| String::from_utf8_lossy(&o.stderr).into_owned());
                eprintln!("SKIPPED: no python3 venv ({}); apt-get install python3-venv", why.trim());
                return None;
            }
            let pip = Command::new(&python).args(["-m", "pip", "install", "--quiet", "mcap"]).output().expect("pip");
            assert!(pip.status.success(), "pip install mcap: {}", String::from_utf8_lossy(&pip.stderr));
            Some(python)
        })
        .as_deref()
}

/// What the independent reader makes of `flight`, beside `timeseries` if given.
fn read(python: &Path, flight: &Path, timeseries: Option<&Path>) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("python/read_flight.py");
    let output = Command::new(python).arg(script).arg(flight).args(timeseries).output().expect("running python");
    assert!(output.status.success(), "read_flight.py: {}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).expect("the reader's JSON")
}

/// Every topic has its JSON Schema, no message fails, the telemetry equals the file's rows
/// (`rows` of them), and the metadata has `records`.
fn assert_readable(read: &Value, topics: &[&str], rows: u64, records: &[&str]) {
    for topic in topics {
        let t = &read["topics"][topic];
        assert_eq!((t["schema_encoding"].as_str(), t["message_encoding"].as_str()), (Some("jsonschema"), Some("json")));
        assert!(t["schema"].as_str().is_some_and(|s| !s.is_empty()), "{topic}: {t}");
    }
    assert_eq!(read["undecoded"], 0, "{read}");
    assert_eq!((read["telemetry_rows"].as_u64(), read["csv_rows"].as_u64()), (Some(rows), Some(rows)), "{read}");
    assert_eq!(read["telemetry_differ"], 0, "{read}");
    for record in records {
        assert!(read["metadata"].as_array().unwrap().iter().any(|m| m == record), "no metadata {record}: {read}");
    }
}

fn messages(read: &Value, topic: &str) -> u64 {
    read["topics"][topic]["messages"].as_u64().unwrap_or(0)
}

#[test]
fn a_realtime_stack_run_is_read_by_an_independent_reader() {
    let Some(python) = python() else { return };
    let run = Run::new();
    let output = run.up(&["--mode", "realtime", "--duration", "60"]).output().expect("running eddy up");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let out = run.out();
    let read = read(python, &out.join("flight.mcap"), Some(&out.join("timeseries.csv")));
    assert_readable(&read, &TOPICS, 1200, &["run", "settings", "launch", "clock"]);
    for topic in SAMPLES {
        assert!(messages(&read, topic).abs_diff(1200) <= 1, "{topic}: {read}");
    }
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    let recorder = &summary["recorder"];
    assert_eq!((recorder["write_failures"].as_u64(), recorder["dropped"].as_u64()), (Some(0), Some(0)), "{recorder}");
    eprintln!(
        "realtime 60 s: {} missed deadlines; recorder lost {}, lag p50 {} ms, p99 {} ms, {} bytes",
        summary["missed_deadlines"],
        recorder["lost"],
        recorder["lag_ms"]["p50"],
        recorder["lag_ms"]["p99"],
        recorder["bytes"]
    );
}

#[test]
fn a_mission_is_read_by_an_independent_reader() {
    let Some(python) = python() else { return };
    let run = Run::new();
    let out = run.out();
    let status = Command::new(eddy())
        .args(["mission", "--duration", "60", "--quiet", "--out"])
        .arg(&out)
        .status()
        .expect("running eddy mission");
    assert!(status.success());
    let read = read(python, &out.join("flight.mcap"), Some(&out.join("timeseries.csv")));
    assert_readable(&read, &TOPICS, 1200, &["run", "settings", "clock"]);
    for topic in SAMPLES {
        assert_eq!(messages(&read, topic), 1200, "{topic}: {read}");
    }
}

#[test]
fn an_export_of_an_older_run_is_read_by_an_independent_reader() {
    let Some(python) = python() else { return };
    let run = Run::new();
    let out = run.out();
    let status = Command::new(eddy())
        .args(["mission", "--duration", "60", "--quiet", "--record", "none", "--out"])
        .arg(&out)
        .status()
        .expect("running eddy mission");
    assert!(status.success());
    assert!(!out.join("flight.mcap").exists());
    let export = Command::new(eddy()).arg("export").arg(&out).output().expect("running eddy export");
    assert_eq!(export.status.code(), Some(2), "--mcap is required");
    let export = Command::new(eddy()).arg("export").arg(&out).arg("--mcap").output().expect("running eddy export");
    assert!(export.status.success(), "{}", String::from_utf8_lossy(&export.stderr));
    let read = read(python, &out.join("flight.mcap"), Some(&out.join("timeseries.csv")));
    assert_readable(&read, &TOPICS, 1200, &["run", "export", "clock", "metrics"]);
    for topic in SAMPLES {
        assert_eq!(messages(&read, topic), 1200, "{topic}: {read}");
    }
    let again = Command::new(eddy()).arg("export").arg(&out).arg("--mcap").output().expect("running eddy export");
    assert_eq!(again.status.code(), Some(3), "an existing flight.mcap is kept without --force");
}

#[test]
fn a_full_disk_is_refused_before_the_run() {
    let run = Run::new();
    let small = run.dir.join("small");
    std::fs::create_dir_all(&small).unwrap();
    let mounted = Command::new("mount").args(["-t", "tmpfs", "-o", "size=8m", "tmpfs"]).arg(&small).output();
    if !mounted.as_ref().is_ok_and(|o| o.status.success()) {
        eprintln!("SKIPPED: cannot mount a small tmpfs here (not root?)");
        return;
    }
    let mut up = Command::new(eddy());
    let up = up.args(["up", "--run", run.name.as_str(), "--duration", "600", "--out"]).arg(small.join("out")).output();
    let mission = Command::new(eddy()).args(["mission", "--duration", "600", "--out"]).arg(small.join("m")).output();
    let _ = Command::new("umount").arg(&small).status();
    for output in [up.unwrap(), mission.unwrap()] {
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(3), "{stderr}");
        assert!(stderr.contains("MB free") && stderr.contains("--record none"), "{stderr}");
    }
}
