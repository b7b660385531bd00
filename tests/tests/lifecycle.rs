//! Stopping a run: Ctrl-C (SIGINT) to the supervisor, `eddy down`, and a run whose every
//! process was SIGKILLed, after which the next `eddy up` of the name needs no cleanup.

use std::fs;
use std::time::Duration;

use eddy_stack::TelemetryRow;
use eddy_tests::{alive, child_pids, paced_launch, sigkill_stack, signal, wait_gone, Run};

/// A lockstep run paced to at least 2 ms per cycle by its MPC: 200 s take more than 8 s.
fn start_paced(run: &Run, extra: &[&str]) -> std::process::Child {
    let launch = run.launch_file("paced.toml", &paced_launch(2));
    let launch = launch.to_str().expect("UTF-8 path");
    let mut args = vec!["--launch", launch, "--scenario", "current30", "--mode", "lockstep"];
    args.extend(extra);
    run.spawn_up(&args)
}

#[test]
fn sigint_stops_every_child_within_a_second_and_leaves_complete_rows() {
    let run = Run::new();
    let mut up = start_paced(&run, &["--duration", "200"]);
    let status = run.wait_for_cycle(40, Duration::from_secs(90));
    let children = child_pids(&status);
    assert_eq!(children.len(), 5, "{status}"); // observer, mpc, latency tool, recorder, simulator
    signal(up.id() as i32, libc::SIGINT);
    let gone = wait_gone(&children, Duration::from_secs(5)).expect("children still alive 5 s after SIGINT");
    assert!(gone <= Duration::from_secs(1), "the children took {gone:?} to exit");
    assert!(up.wait().expect("waiting for eddy up").success());
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
    assert!(!run.registered());
    let text = fs::read_to_string(run.out().join("timeseries.csv")).expect("timeseries.csv");
    let rows: Vec<TelemetryRow> =
        text.lines().skip(1).map(|l| TelemetryRow::parse(l).expect("a complete row")).collect();
    assert!(rows.len() > 40, "{} rows", rows.len());
    assert!(run.out().join("run.json").exists() && run.out().join("metrics.json").exists());
}

#[test]
fn after_everything_was_sigkilled_the_next_up_starts_clean() {
    let run = Run::new();
    let mut up = start_paced(&run, &["--duration", "200"]);
    let status = run.wait_for_cycle(20, Duration::from_secs(90));
    sigkill_stack(&mut up, &child_pids(&status));
    assert!(!run.files().is_empty(), "a SIGKILLed run should leave files for the next one to clean");
    assert!(run.registered(), "a SIGKILLed supervisor leaves its registry entry");
    let again = run.up(&["--scenario", "current30", "--duration", "5", "--force"]).output().expect("running eddy up");
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
    assert!(!run.registered());
}

#[test]
fn status_and_down_talk_to_a_running_lockstep_run() {
    let run = Run::new();
    let mut up = start_paced(&run, &["--duration", "1000"]);
    let status = run.wait_for_cycle(10, Duration::from_secs(90));
    assert_eq!(status["run"], run.name.as_str());
    assert_eq!(status["mode"], "lockstep");
    assert_eq!(status["scenario"], "current30");
    assert_eq!(status["cycles_max"], 20_000);
    assert_eq!(status["supervisor_pid"], up.id());
    let children = child_pids(&status);
    assert_eq!(children.len(), 5, "{status}"); // observer, mpc, latency tool, recorder, simulator
    assert!(children.iter().all(|p| alive(*p)));
    let text = run.eddy("status", &[]);
    let text = String::from_utf8_lossy(&text.stdout);
    for word in ["simulator", "observer", "mpc", "latency", "running", "lockstep"] {
        assert!(text.contains(word), "no {word:?} in {text}");
    }
    let taken = run.up(&["--force"]).output().expect("running a second eddy up");
    assert_eq!(taken.status.code(), Some(4), "a live run's name must be refused");
    let down = run.eddy("down", &[]);
    assert!(down.status.success(), "{}", String::from_utf8_lossy(&down.stderr));
    assert!(up.wait().expect("waiting for eddy up").success());
    assert!(children.iter().all(|p| !alive(*p)));
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
    assert_eq!(run.eddy("status", &[]).status.code(), Some(4), "status of a finished run");
    let summary = fs::read_to_string(run.out().join("run.json")).expect("run.json");
    assert!(summary.contains("\"completed\": false"), "{summary}");
}
