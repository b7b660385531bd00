//! The Waiter wakes on a send, says which inbox it was, times out without
//! one, and does not wake again for samples already seen: blocking,
//! spinning and deadline-aware alike.

mod common;

use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use common::{RunGuard, PATIENCE};
use eddy_ipc::{StackSettings, Transport, WaitMode, Waiter};
use eddy_shared_types::{Command, Measurement};

#[test]
fn wakes_on_a_send_from_another_thread_and_names_the_inbox() {
    wakes_on_a_send(WaitMode::Block);
    wakes_on_a_send(WaitMode::Spin);
    wakes_on_a_send(WaitMode::Deadline);
}

fn wakes_on_a_send(mode: WaitMode) {
    let guard = RunGuard::new(&format!("wake-{}", mode.name()));
    let settings = StackSettings::default();
    let transport = Transport::new(&guard.run).unwrap();
    let mut measurements = transport.inbox::<Measurement>(&settings).unwrap();
    let mut commands = transport.inbox::<Command>(&settings).unwrap();
    let waiter = Waiter::with_mode(mode).unwrap();

    let run = guard.run.clone();
    let (done_tx, done_rx) = mpsc::channel::<()>();
    let sender = thread::spawn(move || {
        let transport = Transport::new(&run).unwrap();
        let mut outbox = transport.outbox::<Command>(&StackSettings::default()).unwrap();
        thread::sleep(Duration::from_millis(50)); // let the main thread block first
        outbox.send(|c| c.header.seq = 42).unwrap();
        // Stay connected until the sample was read: a publisher that is gone
        // before the subscriber connected to it takes its samples along.
        let _ = done_rx.recv();
    });

    let fired = waiter.wait(&[&measurements, &commands], PATIENCE).unwrap();
    assert!(fired.contains(1) && !fired.contains(0), "{fired:?} ({mode:?})");
    let mut seqs = Vec::new();
    commands.drain(|c| seqs.push(c.header.seq)).unwrap();
    assert_eq!(seqs, [42]);
    assert_eq!(measurements.drain(|_| ()).unwrap(), 0);
    drop(done_tx);
    sender.join().unwrap();
}

#[test]
fn times_out_without_a_send_and_does_not_wake_again_after_one() {
    times_out_and_wakes_once(WaitMode::Block);
    times_out_and_wakes_once(WaitMode::Spin);
    times_out_and_wakes_once(WaitMode::Deadline);
}

fn times_out_and_wakes_once(mode: WaitMode) {
    const TIMEOUT: Duration = Duration::from_millis(50);
    const WINDOW: Duration = Duration::from_millis(300);
    let guard = RunGuard::new(&format!("idle-{}", mode.name()));
    let settings = StackSettings::default();
    let transport = Transport::new(&guard.run).unwrap();
    let mut inbox = transport.inbox::<Measurement>(&settings).unwrap();
    let mut outbox = transport.outbox::<Measurement>(&settings).unwrap();
    let waiter = Waiter::with_mode(mode).unwrap();

    let start = Instant::now();
    assert!(waiter.wait(&[&inbox], TIMEOUT).unwrap().is_empty());
    assert!(start.elapsed() >= TIMEOUT);

    // Three sends, then silence: the waiter must wake for them and then
    // wait out every timeout instead of returning again and again.
    for seq in 0..3 {
        outbox.send(|m| m.header.seq = seq).unwrap();
    }
    let (mut wake_ups, mut timeouts, mut received) = (0, 0, 0);
    let start = Instant::now();
    while start.elapsed() < WINDOW {
        if waiter.wait(&[&inbox], TIMEOUT).unwrap().is_empty() {
            timeouts += 1;
        } else {
            wake_ups += 1;
        }
        received += inbox.drain(|_| ()).unwrap();
    }
    assert_eq!((wake_ups, received), (1, 3), "{mode:?}");
    let most = WINDOW.as_millis() / TIMEOUT.as_millis() + 1;
    assert!(timeouts <= most, "{timeouts} timeouts in {WINDOW:?} ({mode:?}): returning early");
}
