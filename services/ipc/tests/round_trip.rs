//! A measurement goes simulator → MPC and a command comes back, between two
//! threads with a node each, every value and header field intact.

mod common;

use std::sync::mpsc;
use std::thread;

use common::{receive, RunGuard};
use eddy_ipc::{RunName, StackSettings, Transport, Waiter};
use eddy_shared_types::{Command, Measurement, MpcStatus, Sample};

const CYCLES: u64 = 20;

/// The simulator's measurement of cycle `k`: every field distinct.
fn fill_measurement(k: u64, m: &mut Measurement) {
    let x = k as f64;
    let h = m.header_mut();
    h.seq = k;
    h.sim_time_s = 0.05 * x;
    h.stamps.measurement_published_ns = 1_000 + k;
    h.generation = 7;
    m.eta = [x, -x, 30.0 + x, 0.01, -0.02, 1e4 - x];
    m.nu = [1.5, 0.1, -0.05, 0.01, 0.02, -0.03 * x];
    m.actuators = [80.0 + x, 0.1, -0.2];
    m.flags = (k % 2) as u32 * Measurement::FAILSAFE;
}

/// The MPC's answer to measurement `m`: keeps its header, adds a stamp.
fn fill_command(m: &Measurement, c: &mut Command) {
    c.header = m.header;
    c.header.stamps.command_published_ns = m.header.stamps.measurement_published_ns + 500;
    c.u_c = [m.actuators[0], -m.eta[3], m.eta[4]];
    c.status = MpcStatus::IterationLimit as u32;
    c.flags = Command::FALLBACK_NO_OBSERVER;
    c.sqp_iterations = 3;
    c.solve_ns = 123_456 + m.header.seq;
    c.q_v = [1.0, 2.0, 3.0, 4.0, 5.0, m.eta[0]];
    c.r_weight = [1e-3, 0.1, 0.2];
    c.d_hat_used = m.nu;
}

fn expected<T: Default>(fill: impl FnOnce(&mut T)) -> T {
    let mut value = T::default();
    fill(&mut value);
    value
}

/// Answers every measurement with a command, `CYCLES` times.
fn mpc(run: RunName, ready: mpsc::Sender<()>) {
    let settings = StackSettings::default();
    let transport = Transport::new(&run).unwrap();
    let mut measurements = transport.inbox::<Measurement>(&settings).unwrap();
    let mut commands = transport.outbox::<Command>(&settings).unwrap();
    let waiter = Waiter::new().unwrap();
    ready.send(()).unwrap();
    for k in 0..CYCLES {
        let got = receive(&waiter, &mut measurements, 1);
        assert_eq!(got, [expected(|m| fill_measurement(k, m))]);
        commands.send(|c| fill_command(&got[0], c)).unwrap();
    }
}

#[test]
fn measurement_and_command_round_trip_intact() {
    let guard = RunGuard::new("round-trip");
    let settings = StackSettings::default();
    let supervisor = Transport::new(&guard.run).unwrap();
    let _services = supervisor.create_services(&settings).unwrap();

    let transport = Transport::new(&guard.run).unwrap();
    let mut measurements = transport.outbox::<Measurement>(&settings).unwrap();
    let mut commands = transport.inbox::<Command>(&settings).unwrap();
    let waiter = Waiter::new().unwrap();

    let (ready_tx, ready_rx) = mpsc::channel();
    let run = guard.run.clone();
    let mpc = thread::spawn(move || mpc(run, ready_tx));
    ready_rx.recv().expect("MPC thread failed before it was ready");

    for k in 0..CYCLES {
        measurements.send(|m| fill_measurement(k, m)).unwrap();
        let sent = expected(|m| fill_measurement(k, m));
        assert_eq!(receive(&waiter, &mut commands, 1), [expected(|c| fill_command(&sent, c))], "cycle {k}");
    }
    mpc.join().unwrap();
}
