//! An invalid launch file is refused before anything starts, with an error that names the
//! field and exit code 2.

use eddy_tests::Run;

fn assert_refused(text: &str, named: &str) {
    let run = Run::new();
    let launch = run.launch_file("bad.toml", text);
    let output = run.up(&["--launch", launch.to_str().expect("UTF-8 path")]).output().expect("running eddy up");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{text:?}: {stderr}");
    assert!(stderr.contains(named), "{text:?}: the error does not name {named:?}: {stderr}");
    assert!(!run.out().exists(), "{text:?}: created the output directory");
    assert!(!run.registered(), "{text:?}: registered the run");
    assert!(run.files().is_empty() && run.processes().is_empty(), "{text:?}: started something");
}

#[test]
fn an_unknown_key_is_named() {
    assert_refused("[processes.mpc]\nrestarts = 3\n", "restarts");
}

#[test]
fn a_value_out_of_range_is_named() {
    assert_refused("[processes.observer]\nbackoff_ms = 100000\n", "processes.observer.backoff_ms");
}

#[test]
fn a_bad_restart_policy_is_named() {
    assert_refused("[processes.observer]\nrestart = \"always\"\n", "restart = \"always\"");
}

#[test]
fn restarting_the_simulator_is_refused() {
    assert_refused("[processes.simulator]\nrestart = \"on-failure\"\n", "processes.simulator.restart");
}
