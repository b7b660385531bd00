//! Issue 6: swapping the observer process while the vehicle flies.
//!
//! - Lockstep: `eddy up --swap-at` flies exactly what `eddy mission --swap-at` flies in one
//!   process (FTESO → LESO → FTESO): timeseries.csv byte for byte.
//! - Realtime: three swaps in a 60 s run: no missed deadline, no d̂ jump at a swap larger than
//!   the largest ordinary one-step change, every old observer gone, every cycle recorded, and
//!   the latency report's swap windows.
//! - `eddy swap-observer` to an observer that cannot start, or whose shadow output is invalid,
//!   is abandoned with a message, the old observer stays in charge and the run goes on; a
//!   good one takes over.
//!
//! The realtime runs take one at a time (a 2-core machine).

use std::collections::BTreeMap;
use std::fs;
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use eddy_stack::TelemetryRow;
use eddy_tests::{alive, eddy, Run};
use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn rows(run: &Run) -> Vec<TelemetryRow> {
    let text = fs::read_to_string(run.out().join("timeseries.csv")).expect("timeseries.csv");
    text.lines().skip(1).map(|l| TelemetryRow::parse(l).expect("a complete row")).collect()
}

fn json(run: &Run, name: &str) -> Value {
    serde_json::from_str(&fs::read_to_string(run.out().join(name)).expect(name)).expect("JSON")
}

/// The rows where the observer generation changes (not from 0: a first cycle flown by the
/// failsafe carries no generation).
fn hand_overs(rows: &[TelemetryRow]) -> Vec<usize> {
    (1..rows.len()).filter(|&i| rows[i - 1].generation > 0 && rows[i].generation != rows[i - 1].generation).collect()
}

/// Per DOF: the largest |Δd̂| between consecutive rows flown normally (not a hand-over, no
/// failsafe or fallback on either side, after the first second's convergence).
fn ordinary_steps(rows: &[TelemetryRow], swaps: &[usize]) -> [f64; 6] {
    let mut max = [0.0_f64; 6];
    let normal = |i: usize| i >= 20 && !swaps.contains(&i) && rows[i].flags == 0 && rows[i - 1].flags == 0;
    for i in (1..rows.len()).filter(|&i| normal(i)) {
        for (j, m) in max.iter_mut().enumerate() {
            *m = m.max((rows[i].d_hat[j] - rows[i - 1].d_hat[j]).abs());
        }
    }
    max
}

#[test]
fn a_lockstep_swap_flies_as_eddy_stack() {
    let run = Run::new();
    let mission = run.dir.join("mission");
    let args = ["--duration", "40", "--swap-at", "10:leso", "--swap-at", "25:fteso"];
    let status = Command::new(eddy())
        .args(["mission", "--quiet", "--out"])
        .arg(&mission)
        .args(args)
        .status()
        .expect("running eddy mission");
    assert!(status.success(), "eddy mission: {status}");
    let status = run.up(&["--mode", "lockstep"]).args(args).status().expect("running eddy up");
    assert!(status.success(), "eddy up: {status}");
    let ours = fs::read_to_string(run.out().join("timeseries.csv")).expect("ours");
    let theirs = fs::read_to_string(mission.join("timeseries.csv")).expect("theirs");
    assert!(ours == theirs, "timeseries.csv differs from eddy mission's");
    let rows = rows(&run);
    let swaps: Vec<(usize, u32)> = hand_overs(&rows).into_iter().map(|i| (i, rows[i].generation)).collect();
    // Cycle 200 (10 s) starts the shadow, 10 cycles later the new observer is in charge.
    assert_eq!(swaps, [(210, 2), (510, 3)]);
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
}

