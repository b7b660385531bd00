//! Issue 7, item 4: invalid configuration and command lines (launch files, scenario files,
//! `eddy up` flags, node and latency flags) are refused before anything starts, with an error
//! that names the field and exit code 2: no output directory, no registry entry, no process
//! and no file in /dev/shm or below the run's iceoryx2 root path.

use std::process::{Command, Output};

use eddy_tests::{eddy, Run};

/// Runs `eddy <args>` (`RUN` and `OUT` replaced by the run's name and output directory) and
/// checks the refusal.
fn assert_refused(run: &Run, args: &[&str], named: &str) {
    let out = run.out();
    let out = out.to_str().expect("UTF-8 path");
    let args: Vec<&str> = args
        .iter()
        .map(|a| {
            if *a == "RUN" {
                run.name.as_str()
            } else if *a == "OUT" {
                out
            } else {
                a
            }
        })
        .collect();
    let output: Output = Command::new(eddy()).args(&args).output().expect("running eddy");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(stderr.contains(named), "{args:?}: the error does not name {named:?}: {stderr}");
    assert!(!run.out().exists(), "{args:?}: created the output directory");
    assert!(!run.registered(), "{args:?}: registered the run");
    assert!(run.files().is_empty(), "{args:?}: created {:?}", run.files());
    assert!(run.processes().is_empty(), "{args:?}: started {:?}", run.processes());
}

/// `eddy up --run RUN --out OUT --launch <text> <extra>`.
fn assert_launch_refused(text: &str, named: &str) {
    let run = Run::new();
    let launch = run.launch_file("bad.toml", text);
    let launch = launch.to_str().expect("UTF-8 path");
    assert_refused(&run, &["up", "--run", "RUN", "--out", "OUT", "--launch", launch], named);
}

fn assert_up_refused(flags: &[&str], named: &str) {
    let run = Run::new();
    let mut args = vec!["up", "--run", "RUN", "--out", "OUT"];
    args.extend(flags);
    assert_refused(&run, &args, named);
}

fn assert_node_refused(role: &str, flags: &[&str], named: &str) {
    let run = Run::new();
    let mut args = vec!["node", role, "--run", "RUN"];
    if role == "simulator" {
        args.extend(["--out", "OUT"]);
    }
    args.extend(flags);
    assert_refused(&run, &args, named);
}

// The launch file.

#[test]
fn launch_an_unknown_key_is_named() {
    assert_launch_refused("[processes.mpc]\nrestarts = 3\n", "restarts");
}

#[test]
fn launch_an_unknown_process_is_named() {
    assert_launch_refused("[processes.planner]\nrestart = \"never\"\n", "planner");
}

#[test]
fn launch_a_value_out_of_range_is_named() {
    assert_launch_refused("[processes.observer]\nbackoff_ms = 100000\n", "processes.observer.backoff_ms");
}

#[test]
fn launch_a_bad_restart_policy_is_named() {
    assert_launch_refused("[processes.observer]\nrestart = \"always\"\n", "restart = \"always\"");
}

#[test]
fn launch_restarting_the_simulator_is_refused() {
    assert_launch_refused("[processes.simulator]\nrestart = \"on-failure\"\n", "processes.simulator.restart");
}

#[test]
fn launch_a_cpu_the_machine_lacks_is_named() {
    assert_launch_refused("[processes.mpc]\ncpu = 4096\n", "cpu = 4096");
}

#[test]
fn launch_too_many_restarts_are_named() {
    assert_launch_refused("[processes.mpc]\nmax_restarts = 101\n", "max_restarts = 101");
}

#[test]
fn launch_a_zero_window_is_named() {
    assert_launch_refused("[processes.observer]\nwindow_s = 0\n", "processes.observer.window_s");
}

#[test]
fn launch_a_wrong_type_is_named() {
    assert_launch_refused("[run]\nmode = 3\n", "mode");
}

