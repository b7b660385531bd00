//! `latency.json` and the `.hgrm` files agree: each stage's file reads back with the JSON's
//! count and maximum, and the JSON reads back as the report.

use eddy_latency::{hgrm, Provenance, Recorder, Report, Stage, SCHEMA_VERSION};
use eddy_shared_types::{Cycle, Header, StageStamps};

/// 200 cycles with spread-out stage durations, including one 3.7 s outlier.
fn recording() -> eddy_latency::Recording {
    let mut recorder = Recorder::new(50_000_000);
    for seq in 0..200_u64 {
        let start = 1_000_000_000 + seq * 50_000_000;
        let mut t = start;
        let mut next = |ns: u64| {
            t += ns;
            t
        };
        let stamps = StageStamps {
            measurement_published_ns: start,
            observer_received_ns: next(5_000 + seq * 37),
            estimate_published_ns: next(40_000 + seq * 611),
            mpc_received_ns: next(8_000 + seq % 7 * 1_000),
            command_published_ns: next(if seq == 150 { 3_700_000_000 } else { 900_000 + seq * 4_321 }),
            command_received_ns: next(6_000 + seq * 13),
        };
        let header = Header { seq, sim_time_s: seq as f64 * 0.05, stamps, ..Header::default() };
        recorder.cycle(&Cycle { header, flags: 0, reserved: 0 });
    }
    recorder.finish()
}

#[test]
fn hgrm_files_read_back_with_the_json_maximum() {
    let recording = recording();
    let provenance = Provenance { git_commit: "0123abc".into(), config_hash: Some("feed".into()), run: "rt".into() };
    let report = Report::new(&recording, 50.0, provenance);
    let json: serde_json::Value = serde_json::to_value(&report).unwrap();
    for (stage, histogram) in Stage::ALL.iter().zip(&recording.histograms) {
        let parsed = hgrm::parse(&hgrm::write(histogram, 1e3)).unwrap();
        let stats = &json["stages"][stage.name()];
        assert_eq!(parsed.total_count, stats["count"].as_u64().unwrap(), "{stage:?}");
        let max_us = stats["max_us"].as_f64().unwrap();
        assert!((parsed.max - max_us).abs() <= max_us * 1e-3, "{stage:?}: {} vs {max_us}", parsed.max);
        assert_eq!(parsed.rows.last().unwrap().value, parsed.max);
    }
    let cycle_max = json["stages"]["cycle"]["max_us"].as_f64().unwrap();
    assert!((cycle_max - 3_700_000.0).abs() < 3_700.0 * 2.0, "{cycle_max}");
    assert_eq!(json["worst"]["seq"], 150);
    assert_eq!(json["worst"]["stage"], "mpc_compute");
    assert_eq!((json["misses"].as_u64(), json["over_budget_cycles"].as_u64()), (Some(0), Some(1)));
}

#[test]
fn json_has_the_documented_fields_and_reads_back() {
    let report =
        Report::new(&recording(), 50.0, Provenance { git_commit: "c".into(), config_hash: None, run: "r".into() });
    let text = serde_json::to_string_pretty(&report).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in [
        "schema_version",
        "git_commit",
        "config_hash",
        "mode",
        "cycles",
        "budget_ms",
        "misses",
        "worst",
        "lost_samples",
        "stages",
    ] {
        assert!(json.get(key).is_some(), "no {key} in {text}");
    }
    for key in ["seq", "sim_time_s", "stage", "us"] {
        assert!(json["worst"].get(key).is_some(), "no worst.{key}");
    }
    let names: Vec<&str> = json["stages"].as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(names.len(), 6);
    for key in ["count", "mean_us", "p50_us", "p90_us", "p99_us", "p999_us", "p9999_us", "max_us"] {
        assert!(json["stages"]["cycle"].get(key).is_some(), "no {key}");
    }
    assert_eq!(json["schema_version"], SCHEMA_VERSION);
    let read_back = serde_json::from_str::<Report>(&text).unwrap();
    assert_eq!(serde_json::to_value(read_back).unwrap(), json);
    assert!(text.find("sim_to_observer").unwrap() < text.find("mpc_to_sim").unwrap(), "pipeline order");
}
