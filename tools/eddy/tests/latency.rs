//! End-to-end tests of `eddy latency`: the three nodes run by hand in realtime with a delay
//! injected into the MPC, and the latency tool recording them; then its files and
//! `eddy latency report`.

mod common;

use std::fs;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant};

use common::TempDir;
use eddy_ipc::{remove_run_files, RunName};
use eddy_latency::{hgrm, Stage};
use serde_json::Value;

const DURATION_S: u32 = 3;
/// Realtime cycles of that duration: 50 ms each.
const CYCLES: u64 = DURATION_S as u64 * 20;

/// The processes of one run, killed and their run's files removed on drop, also on panic.
struct Stack {
    run: RunName,
    children: Vec<Child>,
}

impl Stack {
    fn new(tag: &str) -> Self {
        let run = RunName::new(&format!("{tag}-{}", std::process::id())).unwrap();
        remove_run_files(&run).unwrap();
        Self { run, children: Vec::new() }
    }

    fn eddy(&self, args: &[&str]) -> Command {
        let mut command = Command::new(env!("CARGO_BIN_EXE_eddy"));
        command.args(args).args(["--run", self.run.as_str()]).stdout(Stdio::null());
        command
    }

    /// Starts `eddy node <role>` of this run, realtime, with `extra` arguments.
    fn node(&mut self, role: &str, extra: &[&str]) {
        let mission = ["--scenario", "current30", "--controller", "fteso-mpc", "--mode", "realtime"];
        let duration = DURATION_S.to_string();
        let child =
            self.eddy(&["node", role]).args(mission).args(["--duration", &duration]).args(extra).spawn().unwrap();
        self.children.push(child);
    }
}

impl Drop for Stack {
    fn drop(&mut self) {
        for child in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
        if let Err(e) = remove_run_files(&self.run) {
            eprintln!("teardown of run {}: {e}", self.run);
        }
    }
}

/// Waits for `child` to exit by itself, for at most `patience`.
fn exit_of(child: &mut Child, patience: Duration) -> ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        assert!(start.elapsed() < patience, "still running after {patience:?}");
        sleep(Duration::from_millis(50));
    }
}

/// Runs observer, MPC (delayed by `delay_ms`), the latency tool and the simulator of a fresh
/// run, and returns the latency tool's latency.json.
fn record_with_mpc_delay(tag: &str, delay_ms: u64, out: &Path) -> Value {
    let mut stack = Stack::new(tag);
    let out_arg = out.to_str().unwrap();
    stack.node("observer", &[]);
    stack.node("mpc", &["--inject-delay-ms", &delay_ms.to_string()]);
    let latency = stack.eddy(&["latency", "--out", out_arg]).spawn().unwrap();
    stack.children.push(latency);
    stack.node("simulator", &["--out", out_arg, "--subscribers", "3"]);
    let simulator = stack.children.last_mut().unwrap();
    assert!(exit_of(simulator, Duration::from_secs(60)).success(), "simulator failed");
    let status = exit_of(&mut stack.children[2], Duration::from_secs(20));
    assert!(status.success(), "eddy latency failed: {status}");
    serde_json::from_str(&fs::read_to_string(out.join("latency.json")).unwrap()).unwrap()
}

/// Every stage's .hgrm file reads back with the count and maximum of latency.json.
fn assert_hgrm_files_match(report: &Value, out: &Path) {
    for stage in Stage::ALL {
        let text = fs::read_to_string(out.join(format!("latency-{}.hgrm", stage.name()))).unwrap();
        let parsed = hgrm::parse(&text).unwrap();
        let stats = &report["stages"][stage.name()];
        assert_eq!(parsed.total_count, stats["count"].as_u64().unwrap(), "{stage:?}");
        let max_us = stats["max_us"].as_f64().unwrap();
        assert!((parsed.max - max_us).abs() <= max_us * 1e-3, "{stage:?}: .hgrm max {} vs {max_us}", parsed.max);
    }
}

fn stage_max_us(report: &Value, stage: Stage) -> f64 {
    report["stages"][stage.name()]["max_us"].as_f64().unwrap()
}

fn latency_report(dir: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_eddy")).arg("latency").arg("report").arg(dir).args(extra).output().unwrap()
}

#[test]
fn a_60_ms_mpc_delay_shows_in_mpc_compute_and_as_misses() {
    let tmp = TempDir::new("latency-60");
    let report = record_with_mpc_delay("lat60", 60, &tmp.out());
    assert_eq!(report["mode"], "realtime");
    assert!(report["cycles"].as_u64().unwrap().abs_diff(CYCLES) <= 1, "{report}");
    assert_eq!(report["lost_samples"], 0, "{report}");
    assert!(stage_max_us(&report, Stage::MpcCompute) >= 60_000.0, "{report}");
    assert!(report["misses"].as_u64().unwrap() > 0, "{report}");
    assert_hgrm_files_match(&report, &tmp.out());
    assert!(tmp.out().join("latency.png").exists());

    fs::remove_file(tmp.out().join("latency.png")).unwrap();
    let shown = latency_report(&tmp.out(), &[]);
    assert!(shown.status.success(), "{}", String::from_utf8_lossy(&shown.stderr));
    assert!(String::from_utf8_lossy(&shown.stdout).contains("mpc_compute"));
    assert!(tmp.out().join("latency.png").exists(), "report plots again");
    let failed = latency_report(&tmp.out(), &["--fail-over-budget"]);
    assert_eq!(failed.status.code(), Some(1), "{}", String::from_utf8_lossy(&failed.stderr));
}

#[test]
fn a_5_ms_mpc_delay_shows_in_mpc_compute() {
    let tmp = TempDir::new("latency-5");
    let report = record_with_mpc_delay("lat5", 5, &tmp.out());
    assert!(report["cycles"].as_u64().unwrap().abs_diff(CYCLES) <= 1, "{report}");
    // Misses are not asserted: whether 5 ms plus the solve fit into 50 ms depends on the load.
    assert!(stage_max_us(&report, Stage::MpcCompute) >= 5_000.0, "{report}");
    assert_hgrm_files_match(&report, &tmp.out());
}

#[test]
fn a_missing_report_is_an_error() {
    let tmp = TempDir::new("latency-missing");
    let o = latency_report(&tmp.0, &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("latency.json"));
}
