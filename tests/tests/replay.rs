//! Issue 20, item 3: `eddy replay` on the flight.mcap of a 300 s lockstep vortex stack run.
//! Without new settings the observer and the MPC, each flown again in one process on its
//! recorded inputs, put out the recorded outputs bit for bit; with a changed MPC weight the
//! commands differ and replay.csv, replay.mcap and replay.png are written.

use std::process::Command;

use eddy_tests::{eddy, Run};

#[test]
fn a_lockstep_stack_run_replays_bit_identically_and_a_new_weight_differs() {
    let run = Run::new();
    let up = run.up(&["--scenario", "vortex", "--mode", "lockstep", "--duration", "300", "--quiet"]).output();
    let up = up.expect("running eddy up");
    assert!(up.status.success(), "{}", String::from_utf8_lossy(&up.stderr));
    let flight = run.out().join("flight.mcap");
    for service in ["observer", "mpc"] {
        let out = Command::new(eddy()).arg("replay").arg(&flight).args(["--service", service]).output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{service}: {stdout}{}", String::from_utf8_lossy(&out.stderr));
        assert!(stdout.contains("on 6000 recorded cycles: bit-identical"), "{service}: {stdout}");
    }
    let weights = run.launch_file("r0.toml", "[mpc.weights]\nr0 = [300.0, 300.0, 300.0]\n");
    let dir = run.dir.join("replay");
    let out = Command::new(eddy())
        .arg("replay")
        .arg(&flight)
        .args(["--service", "mpc", "--scenario"])
        .arg(&weights)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("the first difference at cycle"), "{stdout}");
    let csv = std::fs::read_to_string(dir.join("replay.csv")).expect("replay.csv");
    assert_eq!(csv.lines().count(), 6001, "a header and a row per cycle");
    let differ = csv.lines().skip(1).filter(|l| {
        let v: Vec<&str> = l.split(',').collect();
        v[2..5] != v[5..8]
    });
    assert!(differ.count() > 3000, "the commands differ on most cycles");
    for file in ["replay.mcap", "replay.png"] {
        assert!(std::fs::metadata(dir.join(file)).is_ok_and(|m| m.len() > 10_000), "{file}");
    }
    let bad = Command::new(eddy()).arg("replay").arg(run.dir.join("none.mcap")).args(["--service", "mpc"]).output();
    assert_eq!(bad.unwrap().status.code(), Some(2), "a missing file is a usage error");
}
