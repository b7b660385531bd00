//! In lockstep, `eddy up` flies exactly what `eddy mission` flies in one process:
//! timeseries.csv byte for byte, metrics.json equal in every field but the solve times; with
//! blocking waits and with spinning ones (`wait = "spin"`, LESO-MPC's case), through an
//! MPC cycle that had to start again from holding the actuators (a cold start), and with the
//! REMUS 100 sensor suite (seeded) through two observer swaps.

use std::fs;
use std::path::Path;
use std::process::{Child, Command};

use eddy_stack::Scenario;
use eddy_tests::{eddy, Run};
use serde_json::Value;

const MISSION: [&str; 4] = ["--scenario", "current30", "--duration", "200"];
/// The mission of the cold-start test below (LESO-MPC): the vortex on a 12 s horizon, the
/// ground velocity, clarabel and turns asked as a heading step, settings under which the plan
/// fails once in the first 200 s and is started again (the defaults have no cold start there).
const COLD_START_MPC: &str = "[mpc]\nn_p = 60\nmove_blocks = [3, 6, 12, 18, 21]\nqp_solver = \"clarabel\"\n\
                              [controller]\nvelocity = \"measured\"\nheading_ramp_deg_s = inf\n";

/// The launch file of a stack whose services spin.
const SPINNING: &str =
    "[processes.simulator]\nwait = \"spin\"\n[processes.observer]\nwait = \"spin\"\n[processes.mpc]\nwait = \"spin\"\n";

/// Flies `mission` in both ways; returns the stack's metrics.json (without solve times).
fn assert_identical(controller: &str, spin: bool, mission_args: &[&str]) -> Value {
    assert_identical_in(&Run::new(), controller, spin, mission_args)
}

/// As [`assert_identical`], in `run`.
fn assert_identical_in(run: &Run, controller: &str, spin: bool, mission_args: &[&str]) -> Value {
    let launch = run.dir.join("launch.toml");
    fs::write(&launch, if spin { SPINNING } else { "" }).expect("writing the launch file");
    let mission = run.dir.join("mission");
    // Both at once: lockstep results do not depend on the load, and the stack's pipeline keeps
    // about one core busy, which leaves the other to the mission.
    let mut in_process = Reaped(
        Command::new(eddy())
            .args(["mission", "--quiet", "--controller", controller, "--out"])
            .arg(&mission)
            .args(mission_args)
            .spawn()
            .expect("running eddy mission"),
    );
    let status = run
        .up(&["--mode", "lockstep", "--controller", controller])
        .arg("--launch")
        .arg(&launch)
        .args(mission_args)
        .status()
        .expect("running eddy up");
    assert!(status.success(), "eddy up: {status}");
    let status = in_process.0.wait().expect("waiting for eddy mission");
    assert!(status.success(), "eddy mission: {status}");
    let (ours, theirs) = (read(&run.out().join("timeseries.csv")), read(&mission.join("timeseries.csv")));
    assert!(ours.lines().count() > 1000, "{controller}: only {} lines", ours.lines().count());
    assert!(ours == theirs, "{controller}: timeseries.csv differs from eddy mission's");
    let stack = metrics(&run.out());
    assert_eq!(stack, metrics(&mission), "{controller}: metrics.json differs");
    assert!(run.files().is_empty(), "{controller}: left behind {:?}", run.files());
    stack
}

/// A child that is killed and reaped when dropped, also when the test fails first.
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// metrics.json without its wall-clock `solve_ms`.
fn metrics(dir: &Path) -> Value {
    let mut metrics: Value = serde_json::from_str(&read(&dir.join("metrics.json"))).expect("metrics.json");
    metrics.as_object_mut().expect("an object").remove("solve_ms").expect("solve_ms");
    metrics
}

#[test]
fn fteso_mpc_flies_as_eddy_stack() {
    assert_identical("fteso-mpc", false, &MISSION);
}

#[test]
fn leso_mpc_flies_as_eddy_stack_with_spinning_waits() {
    assert_identical("leso-mpc", true, &MISSION);
}

#[test]
fn mpc_flies_as_eddy_stack() {
    assert_identical("mpc", false, &MISSION);
}

#[test]
fn a_cold_started_cycle_is_flown_and_counted_as_in_eddy_stack() {
    let run = Run::new();
    let vortex = Scenario::builtin("vortex").and_then(|s| s.overlaid(COLD_START_MPC)).expect("the scenario");
    let file = run.dir.join("vortex-12s.toml");
    fs::write(&file, toml::to_string(&vortex).expect("as TOML")).expect("writing the scenario");
    let file = file.to_str().expect("a UTF-8 path");
    let metrics = assert_identical_in(&run, "leso-mpc", false, &["--scenario", file, "--duration", "200"]);
    assert_eq!(metrics["mpc_cold_starts"], 1, "{metrics}");
    assert_eq!(metrics["mpc_failures"], 0, "{metrics}");
}

#[test]
fn the_remus100_sensors_fly_as_eddy_stack_through_observer_swaps() {
    let run = Run::new();
    let sensors = "[sensors]\nprofile = \"remus100\"\nseed = 11\n";
    let scenario = Scenario::builtin("current30").and_then(|s| s.overlaid(sensors)).expect("the scenario");
    let file = run.dir.join("current30-remus100.toml");
    fs::write(&file, toml::to_string(&scenario).expect("as TOML")).expect("writing the scenario");
    let file = file.to_str().expect("a UTF-8 path");
    let args = ["--scenario", file, "--duration", "90", "--swap-at", "30:leso", "--swap-at", "60:fteso"];
    let metrics = assert_identical_in(&run, "fteso-mpc", false, &args);
    let navigation = &metrics["navigation"];
    assert!(navigation["dvl_dropouts"].as_u64().is_some_and(|n| n > 0), "{metrics}");
    assert!(navigation["position_error_rms_m"].as_f64().is_some_and(|e| e > 0.0), "{metrics}");
}
