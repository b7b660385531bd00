//! Issue 7, item 3, for the simulator's input (commands) and the observer's (measurements).
//!
//! Commands: 10 000 random and malformed commands published
//! through eddy-ipc into a running stack (`eddy up`, lockstep, paced by the mpc's
//! `--inject-delay-ms`), beside the real MPC: NaN and Inf values, values out of range, a
//! foreign layout_version, an unknown status or flag, random bits in the fields, old and
//! far-future sequence numbers. Nothing crashes, the run goes on and is stopped normally, and
//! every bad command is counted in run.json (rejected: invalid; stale: another cycle's).
//!
//! Measurements: 10 000 of the same kinds, all of a cycle long past (so the MPC, which drops
//! old cycles, is not disturbed), beside the simulator's: the observer counts every one in
//! the `rejected_inputs` of the estimates it goes on publishing.

use std::fs;
use std::time::Duration;

use eddy_ipc::{StackSettings, Transport};
use eddy_shared_types::{Command, Cycle, Estimate, Measurement, LAYOUT_VERSION};
use eddy_tests::{child_pids, paced_launch, wait_gone, Run};
use serde_json::Value;

const SAMPLES: u64 = 10_000;
const PER_CYCLE: u64 = 3;

/// xorshift64*: reproducible random bits without a dependency.
struct Bits(u64);

impl Bits {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: u64) -> usize {
        (self.next() % n) as usize
    }
}

/// Bad command number `i`: each is invalid in at least one way, or of a cycle long past.
fn bad_command(i: u64, bits: &mut Bits) -> Command {
    let mut c = Command { u_c: [100.0, 0.0, 0.0], ..Command::default() };
    c.header.seq = 1; // cycle 1 is long past when the fuzzing starts
    match i % 8 {
        0 => c.u_c[bits.below(3)] = f64::NAN,
        1 => c.q_v[bits.below(6)] = f64::INFINITY,
        2 => c.u_c[bits.below(3)] = if bits.next() % 2 == 0 { 1e9 } else { -1e9 },
        3 => c.header.layout_version = LAYOUT_VERSION.wrapping_add(1 + (bits.next() % 1000) as u32),
        4 => c.status = 1000 + (bits.next() % 1000) as u32,
        5 => c.flags = 1 << (1 + bits.below(31)),
        6 => {
            // Random bits in every value field, and a NaN so that it is surely invalid.
            for v in c.u_c.iter_mut().chain(c.q_v.iter_mut()).chain(c.r_weight.iter_mut()).chain(c.d_hat_used.iter_mut()) {
                *v = f64::from_bits(bits.next());
            }
            c.d_hat_used[bits.below(6)] = f64::NAN;
            c.header.sim_time_s = f64::from_bits(bits.next());
        }
        _ => c.header.seq = if bits.next() % 2 == 0 { 0 } else { u64::MAX - bits.next() % 1000 }, // old, or far ahead
    }
    c
}

#[test]
fn ten_thousand_bad_commands_are_counted_and_crash_nothing() {
    let run = Run::new();
    let launch = run.launch_file("paced.toml", &paced_launch(3));
    let launch = launch.to_str().expect("UTF-8 path");
    let mut up = run.spawn_up(&["--launch", launch, "--scenario", "current30", "--duration", "1000"]);
    let status = run.wait_for_cycle(10, Duration::from_secs(60));
    let children = child_pids(&status);
    let transport = Transport::new(&run.name).expect("joining the run");
    let settings = StackSettings::default();
    let mut commands = transport.outbox::<Command>(&settings).expect("a command publisher");
    let mut cycles = transport.inbox::<Cycle>(&settings).expect("a cycle subscriber");
    let mut bits = Bits(0x9e37_79b9_7f4a_7c15);
    // The simulator buffers 4 samples per publisher and overwrites the oldest beyond that
    // (safe overflow), so that a sample is not lost in the transport before it is screened,
    // PER_CYCLE of them go out after each cycle's record, while the simulator waits for
    // the MPC's next command (3 ms away) and drains them.
    let mut i = 0;
    while i < SAMPLES {
        let mut recorded = 0;
        cycles.drain(|_| recorded += 1).expect("cycle records");
        if recorded == 0 {
            std::thread::sleep(Duration::from_micros(200));
            continue;
        }
        commands.update_connections().expect("connections");
        for _ in 0..PER_CYCLE.min(SAMPLES - i) {
            commands.send(|out| *out = bad_command(i, &mut bits)).expect("sending");
            i += 1;
        }
    }
    std::thread::sleep(Duration::from_millis(300));
    drop((commands, cycles, transport));
    let after = run.status().expect("the run still answers");
    assert_eq!(child_pids(&after), children, "a process died or was restarted: {after}");
    let cycle = after["cycle"].as_u64().expect("cycle");
    let down = run.eddy("down", &[]);
    assert!(down.status.success(), "{}", String::from_utf8_lossy(&down.stderr));
    assert!(up.wait().expect("waiting for eddy up").success());
    wait_gone(&children, Duration::from_secs(5)).expect("children still alive");
    let file: Value = serde_json::from_str(&fs::read_to_string(run.out().join("run.json")).expect("run.json")).expect("JSON");
    let rejected = file["rejected_commands"].as_u64().expect("rejected_commands");
    let stale = file["stale_commands"].as_u64().expect("stale_commands");
    eprintln!("{SAMPLES} bad commands sent over {cycle} cycles: {rejected} rejected, {stale} stale");
    assert!(rejected + stale >= SAMPLES, "{SAMPLES} bad commands, {rejected} rejected + {stale} stale counted");
    // Kinds 0 … 6 of every 8 are invalid, kind 7 valid but of another cycle; the MPC's own
    // late commands may add to the stale count.
    assert_eq!(rejected, SAMPLES / 8 * 7, "rejected");
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
}

