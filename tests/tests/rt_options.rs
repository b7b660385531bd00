//! Issue 21, item 3: the launch file's real-time options. A process applies its own at start;
//! what the kernel does not permit is a warning naming the limit, or with `require_rt = true`
//! an error before anything starts; `run.json` records per process what was asked for and
//! what it ran with (read from `/proc`).
//!
//! The not-permitted cases run `eddy up` under `setpriv` without CAP_SYS_NICE and
//! CAP_IPC_LOCK and under `prlimit` with RLIMIT_RTPRIO 0 and a finite RLIMIT_MEMLOCK, so they
//! hold for root too; the permitted case runs only where SCHED_FIFO is permitted.

use std::fs;
use std::process::{Command, Output, Stdio};

use eddy_tests::{eddy, Run};
use serde_json::Value;

const LAUNCH: &str = "[processes.mpc]\nsched = \"fifo\"\npriority = 60\nmlockall = true\n\
                      [processes.simulator]\nsched = \"fifo\"\npriority = 70\n";

/// `eddy up` of `run` with `launch` for 1 s, without the capabilities and limits that permit
/// SCHED_FIFO and mlockall.
fn up_unprivileged(run: &Run, launch: &str) -> Output {
    let file = run.launch_file("rt.toml", launch);
    Command::new("prlimit")
        .args(["--rtprio=0:0", "--memlock=8388608:8388608", "--", "setpriv"])
        .args(["--inh-caps=-sys_nice,-ipc_lock", "--bounding-set=-sys_nice,-ipc_lock", "--"])
        .arg(eddy())
        .args(["up", "--run", run.name.as_str(), "--out"])
        .arg(run.out())
        .arg("--launch")
        .arg(file)
        .args(["--duration", "1"])
        .stdin(Stdio::null())
        .output()
        .expect("running eddy up under prlimit and setpriv")
}

fn run_json(run: &Run) -> Value {
    serde_json::from_str(&fs::read_to_string(run.out().join("run.json")).expect("run.json")).expect("JSON")
}

#[test]
fn options_not_permitted_are_warned_about_naming_the_limit_and_the_run_flies() {
    let run = Run::new();
    let output = up_unprivileged(&run, LAUNCH);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    for (who, what) in [
        ("mpc", "sched = \"fifo\", priority = 60: RLIMIT_RTPRIO is 0"),
        ("mpc", "mlockall = true: RLIMIT_MEMLOCK is 8388608 bytes"),
        ("simulator", "sched = \"fifo\", priority = 70: RLIMIT_RTPRIO is 0"),
    ] {
        let warned = stderr.lines().any(|l| l.starts_with(&format!("{who}: warning:")) && l.contains(what));
        assert!(warned, "no warning of the {who} naming {what:?}: {stderr}");
    }
    assert!(!stderr.contains("observer: warning"), "the observer asked for nothing: {stderr}");
    let latency: Value =
        serde_json::from_str(&fs::read_to_string(run.out().join("latency.json")).expect("latency.json")).expect("JSON");
    let hash = latency["config_hash"].as_str().unwrap_or_default();
    assert!(hash.len() == 16 && hash.chars().all(|c| c.is_ascii_hexdigit()), "config_hash: {}", latency["config_hash"]);
    let rt = &run_json(&run)["realtime"];
    assert_eq!(rt["mpc"]["requested"]["sched"], "fifo", "{rt}");
    assert_eq!(rt["mpc"]["requested"]["mlockall"], true, "{rt}");
    for role in ["simulator", "observer", "mpc", "latency"] {
        assert_eq!(rt[role]["applied"]["sched"], "other", "{role}: {rt}");
        assert_eq!(rt[role]["applied"]["locked_kb"], 0, "{role}: {rt}");
    }
}

#[test]
fn require_rt_refuses_to_start_when_not_permitted() {
    let run = Run::new();
    let launch = format!("{LAUNCH}require_rt = true\n");
    let output = up_unprivileged(&run, &launch);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("processes.simulator: real-time options not permitted (require_rt = true)"), "{stderr}");
    assert!(stderr.contains("RLIMIT_RTPRIO is 0"), "{stderr}");
    assert!(!run.out().exists(), "created the output directory");
    assert!(!run.registered(), "registered the run");
    assert!(run.processes().is_empty(), "started {:?}", run.processes());
}

#[test]
fn a_node_with_require_rt_exits_with_the_limit_named() {
    let output = Command::new("prlimit")
        .args(["--rtprio=0:0", "--", "setpriv", "--inh-caps=-sys_nice", "--bounding-set=-sys_nice", "--"])
        .arg(eddy())
        .args(["node", "mpc", "--run", "rt-node-refused", "--sched", "fifo", "--priority", "10", "--require-rt"])
        .output()
        .expect("running eddy node");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("RLIMIT_RTPRIO is 0") && stderr.contains("CAP_SYS_NICE"), "{stderr}");
}

/// Where SCHED_FIFO and mlockall are permitted (root, or the limits of docs/realtime.md), the
/// options are applied and read back as asked.
#[test]
fn permitted_options_are_applied_and_recorded() {
    let probe = Command::new("chrt").args(["-f", "1", "true"]).status();
    if !probe.is_ok_and(|s| s.success()) {
        eprintln!("SCHED_FIFO is not permitted here: only the refusals are tested");
        return;
    }
    let run = Run::new();
    let file = run.launch_file("rt.toml", &LAUNCH.replacen("mlockall = true\n", "mlockall = true\ncpu = 0\n", 1));
    let output = run
        .up(&["--launch", file.to_str().expect("UTF-8 path"), "--duration", "1"])
        .stdin(Stdio::null())
        .output()
        .expect("running eddy up");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let rt = &run_json(&run)["realtime"];
    let mpc = &rt["mpc"]["applied"];
    assert_eq!((mpc["sched"].as_str(), mpc["priority"].as_i64()), (Some("fifo"), Some(60)), "{rt}");
    assert!(mpc["locked_kb"].as_u64().is_some_and(|kb| kb > 0), "{rt}");
    assert_eq!(mpc["cpus"], serde_json::json!([0]), "{rt}");
    assert_eq!(rt["simulator"]["applied"]["priority"], 70, "{rt}");
    assert_eq!(rt["observer"]["applied"]["sched"], "other", "{rt}");
}
