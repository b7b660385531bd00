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
        assert_eq!(children.len(), 5, "run {i}: {status}"); // observer, mpc, latency tool, recorder, simulator
        sigkill_stack(&mut up, &children);
        assert!(!run.files().is_empty(), "run {i}: a SIGKILLed run leaves its files to the next");
    }
    let last = run.up(&["--scenario", "current30", "--duration", "2", "--force"]).output().expect("running eddy up");
    assert!(last.status.success(), "{}", String::from_utf8_lossy(&last.stderr));
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
    assert!(!run.registered());
    eprintln!("{RUNS} SIGKILLed runs: {} files each while running, none after the last", baseline.unwrap_or(0));
}

/// Issue 21, item 1: a run SIGKILLed whole (supervisor and children) is reclaimed by the next
/// `eddy up` of any other name, files and registry entry, while a live run beside it keeps
/// flying with its files untouched; `eddy status --all` and `eddy clean --dry-run` tell the
/// two apart beforehand.
#[test]
fn a_dead_run_of_any_name_is_reclaimed_and_a_live_one_left_alone() {
    let (live, dead, next) = (Run::new(), Run::new(), Run::new());
    let launch = live.launch_file("paced.toml", &paced_launch(20));
    let args = ["--launch", launch.to_str().expect("UTF-8 path"), "--scenario", "current30", "--duration", "200"];
    let mut live_up = live.spawn_up(&args);
    live.wait_for_cycle(5, Duration::from_secs(60));
    let mut dead_up = dead.spawn_up(&args);
    let status = dead.wait_for_cycle(5, Duration::from_secs(60));
    sigkill_stack(&mut dead_up, &child_pids(&status));
    assert!(!dead.files().is_empty() && dead.registered(), "the SIGKILLed run left its files");

    let listing = |verb: &str, args: &[&str]| {
        let out = std::process::Command::new(eddy_tests::eddy()).arg(verb).args(args).output().expect("running eddy");
        assert!(out.status.success(), "eddy {verb}: {}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let line = |text: &str, run: &Run| text.lines().find(|l| l.starts_with(run.name.as_str())).map(str::to_owned);
    let all = listing("status", &["--all"]);
    assert!(line(&all, &live).is_some_and(|l| l.contains("live")), "{all}");
    assert!(line(&all, &dead).is_some_and(|l| l.contains("dead")), "{all}");
    let dry = listing("clean", &["--dry-run"]);
    assert!(line(&dry, &dead).is_some_and(|l| l.contains("would be removed")), "{dry}");
    assert!(!dead.files().is_empty(), "--dry-run removed files");

    let live_files = live.files().len();
    let out = next.up(&["--scenario", "current30", "--duration", "2"]).output().expect("running eddy up");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dead.files().is_empty(), "left of the dead run: {:?}", dead.files());
    assert!(!dead.registered(), "the dead run's registry entry is left");
    let later = live.status().and_then(|s| s["cycle"].as_u64());
    assert!(later.is_some(), "the live run stopped answering");
    live.wait_for_cycle(later.unwrap_or(0) + 5, Duration::from_secs(60));
    assert_eq!(live.files().len(), live_files, "the live run's files changed");
    let down = live.eddy("down", &[]);
    assert!(down.status.success(), "{}", String::from_utf8_lossy(&down.stderr));
    let _ = live_up.wait();
}
