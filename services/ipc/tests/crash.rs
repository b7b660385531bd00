//! A participant is SIGKILLed mid-run: its node is found dead and cleaned,
//! a replacement takes its place, and teardown leaves nothing behind.

mod common;

use std::os::unix::process::ExitStatusExt;
use std::thread;
use std::time::{Duration, Instant};

use common::{child_ready, child_role, receive, run_files, spawn_child, RunGuard, PATIENCE};
use eddy_ipc::{remove_run_files, DeadNodes, RunName, StackSettings, Transport, Waiter};
use eddy_shared_types::{Command, Measurement};

const TEST: &str = "a_killed_participant_is_cleaned_and_replaced";

/// One publisher slot only: the replacement can publish only once the dead
/// publisher's slot was freed.
const SETTINGS: StackSettings = StackSettings {
    max_publishers: 1,
    max_subscribers: 5,
    subscriber_buffer_size: 4,
    listener_buffer_size: 4,
    history_size: 0,
};

/// The child: a simulator that publishes until it is killed (or, should the
/// parent die first, gives up after a while).
fn simulator(run: &RunName) {
    let transport = Transport::new(run).unwrap();
    let mut measurements = transport.outbox::<Measurement>(&SETTINGS).unwrap();
    let _commands = transport.inbox::<Command>(&SETTINGS).unwrap();
    child_ready();
    let start = Instant::now();
    for seq in 0.. {
        measurements.update_connections().unwrap();
        measurements.send(|m| m.header.seq = seq).unwrap();
        thread::sleep(Duration::from_millis(5));
        assert!(start.elapsed() < 2 * PATIENCE, "never killed");
    }
}

/// Waits until `pid` has exited but is not reaped yet.
fn wait_for_zombie(pid: u32) {
    let start = Instant::now();
    while start.elapsed() < PATIENCE {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
        let state = stat.rsplit_once(") ").unwrap().1.chars().next();
        if state == Some('Z') {
            return;
        }
        thread::sleep(Duration::from_millis(1));
    }
    panic!("process {pid} did not become a zombie");
}

#[test]
fn a_killed_participant_is_cleaned_and_replaced() {
    if let Some((_, run)) = child_role() {
        return simulator(&run);
    }
    let guard = RunGuard::new("crash");
    let supervisor = Transport::new(&guard.run).unwrap();
    let services = supervisor.create_services(&SETTINGS).unwrap();
    let mut inbox = supervisor.inbox::<Measurement>(&SETTINGS).unwrap();
    let waiter = Waiter::new().unwrap();

    let mut child = spawn_child(TEST, "simulator", &guard.run);
    assert!(!receive(&waiter, &mut inbox, 1).is_empty(), "child silent");
    child.kill().unwrap(); // SIGKILL
    wait_for_zombie(child.id());
    eprintln!("files of the run with a dead node:\n{:#?}", run_files(&guard.run));

    // Dead already as an unreaped zombie: its node lock died with it.
    assert_eq!(supervisor.cleanup_dead_nodes(), DeadNodes { cleaned: 1, failed: 0 });
    assert_eq!(child.wait().unwrap().signal(), Some(9));

    let replacement = Transport::new(&guard.run).unwrap();
    let mut measurements = replacement.outbox::<Measurement>(&SETTINGS).unwrap();
    measurements.send(|m| m.header.seq = u64::MAX).unwrap();
    // Samples the dead publisher left unread may come first.
    let got = receive(&waiter, &mut inbox, 1);
    assert!(got.iter().any(|m| m.header.seq == u64::MAX), "{got:?}");

    drop((measurements, replacement, inbox, services, supervisor));
    eprintln!("files left by a run after a clean exit:\n{:#?}", run_files(&guard.run));
    remove_run_files(&guard.run).unwrap();
    assert_eq!(run_files(&guard.run), Vec::<String>::new());
}