/// Polls the run's status until it ends; returns the pids each observer generation ran as.
fn observer_pids(run: &Run, until: Instant) -> BTreeMap<u64, i64> {
    let mut pids = BTreeMap::new();
    while Instant::now() < until {
        let Some(status) = run.status() else {
            if pids.is_empty() {
                std::thread::sleep(Duration::from_millis(50));
                continue;
            }
            break; // the run is over
        };
        for p in status["processes"].as_array().expect("processes") {
            if let (Some(g), Some(pid)) = (p["generation"].as_u64(), p["pid"].as_i64()) {
                pids.insert(g, pid);
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    pids
}

#[test]
fn three_swaps_in_a_realtime_minute_miss_no_deadline() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let run = Run::new();
    let args = [
        "--mode",
        "realtime",
        "--duration",
        "60",
        "--swap-at",
        "15:leso",
        "--swap-at",
        "30:fteso",
        "--swap-at",
        "45:leso",
    ];
    let child =
        run.up(&args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("eddy up");
    let pids = observer_pids(&run, Instant::now() + Duration::from_secs(90));
    let output: Output = child.wait_with_output().expect("waiting for eddy up");
    let stderr = String::from_utf8_lossy(&output.stderr);
    eprintln!("{stderr}");
    assert!(output.status.success(), "eddy up failed");
    assert_eq!(stderr.matches("took over at cycle").count(), 3, "three hand-overs");
    // Every generation ran as a process of its own, and none is left.
    assert_eq!(pids.keys().copied().collect::<Vec<_>>(), [1, 2, 3, 4], "{pids:?}");
    assert!(pids.values().all(|p| !alive(*p as i32)), "an observer is left: {pids:?}");
    assert!(run.processes().is_empty(), "still running: {:?}", run.processes());
    let file = json(&run, "run.json");
    let rows = rows(&run);
    assert_eq!(rows.len(), 1200, "every cycle in the telemetry");
    let swaps = hand_overs(&rows);
    assert_eq!(swaps.iter().map(|&i| rows[i].generation).collect::<Vec<_>>(), [2, 3, 4]);
    let ordinary = ordinary_steps(&rows, &swaps);
    for &i in &swaps {
        for (j, &step) in ordinary.iter().enumerate() {
            let jump = (rows[i].d_hat[j] - rows[i - 1].d_hat[j]).abs();
            eprintln!("swap at cycle {i}, d̂[{j}]: jump {jump:.4}, ordinary step at most {step:.4}");
            assert!(jump <= step, "d̂[{j}] jumps by {jump} at cycle {i}; ordinary steps at most {step}");
        }
    }
    let latency = json(&run, "latency.json");
    let windows = latency["swaps"].as_array().expect("swap windows");
    let seqs: Vec<u64> = windows.iter().map(|w| w["seq"].as_u64().expect("seq")).collect();
    assert_eq!(seqs, swaps.iter().map(|&i| i as u64).collect::<Vec<_>>(), "{latency}");
    for w in windows {
        eprintln!(
            "swap window of cycle {}: {} cycles, {} missed, worst {}",
            w["seq"], w["cycles"], w["misses"], w["worst"]
        );
    }
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
    let flagged: Vec<(usize, u32)> =
        rows.iter().enumerate().filter(|(_, r)| r.flags != 0).map(|(i, r)| (i, r.flags)).collect();
    // Each swap's window (the new observer's start, its shadow, the old one's exit) first, then
    // the whole run: a failsafe (1) or fallback (2) cycle anywhere is a miss too.
    let in_windows: Vec<_> =
        flagged.iter().filter(|(i, _)| swaps.iter().any(|s| (s - 40..=s + 20).contains(i))).collect();
    assert!(in_windows.is_empty(), "flagged cycles in a swap window: {in_windows:?}");
    assert_eq!(file["missed_deadlines"], 0, "flagged cycles (cycle, flags): {flagged:?}; {file}");
    assert!(flagged.is_empty(), "flagged cycles (cycle, flags): {flagged:?}");
    assert_eq!(latency["misses"], 0, "{latency}");
}

/// `eddy swap-observer KIND --run R [--inject-fault F]`.
fn swap_observer(run: &Run, kind: &str, fault: Option<&str>) -> Output {
    let mut args = vec![kind];
    if let Some(f) = fault {
        args.extend(["--inject-fault", f]);
    }
    let output = run.eddy("swap-observer", &args);
    eprintln!(
        "swap-observer {kind} {fault:?}: {}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

fn observer_in_charge(run: &Run) -> Value {
    let status = run.status().expect("the run answers");
    let processes = status["processes"].as_array().expect("processes");
    assert!(processes.iter().all(|p| p["role"] != "observer-shadow"), "a shadow is left: {status}");
    processes.iter().find(|p| p["role"] == "observer").expect("an observer").clone()
}

#[test]
fn a_failed_swap_leaves_the_old_observer_in_charge() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let run = Run::new();
    let child = run
        .up(&["--mode", "realtime", "--duration", "20"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("eddy up");
    run.wait_for_cycle(20, Duration::from_secs(60));
    let first = observer_in_charge(&run);
    for (fault, why) in [("start", "before taking over"), ("shadow", "its shadow output was invalid")] {
        let output = swap_observer(&run, "leso", Some(fault));
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("abandoned")
                && stderr.contains(why)
                && stderr.contains("fteso (generation 1) stays in charge"),
            "{stderr}"
        );
        let observer = observer_in_charge(&run);
        assert_eq!(
            (&observer["pid"], &observer["generation"]),
            (&first["pid"], &first["generation"]),
            "the old observer is not in charge"
        );
    }
    let output = swap_observer(&run, "leso", None);
    assert!(output.status.success(), "a good swap after the failed ones");
    assert!(String::from_utf8_lossy(&output.stdout).contains("took over at cycle"));
    std::thread::sleep(Duration::from_millis(1500));
    assert!(!alive(first["pid"].as_i64().expect("pid") as i32), "the old observer did not exit");
    let output = child.wait_with_output().expect("waiting for eddy up");
    assert!(output.status.success(), "the run did not go on: {}", String::from_utf8_lossy(&output.stderr));
    let rows = rows(&run);
    let generations: Vec<u32> = hand_overs(&rows).iter().map(|&i| rows[i].generation).collect();
    // Generation 1 flew until the good swap: the failed ones (generations 2 and 3) never did.
    assert_eq!((rows[0].generation, generations), (1, vec![4]));
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
}