#[test]
fn launch_an_unknown_mode_is_named() {
    assert_launch_refused("[run]\nmode = \"fast\"\n", "fast");
}

#[test]
fn launch_an_unknown_scheduling_policy_is_named() {
    assert_launch_refused("[processes.mpc]\nsched = \"rr\"\n", "sched = \"rr\"");
}

#[test]
fn launch_a_priority_out_of_range_is_named() {
    assert_launch_refused("[processes.simulator]\nsched = \"fifo\"\npriority = 100\n", "processes.simulator.priority");
}

#[test]
fn launch_fifo_with_spin_is_refused() {
    assert_launch_refused("[processes.mpc]\nsched = \"fifo\"\nwait = \"spin\"\n", "processes.mpc.sched");
}

#[test]
fn launch_a_non_boolean_mlockall_is_named() {
    assert_launch_refused("[processes.observer]\nmlockall = 1\n", "mlockall");
}

#[test]
fn node_a_priority_out_of_range_is_named() {
    assert_node_refused("mpc", &["--sched", "fifo", "--priority", "0"], "--priority");
}

#[test]
fn launch_a_missing_file_is_named() {
    assert_up_refused(&["--launch", "/nonexistent/eddy-launch.toml"], "--launch");
}

// The scenario.

#[test]
fn up_an_unknown_scenario_is_named() {
    assert_up_refused(&["--scenario", "nosuch"], "--scenario nosuch");
}

#[test]
fn up_a_scenario_file_with_an_unknown_key_is_named() {
    let run = Run::new();
    let scenario = run.launch_file("bad-scenario.toml", "name = \"bad\"\ndepht_m = 30\n");
    let scenario = scenario.to_str().expect("UTF-8 path");
    assert_refused(&run, &["up", "--run", "RUN", "--out", "OUT", "--scenario", scenario], "depht_m");
}

/// `eddy <verb> … --scenario <a file of text>` is refused, naming `named`.
fn assert_scenario_refused(verb: &[&str], text: &str, named: &str) {
    let run = Run::new();
    let scenario = run.launch_file("bad-scenario.toml", text);
    let mut args = verb.to_vec();
    args.extend(["--scenario", scenario.to_str().expect("UTF-8 path")]);
    assert_refused(&run, &args, named);
}

const UP: &[&str] = &["up", "--run", "RUN", "--out", "OUT"];
const MISSION: &[&str] = &["mission", "--out", "OUT"];

#[test]
fn up_an_mpc_setting_out_of_range_is_named_with_its_range() {
    assert_scenario_refused(UP, "[mpc]\nn_c = 0\n", "mpc.n_c = 0: must be 1 to 50");
}

#[test]
fn up_an_unknown_key_of_a_settings_sub_table_is_named() {
    assert_scenario_refused(UP, "[mpc.limits]\nthrust_maxx = 20\n", "mpc.limits.thrust_maxx");
}

#[test]
fn mission_an_old_controller_override_is_refused_by_name() {
    assert_scenario_refused(MISSION, "[controller]\nomega0 = 1.5\n", "unknown field `omega0`");
}

#[test]
fn mission_an_unknown_observer_variant_is_named() {
    assert_scenario_refused(MISSION, "[observer]\nexponents = \"table2\"\n", "observer.exponents = \"table2\"");
}

#[test]
fn mission_an_unknown_preset_is_named() {
    assert_scenario_refused(
        MISSION,
        "[mpc]\npreset = \"fast\"\n",
        "mpc.preset = \"fast\": must be one of default, paper",
    );
}

#[test]
fn config_show_an_estimator_setting_out_of_range_is_named() {
    assert_scenario_refused(
        &["config", "show"],
        "[estimator]\nd_noise = 0\n",
        "estimator.d_noise = 0.0: must be finite and > 0",
    );
}

