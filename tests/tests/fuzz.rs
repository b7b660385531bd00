//! Issue 7, item 3: 10 000 random and malformed samples into each service's inputs, published
//! through eddy-ipc into a running stack (`eddy up`, lockstep, paced by the mpc's
//! `--inject-delay-ms`) beside the real traffic:
//!
//! - the simulator's commands: counted in run.json (`rejected_commands`: invalid,
//!   `stale_commands`: another cycle's);
//! - the observer's and the MPC's measurements: the observer counts every one in the
//!   `rejected_inputs` of the estimates it goes on publishing, the MPC prints its counts at
//!   its exit (`mpc: refused inputs: ...`);
//! - the MPC's estimates: counted by the MPC likewise.
//!
//! Each bad sample is invalid in one way (NaN, Inf, out of range, a foreign layout_version, an
//! unknown status, kind or flag, random bits in the fields, a NaN among them) and of the
//! *next* cycle, the one the services are about to process, or valid but of a cycle long past
//! (an estimate also: of an older observer generation). The counts must be exactly those
//! sent, per kind. Nothing crashes or restarts, and nothing the stack flies changes: no
//! failsafe or fallback cycle, and its timeseries.csv is, row for row, that of `eddy mission`
//! with the same arguments (lockstep flies exactly what the in-process mission flies).

use std::fs;
use std::io::Read;
use std::process::{Child, Command as Process, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use eddy_ipc::{Outbox, Payload, StackSettings, Transport};
use eddy_shared_types::{Command, Cycle, Estimate, Measurement, ObserverKind, LAYOUT_VERSION};
use eddy_tests::{child_pids, eddy, paced_launch, wait_gone, Run};
use serde_json::Value;

const SAMPLES: u64 = 10_000;
/// Kinds 0 … 6 of every 8 samples are invalid, kind 7 valid but old.
const INVALID: u64 = SAMPLES / 8 * 7;
const OLD: u64 = SAMPLES - INVALID;
/// Bad samples each of the test's publishers sends in one batch. A subscriber buffers 4 samples
/// per publisher (the oldest overwritten beyond that), and every service drains all its inputs
/// at least once between two cycle records (it needs the cycle's input to answer it). A batch
/// is sent only after a cycle record at least [`SPACING`] past the one of the batch before:
/// sending one after *every* record let three batches (6 samples) into one service's buffer
/// when the test was preempted between seeing a record and sending its batch (the late batch,
/// then at once the batches of the next two records), and the oldest sample was lost; that
/// is the 9 999 of 10 000 the MPC once counted. With the spacing, at most two batches (4
/// samples) arrive between two drains.
const PER_CYCLE: u64 = 2;
/// Cycle records between two batches, at least.
const SPACING: u64 = 2;
/// The rows a fuzzed run flies at least: one batch per `SPACING` cycles.
const ROWS: usize = (SAMPLES / PER_CYCLE) as usize / PUBLISHERS * SPACING as usize;
/// The test's publishers on the service: beside the stack's own one, as many as the services
/// allow (`StackSettings::max_publishers`, 3), so that the fuzzing takes fewer cycles.
const PUBLISHERS: usize = 2;
const MISSION: [&str; 4] = ["--scenario", "current30", "--duration", "400"];
/// How long the whole fuzzing may take before the test gives up (a lost sample stalls a count).
const PATIENCE: Duration = Duration::from_secs(240);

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

    fn sign(&mut self) -> f64 {
        if self.next().is_multiple_of(2) {
            1.0
        } else {
            -1.0
        }
    }

    /// Random bits as an f64: anything, NaN and Inf included.
    fn any(&mut self) -> f64 {
        f64::from_bits(self.next())
    }
}

/// The stack under test, its stderr collected (and passed on) by a thread.
struct Stack {
    run: Run,
    up: Child,
    stderr: JoinHandle<String>,
    children: Vec<i32>,
}

impl Stack {
    fn start() -> Self {
        let run = Run::new();
        let launch = run.launch_file("paced.toml", &paced_launch(1));
        let mut up = run
            .up(&["--launch", launch.to_str().expect("UTF-8 path")])
            .args(MISSION)
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starting eddy up");
        let mut pipe = up.stderr.take().expect("stderr");
        let stderr = std::thread::spawn(move || {
            let mut text = String::new();
            let _ = pipe.read_to_string(&mut text);
            eprint!("{text}");
            text
        });
        let children = child_pids(&run.wait_for_cycle(10, Duration::from_secs(60)));
        Self { run, up, stderr, children }
    }