/// Bad measurement number `i`, of cycle 0 or 1.
fn bad_measurement(i: u64, bits: &mut Bits) -> Measurement {
    let mut m = Measurement { eta: [1.0, 1.0, 30.0, 0.0, 0.0, 0.0], nu: [1.5, 0.0, 0.0, 0.0, 0.0, 0.0], ..Measurement::default() };
    m.header.seq = i % 2;
    m.header.sim_time_s = 0.05 * m.header.seq as f64;
    match i % 8 {
        0 => m.eta[bits.below(6)] = f64::NAN,
        1 => m.nu[bits.below(6)] = f64::NEG_INFINITY,
        2 => m.eta[3 + bits.below(2)] = 10.0, // roll or pitch beyond π
        3 => m.header.layout_version = LAYOUT_VERSION.wrapping_add(1 + (bits.next() % 1000) as u32),
        4 => m.flags = 1 << (1 + bits.below(31)),
        5 => {
            for v in m.eta.iter_mut().chain(m.nu.iter_mut()).chain(m.actuators.iter_mut()) {
                *v = f64::from_bits(bits.next());
            }
            m.nu[bits.below(6)] = f64::NAN;
        }
        _ => {} // valid, but of a cycle long past
    }
    m
}

#[test]
fn ten_thousand_bad_measurements_are_counted_by_the_observer() {
    let run = Run::new();
    let launch = run.launch_file("paced.toml", &paced_launch(1));
    let launch = launch.to_str().expect("UTF-8 path");
    let mut up = run.spawn_up(&["--launch", launch, "--scenario", "current30", "--duration", "1000"]);
    let status = run.wait_for_cycle(10, Duration::from_secs(60));
    let children = child_pids(&status);
    let transport = Transport::new(&run.name).expect("joining the run");
    let settings = StackSettings::default();
    let mut measurements = transport.outbox::<Measurement>(&settings).expect("a measurement publisher");
    let mut estimates = transport.inbox::<Estimate>(&settings).expect("an estimate subscriber");
    let mut bits = Bits(0x2545_f491_4f6c_dd1d);
    // Lossless pacing: a batch of 4 goes out only once the observer's estimates count every
    // bad sample sent before it (the observer has drained them), so its buffer for this
    // publisher (4 samples, the oldest overwritten beyond that) never overflows. A sample
    // lost in the transport would stall the count: the test then fails on the patience.
    let mut counted = 0;
    let mut i = 0;
    let patience = std::time::Instant::now() + Duration::from_secs(240);
    while counted < SAMPLES {
        assert!(std::time::Instant::now() < patience, "{i} bad measurements sent, {counted} counted");
        estimates.drain(|e| counted = counted.max(e.rejected_inputs)).expect("estimates");
        if counted < i || i == SAMPLES {
            std::thread::sleep(Duration::from_micros(200));
            continue;
        }
        measurements.update_connections().expect("connections");
        for _ in 0..4.min(SAMPLES - i) {
            measurements.send(|out| *out = bad_measurement(i, &mut bits)).expect("sending");
            i += 1;
        }
    }
    drop((measurements, estimates, transport));
    let after = run.status().expect("the run still answers");
    assert_eq!(child_pids(&after), children, "a process died or was restarted: {after}");
    let cycle = after["cycle"].as_u64().expect("cycle");
    let down = run.eddy("down", &[]);
    assert!(down.status.success(), "{}", String::from_utf8_lossy(&down.stderr));
    assert!(up.wait().expect("waiting for eddy up").success());
    wait_gone(&children, Duration::from_secs(5)).expect("children still alive");
    eprintln!("{SAMPLES} bad measurements sent over {cycle} cycles: the observer's estimates count {counted} rejected inputs");
    assert_eq!(counted, SAMPLES, "rejected_inputs of the observer's estimates");
    let file: Value = serde_json::from_str(&fs::read_to_string(run.out().join("run.json")).expect("run.json")).expect("JSON");
    assert_eq!(file["fallback_cycles"], 0, "the MPC was disturbed: {file}");
    assert!(run.files().is_empty(), "left behind {:?}", run.files());
}
