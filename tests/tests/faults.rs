//! Issue 7, item 1: one process of a realtime run SIGKILLed halfway.
//!
//! - The observer or the MPC: the supervisor restarts it (the observer with `--resume` under
//!   the next generation and the last estimate the supervisor saw), the run flies to its end, the summary counts the restart, and
//!   `timeseries.csv` has every 50 ms period, the ones flown without an observer marked
//!   fallback (flag 2), the ones flown without a command failsafe (flag 1).
//! - The simulator: it owns the clock and the results, so it is not restarted; the supervisor
//!   ends the run cleanly (the others stopped, nothing left in /dev/shm or /tmp/iceoryx2) with
//!   exit code 5, a message naming the simulator failure, `timeseries.csv` cut to complete,
//!   gapless rows and a `run.json` with `"ended_by"`.
//!
//! The runs are realtime, so they take one at a time (a 2-core machine).

use std::fs;
use std::process::Output;
use std::sync::Mutex;
use std::time::Duration;

use eddy_stack::TelemetryRow;
use eddy_tests::{signal, Run};
use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

const FAILSAFE: u32 = 1;
const FALLBACK: u32 = 2;

/// Starts an 8 s realtime run, SIGKILLs `role` at cycle 40, and returns the output of
/// `eddy up` and the status seen 1.5 s after the kill.
fn kill_during_a_realtime_run(run: &Run, role: &str) -> (Output, Value) {
    let mut up = run.up(&["--mode", "realtime", "--scenario", "current30", "--duration", "8"]);
    let child = up
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starting eddy up");
    let status = run.wait_for_cycle(40, Duration::from_secs(60));
    let pid = pid_of(&status, role);
    signal(pid, libc::SIGKILL);
    std::thread::sleep(Duration::from_millis(1500));
    let later = run.status().unwrap_or(Value::Null);
    let output = child.wait_with_output().expect("waiting for eddy up");
    eprintln!(
        "--- {role}: stdout\n{}\n--- stderr\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    (output, later)
}

fn pid_of(status: &Value, role: &str) -> i32 {
    let process = status["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .find(|p| p["role"] == role)
        .expect("the role in the status");
    process["pid"].as_i64().expect("a running process") as i32
}

fn rows(run: &Run) -> Vec<TelemetryRow> {
    let text = fs::read_to_string(run.out().join("timeseries.csv")).expect("timeseries.csv");
    text.lines().skip(1).map(|l| TelemetryRow::parse(l).expect("a complete row")).collect()
}

/// Every period is there: consecutive rows 0.05 s apart, from the first period on.
fn assert_gapless(rows: &[TelemetryRow]) {
    assert!((rows[0].t - 0.05).abs() < 1e-9 || rows[0].t.abs() < 1e-9, "first row at t = {}", rows[0].t);
    for pair in rows.windows(2) {
        let dt = pair[1].t - pair[0].t;
        assert!((dt - 0.05).abs() < 1e-6, "a gap in t: {} → {}", pair[0].t, pair[1].t);
    }
}

fn summary(run: &Run) -> Value {
    serde_json::from_str(&fs::read_to_string(run.out().join("run.json")).expect("run.json")).expect("run.json is JSON")
}

fn restarts_in(stdout: &str) -> u64 {
    let (before, _) = stdout.rsplit_once(" restarts;").expect("the summary line counts restarts");
    before.rsplit(' ').next().and_then(|n| n.parse().ok()).expect("a restart count")
}

fn assert_restarted(role: &str, flag: u32) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let run = Run::new();
    let (output, later) = kill_during_a_realtime_run(&run, role);
    assert!(output.status.success(), "eddy up failed after the {role} was killed");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(restarts_in(&stdout) >= 1, "no restart counted: {stdout}");
    let process =
        later["processes"].as_array().expect("processes").iter().find(|p| p["role"] == role).expect("role").clone();
    assert_eq!(process["restarts"], 1, "{later}");
    assert_eq!(process["state"], "running", "{later}");
    if role == "observer" {
        assert_eq!(process["generation"], 2, "{later}");
        // Started from its predecessor's last estimate, which the supervisor saved.
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains("observer: resuming generation 1's estimate"), "{stderr}");
    }
    let file = summary(&run);
    let rows = rows(&run);
    assert_eq!(rows.len() as u64, file["steps"].as_u64().expect("steps"), "{file}");
    assert!(rows.len() >= 159, "{} rows in 8 s", rows.len());
    assert_gapless(&rows);
    let marked = rows.iter().filter(|r| r.flags & flag != 0).count();
    assert!(marked >= 1, "no period flagged {flag} after the {role} was killed");
    // The restarted process really reconnected: the last 2 s were flown on fresh commands
    // (and, for the observer, on estimates of the new generation), but for the odd missed
    // deadline of a busy machine.
    let tail = &rows[rows.len() - 40..];
    let fresh = tail.iter().filter(|r| r.flags & FAILSAFE == 0).count();
    assert!(fresh >= 30, "{fresh} of the last 40 periods had a command: the {role} did not come back");
    if role == "observer" {
        let estimated = tail.iter().filter(|r| r.flags & FALLBACK == 0 && r.generation == 2).count();
        assert!(
            estimated >= 30,
            "{estimated} of the last 40 periods had a generation-2 estimate: the observer did not come back"
        );
    }
    eprintln!("{role} killed: {} rows, {marked} flagged {flag}, run.json {file}", rows.len());
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
}

#[test]
fn a_sigkilled_observer_is_restarted_and_the_run_completes() {
    assert_restarted("observer", FALLBACK);
}

#[test]
fn a_sigkilled_mpc_is_restarted_and_the_run_completes() {
    assert_restarted("mpc", FAILSAFE);
}

#[test]
fn a_sigkilled_simulator_ends_the_run_cleanly_with_its_rows_kept() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let run = Run::new();
    let (output, _) = kill_during_a_realtime_run(&run, "simulator");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(5), "{stderr}");
    assert!(stderr.contains("simulator failure") && stderr.contains("killed by signal 9"), "{stderr}");
    assert!(run.processes().is_empty(), "still running: {:?}", run.processes());
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
    assert!(!run.registered());
    let rows = rows(&run);
    assert!(rows.len() >= 40, "{} rows kept", rows.len());
    assert_gapless(&rows);
    let file = summary(&run);
    assert_eq!(file["completed"], false);
    assert!(file["ended_by"].as_str().is_some_and(|s| s.contains("simulator")), "{file}");
    assert_eq!(file["steps"].as_u64(), Some(rows.len() as u64), "{file}");
}