    /// Publishes `total` samples made by `make(i, next cycle, bits)`, `PER_CYCLE` from each
    /// publisher after a cycle record (`SPACING` records apart); `watch` is called between
    /// batches, and after the last as long as it returns true.
    fn fuzz<T: Payload>(&self, total: u64, make: impl Fn(u64, u64, &mut Bits) -> T, mut watch: impl FnMut() -> bool) {
        let transport = Transport::new(&self.run.name).expect("joining the run");
        let settings = StackSettings::default();
        let mut outs: Vec<Outbox<T>> =
            (0..PUBLISHERS).map(|_| transport.outbox(&settings).expect("a publisher")).collect();
        let mut cycles = transport.inbox::<Cycle>(&settings).expect("a cycle subscriber");
        let mut bits = Bits(0x9e37_79b9_7f4a_7c15);
        let until = Instant::now() + PATIENCE;
        let mut latest = None;
        let mut batch: Option<u64> = None;
        let mut i = 0;
        while i < total {
            assert!(Instant::now() < until, "{i} of {total} bad samples sent within {PATIENCE:?}");
            cycles.drain(|c| latest = latest.max(Some(c.header.seq))).expect("cycle records");
            watch();
            let Some(latest) = latest.filter(|l| batch.is_none_or(|b| *l >= b + SPACING)) else {
                std::thread::sleep(Duration::from_micros(200));
                continue;
            };
            batch = Some(latest);
            for out in outs.iter_mut() {
                out.update_connections().expect("connections");
                for _ in 0..PER_CYCLE.min(total - i) {
                    out.send(|s| *s = make(i, latest + 1, &mut bits)).expect("sending");
                    i += 1;
                }
            }
        }
        while watch() {
            assert!(Instant::now() < until, "the counts did not reach what was sent within {PATIENCE:?}");
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Stops the run with `eddy down` after checking that no process died or was restarted and
    /// that it flew at least `rows` cycles as `eddy mission` does; returns run.json (with
    /// latency.json as its `latency`), timeseries.csv and everything eddy up and its children wrote to stderr.
    fn stop(mut self, rows_at_least: usize) -> (Value, String, String) {
        std::thread::sleep(Duration::from_millis(200));
        let after = self.run.status().expect("the run still answers");
        assert_eq!(child_pids(&after), self.children, "a process died or was restarted: {after}");
        let down = self.run.eddy("down", &[]);
        assert!(down.status.success(), "{}", String::from_utf8_lossy(&down.stderr));
        assert!(self.up.wait().expect("waiting for eddy up").success());
        wait_gone(&self.children, Duration::from_secs(5)).expect("children still alive");
        let stderr = self.stderr.join().expect("the stderr thread");
        let out = self.run.out();
        let mut file: Value =
            serde_json::from_str(&fs::read_to_string(out.join("run.json")).expect("run.json")).expect("JSON");
        let latency = fs::read_to_string(out.join("latency.json")).expect("latency.json");
        file["latency"] = serde_json::from_str(&latency).expect("JSON");
        let rows = fs::read_to_string(out.join("timeseries.csv")).expect("timeseries.csv");
        assert_eq!(
            (file["failsafe_cycles"].as_u64(), file["fallback_cycles"].as_u64()),
            (Some(0), Some(0)),
            "the stack was disturbed: {file}"
        );
        assert_undisturbed(&self.run, &rows, rows_at_least);
        assert!(self.run.files().is_empty(), "left behind {:?}", self.run.files());
        (file, rows, stderr)
    }
}

/// The stack flew what `eddy mission` flies: its rows are the mission's first rows (the
/// mission is flown as long as the stack was, one period per row after the header).
fn assert_undisturbed(run: &Run, rows: &str, at_least: usize) {
    let mission = run.dir.join("mission");
    let n = rows.lines().count();
    let flown = format!("{}", (n - 1) as f64 * 0.05);
    let status = Process::new(eddy())
        .args(["mission", "--quiet", "--out"])
        .arg(&mission)
        .args(&MISSION[..2])
        .args(["--duration", &flown])
        .status()
        .expect("running eddy mission");
    assert!(status.success(), "eddy mission: {status}");
    let theirs = fs::read_to_string(mission.join("timeseries.csv")).expect("the mission's timeseries.csv");
    assert!(n > at_least, "only {n} rows");
    let differs = rows.lines().zip(theirs.lines()).position(|(a, b)| a != b);
    assert!(
        differs.is_none() && theirs.lines().count() >= n,
        "the fuzzed stack's row {differs:?} differs from eddy mission's (of {n} rows)"
    );
}

/// The MPC's counts as it printed them at its exit, `[invalid, old, ahead]` for measurements
/// and estimates, and its resyncs; zero without the line (it prints it only when it refused
/// anything). The line is one write, but may follow a piece of another process's exit message.
fn mpc_refused(stderr: &str) -> ([u64; 3], [u64; 3], u64) {
    const PREFIX: &str = "mpc: refused inputs: measurements ";
    let Some(line) = stderr.lines().find_map(|l| l.find(PREFIX).map(|at| &l[at + PREFIX.len()..])) else {
        return ([0; 3], [0; 3], 0);
    };
    let n: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .map(|w| w.parse().expect("a count"))
        .collect();
    assert_eq!(n.len(), 7, "mpc: refused inputs: measurements {line}");
    ([n[0], n[1], n[2]], [n[3], n[4], n[5]], n[6])
}

/// Bad command number `i`: each is invalid in at least one way, or of another cycle.
fn bad_command(i: u64, next: u64, bits: &mut Bits) -> Command {
    let mut c = Command { u_c: [100.0, 0.0, 0.0], ..Command::default() };
    c.header.seq = next;
    c.header.sim_time_s = 0.05 * next as f64;
    match i % 8 {
        0 => c.u_c[bits.below(3)] = f64::NAN,
        1 => c.q_v[bits.below(6)] = f64::INFINITY,
        2 => c.u_c[bits.below(3)] = bits.sign() * 1e9,
        3 => c.header.layout_version = LAYOUT_VERSION.wrapping_add(1 + (bits.next() % 1000) as u32),
        4 => c.status = 1000 + (bits.next() % 1000) as u32,
        5 => c.flags = 1 << (8 + bits.below(24)),
        6 => {
            // Random bits in every value field, and a NaN so that it is surely invalid.
            for v in
                c.u_c.iter_mut().chain(c.q_v.iter_mut()).chain(c.r_weight.iter_mut()).chain(c.d_hat_used.iter_mut())
            {
                *v = bits.any();
            }
            c.d_hat_used[bits.below(6)] = f64::NAN;
            c.header.sim_time_s = bits.any();
        }
        // Valid, but of a cycle long past, or far ahead.
        _ => c.header.seq = if bits.next().is_multiple_of(2) { 1 } else { u64::MAX - bits.next() % 1000 },
    }
    c
}

#[test]
fn ten_thousand_bad_commands_are_counted_and_change_nothing() {
    let stack = Stack::start();
    stack.fuzz(SAMPLES, bad_command, || false);
    let (file, _, _) = stack.stop(ROWS);
    let rejected = file["rejected_commands"].as_u64().expect("rejected_commands");
    let stale = file["stale_commands"].as_u64().expect("stale_commands");
    eprintln!("{SAMPLES} bad commands: {rejected} rejected, {stale} stale");
    assert_eq!((rejected, stale), (INVALID, OLD), "rejected and stale commands");
}

/// Bad measurement number `i`.
fn bad_measurement(i: u64, next: u64, bits: &mut Bits) -> Measurement {
    let mut m = Measurement {
        eta: [1.0, 1.0, 30.0, 0.0, 0.0, 0.0],
        nu: [1.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..Measurement::default()
    };
    m.header.seq = next;
    m.header.sim_time_s = 0.05 * next as f64;
    match i % 8 {
        0 => m.eta[bits.below(6)] = f64::NAN,
        1 => m.nu[bits.below(6)] = bits.sign() * f64::INFINITY,
        2 => m.eta[3 + bits.below(3)] = bits.sign() * 1e7, // an angle beyond any continuous turn
        3 => m.header.layout_version = LAYOUT_VERSION.wrapping_add(1 + (bits.next() % 1000) as u32),
        4 => m.flags = 1 << (8 + bits.below(24)),
        5 => {
            for v in m.eta.iter_mut().chain(m.nu.iter_mut()).chain(m.actuators.iter_mut()) {
                *v = bits.any();
            }
            m.nu[bits.below(6)] = f64::NAN;
        }
        6 => match bits.below(4) {
            0 => m.eta[2] = bits.sign() * 2e6,         // 2000 km deep, or high
            1 => m.nu[bits.below(3)] = 30.0,           // faster than 20 m/s
            2 => m.actuators[0] = -5.0,                // negative thrust
            _ => m.actuators[1 + bits.below(2)] = 0.5, // a fin beyond 20°
        },
        _ => {
            // Valid, of a cycle long past, with angles beyond ±π as a vehicle that rolled
            // over and turned a few times has them (the plant's angles are continuous).
            m.header.seq = i % 2;
            m.header.sim_time_s = 0.05 * m.header.seq as f64;
            m.eta[3] = bits.sign() * 4.0;
            m.eta[5] = bits.sign() * 20.0;
        }
    }
    m
}

#[test]
fn ten_thousand_bad_measurements_are_counted_by_the_observer_and_the_mpc() {
    let stack = Stack::start();
    let transport = Transport::new(&stack.run.name).expect("joining the run");
    let mut estimates = transport.inbox::<Estimate>(&StackSettings::default()).expect("an estimate subscriber");
    let mut counted = 0;
    stack.fuzz(SAMPLES, bad_measurement, || {
        estimates.drain(|e| counted = counted.max(e.rejected_inputs)).expect("estimates");
        counted < SAMPLES
    });
    drop((estimates, transport));
    let (_, _, stderr) = stack.stop(ROWS);
    let (measurements, estimates, _) = mpc_refused(&stderr);
    eprintln!("{SAMPLES} bad measurements: the observer's estimates count {counted} rejected inputs, the mpc {measurements:?} (invalid, old)");
    assert_eq!(counted, SAMPLES, "rejected_inputs of the observer's estimates");
    assert_eq!(measurements, [INVALID, OLD, 0], "the mpc's refused measurements (invalid, old, ahead)");
    assert_eq!(estimates, [0; 3], "the mpc's refused estimates (invalid, old, ahead)");
}

/// Bad estimate number `i`: of the FTESO the run flies, generation 1 (the one in charge) or 2
/// (a newer one the MPC would switch to, were it valid).
fn bad_estimate(i: u64, next: u64, bits: &mut Bits) -> Estimate {
    let mut e = Estimate {
        kind: ObserverKind::Fteso as u32,
        z1: [1.0, 1.0, 30.0, 0.0, 0.0, 0.0],
        z2: [1.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..Estimate::default()
    };
    e.header.seq = next;
    e.header.sim_time_s = 0.05 * next as f64;
    e.header.generation = 1 + (bits.next() % 2) as u32;
    match i % 8 {
        0 => e.z1[bits.below(6)] = f64::NAN,
        1 => e.d_hat[bits.below(6)] = bits.sign() * f64::INFINITY,
        // A time before the start or beyond 1e9 s (the state's own ranges are not applied: a
        // finite state out of them is an observer that diverged, see `Estimate::malformed`).
        2 => e.header.sim_time_s = if bits.next().is_multiple_of(2) { -0.05 } else { 2e9 },
        3 => e.header.layout_version = LAYOUT_VERSION.wrapping_add(1 + (bits.next() % 1000) as u32),
        4 => e.kind = 3 + (bits.next() % 1000) as u32,
        5 => e.flags = 1 << (8 + bits.below(24)),
        6 => {
            for v in e.z1.iter_mut().chain(e.z2.iter_mut()).chain(e.z3.iter_mut()).chain(e.d_hat.iter_mut()) {
                *v = bits.any();
            }
            e.z2[bits.below(6)] = f64::NAN;
        }
        _ => {
            // Valid, but of a finished cycle, or of an older generation than the one in charge.
            if bits.next().is_multiple_of(2) {
                e.header.seq = 1;
                e.header.sim_time_s = 0.05;
                e.header.generation = 1;
            } else {
                e.header.generation = 0;
            }
        }
    }
    e
}

#[test]
fn ten_thousand_bad_estimates_are_counted_by_the_mpc() {
    let stack = Stack::start();
    stack.fuzz(SAMPLES, bad_estimate, || false);
    let (_, _, stderr) = stack.stop(ROWS);
    let (measurements, estimates, _) = mpc_refused(&stderr);
    eprintln!("{SAMPLES} bad estimates: the mpc counts {estimates:?} (invalid, old)");
    assert_eq!(estimates, [INVALID, OLD, 0], "the mpc's refused estimates (invalid, old, ahead)");
    assert_eq!(measurements, [0; 3], "the mpc's refused measurements (invalid, old, ahead)");
}

/// Issue 21, item 5: valid samples far ahead of the cycle being flown, `FAR` into each input.
const FAR: u64 = 20;

/// The `j`-th far-future `seq` after cycle `next`: consecutive ones a million cycles ahead, so
/// that they also follow each other (a screen must not take them for its stream), and a few
/// at the very end of the range.
fn far(j: u64, next: u64) -> u64 {
    if j % 5 == 4 {
        u64::MAX - j
    } else {
        next + 1_000_000 + j
    }
}

#[test]
fn twenty_far_future_samples_into_each_input_are_refused_and_counted() {
    let stack = Stack::start();
    let transport = Transport::new(&stack.run.name).expect("joining the run");
    let mut estimates = transport.inbox::<Estimate>(&StackSettings::default()).expect("an estimate subscriber");
    stack.fuzz(
        FAR,
        |j, next, _| {
            let mut c = Command { u_c: [100.0, 0.0, 0.0], ..Command::default() };
            c.header.seq = far(j, next);
            c
        },
        || false,
    );
    let mut counted = 0;
    stack.fuzz(
        FAR,
        |j, next, _| {
            let mut m = Measurement {
                eta: [1.0, 1.0, 30.0, 0.0, 0.0, 0.0],
                nu: [1.5, 0.0, 0.0, 0.0, 0.0, 0.0],
                ..Measurement::default()
            };
            m.header.seq = far(j, next);
            m.header.sim_time_s = 0.05 * next as f64;
            m
        },
        || {
            estimates.drain(|e| counted = counted.max(e.rejected_inputs)).expect("estimates");
            counted < FAR
        },
    );
    stack.fuzz(
        FAR,
        |j, next, _| {
            let mut e = Estimate {
                kind: ObserverKind::Fteso as u32,
                z1: [1.0, 1.0, 30.0, 0.0, 0.0, 0.0],
                z2: [1.5, 0.0, 0.0, 0.0, 0.0, 0.0],
                ..Estimate::default()
            };
            e.header.seq = far(j, next);
            e.header.sim_time_s = 0.05 * next as f64;
            e.header.generation = 1;
            e
        },
        || false,
    );
    drop((estimates, transport));
    // Long enough for every batch to be drained, and for a screen that would take a run of them
    // for its stream (`screen::RESYNC_AFTER`) to do so.
    let (file, _, stderr) = stack.stop(3 * FAR as usize);
    let (measurements, estimates, resyncs) = mpc_refused(&stderr);
    eprintln!(
        "{FAR} far-future samples into each input: run.json {} stale commands; the observer counts {counted}; \
         the mpc {measurements:?} measurements, {estimates:?} estimates (invalid, old, ahead), {resyncs} resyncs",
        file["stale_commands"]
    );
    assert_eq!((file["rejected_commands"].as_u64(), file["stale_commands"].as_u64()), (Some(0), Some(FAR)));
    assert_eq!(counted, FAR, "rejected_inputs of the observer's estimates");
    assert_eq!(measurements, [0, 0, FAR], "the mpc's refused measurements (invalid, old, ahead)");
    assert_eq!(estimates, [0, 0, FAR], "the mpc's refused estimates (invalid, old, ahead)");
    assert_eq!(resyncs, 0, "a screen took the injected samples for its stream");
    let latency = &file["latency"];
    assert_eq!(
        (latency["ahead_samples"].as_u64(), latency["out_of_order_samples"].as_u64(), latency["lost_samples"].as_u64()),
        (Some(FAR), Some(0), Some(0)),
        "the latency tool's counts"
    );
    let recorder = &file["recorder"];
    assert_eq!(
        (recorder["lost"].as_u64(), recorder["out_of_sequence"].as_u64(), recorder["resyncs"].as_u64()),
        (Some(0), Some(FAR), Some(0)),
        "the recorder's counts: {recorder}"
    );
    assert!(
        stderr.contains(&format!(
            "observer: {FAR} measurements rejected (0 invalid, 0 of an old cycle, {FAR} too far ahead); 0 resyncs"
        )),
        "the observer's line"
    );
}