#[test]
fn node_a_scenario_setting_out_of_range_is_named() {
    assert_scenario_refused(&["node", "mpc", "--run", "RUN"], "[observer]\nsubsteps = 0\n", "observer.substeps = 0");
}

// `eddy up` flags.

#[test]
fn up_a_negative_duration_is_named() {
    assert_up_refused(&["--duration=-1"], "--duration");
}

#[test]
fn up_an_unknown_mode_is_named() {
    assert_up_refused(&["--mode", "fast"], "--mode");
}

#[test]
fn up_an_unknown_controller_is_named() {
    assert_up_refused(&["--controller", "pid"], "--controller");
}

#[test]
fn up_a_bad_run_name_is_named() {
    let run = Run::new();
    assert_refused(&run, &["up", "--run", "Bad_Name", "--out", "OUT"], "--run");
}

// Node and latency flags.

#[test]
fn node_mpc_a_bad_inject_delay_is_named() {
    assert_node_refused("mpc", &["--inject-delay-ms", "soon"], "--inject-delay-ms");
}

#[test]
fn node_observer_an_unknown_kind_is_named() {
    assert_node_refused("observer", &["--kind", "kalman"], "--kind");
}

#[test]
fn node_observer_a_resume_file_without_resume_is_refused() {
    assert_node_refused("observer", &["--resume-file", "/tmp/none.txt"], "--resume");
}

#[test]
fn node_observer_a_missing_resume_file_is_named() {
    assert_node_refused("observer", &["--resume", "--resume-file", "/nonexistent/estimate.txt"], "--resume-file");
}

#[test]
fn node_simulator_without_out_is_named() {
    let run = Run::new();
    assert_refused(&run, &["node", "simulator", "--run", "RUN"], "--out");
}

#[test]
fn node_simulator_a_negative_duration_is_named() {
    assert_node_refused("simulator", &["--duration=-5"], "--duration");
}

#[test]
fn node_a_bad_scenario_is_named() {
    assert_node_refused("mpc", &["--scenario", "nosuch"], "--scenario");
}

#[test]
fn latency_an_unknown_flag_is_named() {
    let run = Run::new();
    assert_refused(&run, &["latency", "--run", "RUN", "--out", "OUT", "--bogus"], "--bogus");
}

// The sensor suite, `[sensors]` (issue 17).

#[test]
fn mission_a_negative_sensor_sigma_is_named() {
    assert_scenario_refused(
        MISSION,
        "[sensors]\nprofile = \"remus100\"\n[sensors.ahrs]\nsigma_rate_rad_s = -0.001\n",
        "sensors.ahrs.sigma_rate_rad_s = -0.001: must be 0 to 100, finite",
    );
}

#[test]
fn up_a_sensor_rate_of_zero_or_above_the_control_rate_is_named() {
    for rate in ["0", "25"] {
        assert_scenario_refused(
            UP,
            &format!("[sensors]\nprofile = \"remus100\"\n[sensors.dvl]\nrate_hz = {rate}\n"),
            "sensors.dvl.rate_hz",
        );
    }
}

#[test]
fn mission_an_unknown_sensor_or_sensor_key_is_named() {
    assert_scenario_refused(MISSION, "[sensors.sonar]\nrate_hz = 1\n", "sensors.sonar: unknown sensor or key");
    assert_scenario_refused(
        MISSION,
        "[sensors.depth]\nsigma = 0.1\n",
        "sensors.depth.sigma = 0.1: unknown field `sigma`",
    );
}

#[test]
fn mission_white_noise_with_a_sensor_suite_is_refused_by_name() {
    assert_scenario_refused(
        MISSION,
        "[sensors]\nprofile = \"remus100\"\n[noise]\nsigma_nu = [0.02, 0.02, 0.02, 0, 0, 0]\n",
        "noise.sigma_nu = [0.02, 0.02, 0.02, 0.0, 0.0, 0.0] with sensors.profile = \"remus100\"",
    );
}
