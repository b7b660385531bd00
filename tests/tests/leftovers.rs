//! Issue 7, item 2: 20 consecutive runs of one name, each ended by SIGKILL of every process
//! (supervisor and children at once), each started over what the previous one left. Once a
//! run has started (it reached a cycle), nothing of its killed predecessors is left: the
//! files under the run's prefix in /dev/shm and below its iceoryx2 root path are exactly as
//! many as the first run had at the same point (the leftovers do not pile up), and after a
//! last run that ends normally nothing is left at all.
//!
//! The runs are lockstep, paced by the mpc's `--inject-delay-ms` so that they are still
//! running when they are killed.
//!
//! Each start is watched with `eddy status` while the new supervisor claims the run's name
//! over the entry its SIGKILLed predecessor left in the registry: this is the test that found
//! the registry race (an `eddy status` that found the dead entry stale removed the new
//! supervisor's control socket, so that run ran on unreachable, "not live"; or `eddy up`
//! failed with "cannot remove the stale control.sock"), fixed by the registry's lock.

use std::time::Duration;

use eddy_tests::{child_pids, paced_launch, sigkill_stack, Run};

const RUNS: usize = 20;

#[test]
fn twenty_sigkilled_runs_leave_nothing_once_the_next_has_started() {
    let run = Run::new();
    let launch = run.launch_file("paced.toml", &paced_launch(20));
    let launch = launch.to_str().expect("UTF-8 path");
    let mut baseline = None;
    for i in 0..RUNS {
        let mut up = run.spawn_up(&["--launch", launch, "--scenario", "current30", "--duration", "200", "--force"]);
        let status = run.wait_for_cycle(5, Duration::from_secs(60));
        let files = run.files();
        let count = *baseline.get_or_insert(files.len());
        assert!(
            files.len() <= count,
            "run {i}: {} files under the prefix, the first run had {count}: {files:#?}",
            files.len()
        );
        let children = child_pids(&status);
        assert_eq!(children.len(), 4, "run {i}: {status}");
        sigkill_stack(&mut up, &children);
        assert!(!run.files().is_empty(), "run {i}: a SIGKILLed run leaves its files to the next");
    }
    let last = run.up(&["--scenario", "current30", "--duration", "2", "--force"]).output().expect("running eddy up");
    assert!(last.status.success(), "{}", String::from_utf8_lossy(&last.stderr));
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
    assert!(!run.registered());
    eprintln!("{RUNS} SIGKILLed runs: {} files each while running, none after the last", baseline.unwrap_or(0));
}
