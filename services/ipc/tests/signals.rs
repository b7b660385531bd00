//! Using eddy-ipc changes no signal disposition of the process: SIGTERM and
//! SIGINT still do what the process set up (by default: terminate it), and a
//! signal the process handles itself ends a wait early.
//!
//! One test only: the steps change the process's handlers in order.

mod common;

use std::fs;
use std::thread;
use std::time::{Duration, Instant};

use common::{RunGuard, PATIENCE};
use eddy_ipc::{StackSettings, Transport, Waiter, Wakeable};
use eddy_shared_types::Measurement;
use iceoryx2::prelude::{ipc, CallbackProgression, WaitSetBuilder};

/// The `SigCgt` mask of /proc/self/status: the signals with a handler.
fn caught_signals() -> u64 {
    let status = fs::read_to_string("/proc/self/status").unwrap();
    let mask = status.lines().find_map(|l| l.strip_prefix("SigCgt:")).expect("SigCgt in /proc/self/status");
    u64::from_str_radix(mask.trim(), 16).unwrap()
}

extern "C" fn ignore(_: libc::c_int) {}

#[test]
fn signals_stay_with_the_process() {
    let before = caught_signals();
    let guard = RunGuard::new("signals");
    let settings = StackSettings::default();
    let transport = Transport::new(&guard.run).unwrap();
    let _services = transport.create_services(&settings).unwrap();
    let mut outbox = transport.outbox::<Measurement>(&settings).unwrap();
    let mut inbox = transport.inbox::<Measurement>(&settings).unwrap();
    let waiter = Waiter::new().unwrap();
    outbox.send(|_| ()).unwrap();
    waiter.wait(&[&inbox], Duration::from_millis(10)).unwrap();
    waiter.wait(&[&inbox], Duration::from_millis(10)).unwrap();
    inbox.drain(|_| ()).unwrap();
    assert_eq!(caught_signals(), before, "signal handlers changed");

    // A handler of the process's own: its signal ends a wait early, empty.
    // SAFETY: `ignore` is async-signal-safe (it does nothing).
    unsafe { libc::signal(libc::SIGUSR1, ignore as *const () as libc::sighandler_t) };
    // SAFETY: pthread_self has no preconditions.
    let waiting = unsafe { libc::pthread_self() };
    let signaller = thread::spawn(move || {
        thread::sleep(Duration::from_millis(50));
        // SAFETY: the waiting thread outlives this one (it joins it).
        unsafe { libc::pthread_kill(waiting, libc::SIGUSR1) };
    });
    let start = Instant::now();
    assert!(waiter.wait(&[&inbox], PATIENCE).unwrap().is_empty());
    assert!(start.elapsed() < PATIENCE, "signal ignored");
    signaller.join().unwrap();

    // Control: an iceoryx2 WaitSet with its default signal handling mode
    // does install handlers, on its first wait.
    let waitset = WaitSetBuilder::new().create::<ipc::Service>().unwrap();
    let _attached = waitset.attach_notification(inbox.listener()).unwrap();
    waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::ZERO).unwrap();
    let added = caught_signals() & !before;
    for signal in [libc::SIGINT, libc::SIGTERM] {
        assert_ne!(added & (1 << (signal - 1)), 0, "signal {signal} not caught");
    }
    eprintln!("a default WaitSet added handlers for the signals in {added:#x}");
}
