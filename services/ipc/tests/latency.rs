//! One-hop latency from a publisher in a child process to a subscriber in
//! this one, woken by the [`Waiter`] or directly by the inbox's listener.
//! A measurement, not a test: it prints percentiles and asserts nothing
//! about time. Run it with
//!
//! ```text
//! cargo test -p eddy-ipc --release --test latency -- --ignored --nocapture
//! ```

mod common;

use std::thread;
use std::time::{Duration, Instant};

use common::{child_ready, child_role, spawn_child, RunGuard, PATIENCE};
use eddy_ipc::{Inbox, RunName, StackSettings, Transport, Waiter, Wakeable};
use eddy_shared_types::{monotonic_ns, Measurement};

const SAMPLES: u64 = 2_000;
const PERIOD: Duration = Duration::from_millis(1);

/// The child: stamps and sends `2 * SAMPLES` measurements, one per period.
fn publisher(run: &RunName) {
    let transport = Transport::new(run).unwrap();
    let mut outbox = transport.outbox::<Measurement>(&StackSettings::default()).unwrap();
    child_ready();
    for seq in 0..2 * SAMPLES {
        thread::sleep(PERIOD);
        outbox
            .send(|m| {
                m.header.seq = seq;
                m.header.stamps.measurement_published_ns = monotonic_ns();
            })
            .unwrap();
    }
    thread::sleep(PATIENCE / 10); // let the last samples be read
}

/// Collects `SAMPLES` send-to-drain latencies in µs, sleeping in `wait`.
fn collect(inbox: &mut Inbox<Measurement>, wait: impl Fn(&Inbox<Measurement>)) -> Vec<f64> {
    let mut latencies = Vec::new();
    let start = Instant::now();
    while (latencies.len() as u64) < SAMPLES && start.elapsed() < 2 * PATIENCE {
        wait(inbox);
        inbox
            .drain(|m| {
                let ns = monotonic_ns() - m.header.stamps.measurement_published_ns;
                latencies.push(ns as f64 / 1e3);
            })
            .unwrap();
    }
    latencies.sort_by(f64::total_cmp);
    latencies
}

fn report(mode: &str, latencies: &[f64]) {
    let at = |q: f64| latencies[((latencies.len() - 1) as f64 * q) as usize];
    eprintln!(
        "{mode}: n {} min {:.1} p50 {:.1} p90 {:.1} p99 {:.1} max {:.1} µs",
        latencies.len(),
        at(0.0),
        at(0.5),
        at(0.9),
        at(0.99),
        at(1.0)
    );
}

#[test]
#[ignore = "a measurement: run with --ignored --nocapture, preferably --release"]
fn one_hop_latency() {
    if let Some((_, run)) = child_role() {
        return publisher(&run);
    }
    let guard = RunGuard::new("latency");
    let transport = Transport::new(&guard.run).unwrap();
    let mut inbox = transport.inbox::<Measurement>(&StackSettings::default()).unwrap();
    let waiter = Waiter::new().unwrap();
    let mut child = spawn_child("one_hop_latency", "publisher", &guard.run);

    let via_waiter = collect(&mut inbox, |inbox| {
        waiter.wait(&[inbox], PATIENCE).unwrap();
    });
    let via_listener = collect(&mut inbox, |inbox| {
        inbox.listener().timed_wait(|_| (), PATIENCE).unwrap();
    });
    report("Waiter (WaitSet)", &via_waiter);
    report("Listener::timed_wait", &via_listener);
    assert!(child.wait().unwrap().success());
}
