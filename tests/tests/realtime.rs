//! A realtime run steps every 50 ms on absolute deadlines: 5 s are 100 cycles. Missed
//! deadlines are reported, not asserted: timing depends on the machine.

use std::fs;

use eddy_tests::Run;
use serde_json::Value;

#[test]
fn a_realtime_run_takes_one_cycle_per_period() {
    let run = Run::new();
    let output = run
        .up(&["--mode", "realtime", "--scenario", "current30", "--duration", "5"])
        .output()
        .expect("running eddy up");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let summary: Value =
        serde_json::from_str(&fs::read_to_string(run.out().join("run.json")).expect("run.json")).expect("JSON");
    let steps = summary["steps"].as_u64().expect("steps");
    assert!(steps.abs_diff(100) <= 1, "{steps} cycles in 5 s");
    assert_eq!(summary["mode"], "realtime");
    eprintln!(
        "realtime, 5 s: {steps} cycles, {} missed deadlines, {} failsafe",
        summary["missed_deadlines"], summary["failsafe_cycles"]
    );
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
}
