//! End-to-end tests of `eddy maneuver`: the files a run writes, and the refusals that happen
//! before anything runs.

mod common;

use std::fs;
use std::path::Path;

use common::TempDir;
use std::process::Output;

const HEADER: &str = "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,delta_s,delta_r,thrust";

fn maneuver(out: &Path, args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_eddy"))
        .arg("maneuver")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn csv_rows(out: &Path) -> Vec<String> {
    fs::read_to_string(out.join("timeseries.csv")).unwrap().lines().map(String::from).collect()
}

#[test]
fn short_run_writes_csv_png_and_summary() {
    let tmp = TempDir::new("short");
    let o = maneuver(&tmp.out(), &["--duration", "2", "--rudder", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv_rows(&tmp.out());
    assert_eq!(rows[0], HEADER);
    assert_eq!(rows.len(), 1 + (2.0 / 0.05) as usize + 1, "header + one row per period from t = 0");
    assert!(rows[1].starts_with("0,0,0,0,0,0,0,1.5436,"), "{}", rows[1]);
    assert!(rows.last().unwrap().starts_with("2,"));
    assert!(rows[1..].iter().all(|r| r.split(',').count() == 16 && r.split(',').all(|v| v.parse::<f64>().is_ok())));
    let png = fs::read(tmp.out().join("maneuver.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(tmp.out().join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["final"]["t"], 2.0);
    assert!(summary["wall_time_s"].as_f64().unwrap() >= 0.0);
    assert!(String::from_utf8_lossy(&o.stdout).contains("After 2 s"));
}

#[test]
fn runs_are_deterministic() {
    let tmp = TempDir::new("determinism");
    let args = ["--duration", "1", "--stern", "5", "--current-speed", "1", "--current-dir", "45"];
    let (a, b) = (tmp.0.join("a"), tmp.0.join("b"));
    assert!(maneuver(&a, &args).status.success());
    assert!(maneuver(&b, &args).status.success());
    assert_eq!(csv_rows(&a), csv_rows(&b));
}

#[test]
fn invalid_flags_are_refused_before_anything_runs() {
    // (arguments, text the message must contain: the flag and, for a range, the range)
    let cases: &[(&[&str], &[&str])] = &[
        (&["--duration", "-1"], &["--duration", "0 … 3600 s"]),
        (&["--duration", "NaN"], &["--duration", "finite"]),
        (&["--duration", "inf"], &["--duration", "finite"]),
        (&["--thrust", "250"], &["--thrust", "0 … 200 N"]),
        (&["--thrust", "-1"], &["--thrust", "0 … 200 N"]),
        (&["--stern", "25"], &["--stern", "-20 … 20 deg"]),
        (&["--rudder", "-20.5"], &["--rudder", "-20 … 20 deg"]),
        (&["--buoyancy", "0"], &["--buoyancy", "greater than 0 N"]),
        (&["--buoyancy", "-306"], &["--buoyancy", "greater than 0 N"]),
        (&["--current-speed", "-1", "--current-dir", "0"], &["--current-speed", "0 … 5 m/s"]),
        (&["--current-speed", "6", "--current-dir", "0"], &["--current-speed", "0 … 5 m/s"]),
        (&["--current-speed", "1"], &["--current-dir"]),
        (&["--current-dir", "90"], &["--current-speed"]),
        (&["--current-speed", "1", "--current-dir", "90", "--vortex"], &["--vortex"]),
        (&["--bogus"], &["--bogus"]),
    ];
    let tmp = TempDir::new("invalid");
    for (args, expected) in cases {
        let o = maneuver(&tmp.out(), args);
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {msg}");
        for e in *expected {
            assert!(msg.contains(e), "{args:?}: message lacks {e:?}: {msg}");
        }
        assert!(!tmp.out().exists(), "{args:?} wrote into the output directory");
    }
}

#[test]
fn earlier_results_are_kept_unless_forced() {
    let tmp = TempDir::new("force");
    assert!(maneuver(&tmp.out(), &["--duration", "0.1"]).status.success());
    let first = csv_rows(&tmp.out());
    assert_eq!(first.len(), 1 + 3);

    let o = maneuver(&tmp.out(), &["--duration", "0.2"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("--out") && stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(csv_rows(&tmp.out()), first, "the refused run changed the results");

    assert!(maneuver(&tmp.out(), &["--duration", "0.2", "--force"]).status.success());
    assert_eq!(csv_rows(&tmp.out()).len(), 1 + 5);
}

#[test]
fn help_documents_the_exit_codes() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_eddy")).args(["maneuver", "--help"]).output().unwrap();
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for text in ["Exit codes:", "--thrust <N>", "--force", "timeseries.csv"] {
        assert!(help.contains(text), "help lacks {text:?}:\n{help}");
    }
}
