//! The same inputs give bit-identical outputs (the wall-clock phase times aside), whatever the
//! linearisation's thread count.

mod common;

use eddy_mpc::{Mpc, MpcConfig, MpcOutput, SqpMode};
use eddy_simulator::ConstantCurrent;

fn bits(out: &MpcOutput) -> Vec<u64> {
    let c = out.command;
    [c.thrust, c.delta_s, c.delta_r, out.cost]
        .into_iter()
        .chain(out.q_v)
        .chain(out.r_weight)
        .map(f64::to_bits)
        .chain([out.sqp_iterations as u64, out.status as u64])
        .collect()
}

fn run(config: &MpcConfig) -> Vec<Vec<u64>> {
    let current = ConstantCurrent { speed: 0.5, direction: 1.0 };
    let mut mpc = Mpc::new(config.clone(), common::nominal()).unwrap();
    let mut outputs = Vec::new();
    common::closed_loop(&mut mpc, &current, true, 5.0, |out, _, _| outputs.push(bits(out)));
    outputs
}

#[test]
fn same_inputs_same_outputs() {
    for config in
        [MpcConfig::default(), MpcConfig { mode: SqpMode::Full { max_iter: 10, tol: 1e-4 }, ..MpcConfig::default() }]
    {
        let (a, b) = (run(&config), run(&config));
        assert_eq!(a.len(), 100);
        assert!(a == b, "outputs differ ({:?})", config.mode);
    }
}

/// The linearisation's threads share its columns; the plans do not depend on how many there are.
#[test]
fn any_thread_count_gives_the_same_outputs() {
    for mode in [SqpMode::RealTimeIteration, SqpMode::Full { max_iter: 10, tol: 1e-4 }] {
        let single = run(&MpcConfig { mode, ..MpcConfig::default() });
        for linearise_threads in [2, 15] {
            let threaded = run(&MpcConfig { mode, linearise_threads, ..MpcConfig::default() });
            assert!(single == threaded, "{linearise_threads} threads differ from 1 ({mode:?})");
        }
    }
}
