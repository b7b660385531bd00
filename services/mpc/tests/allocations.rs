//! A cycle allocates nothing after the first: counted by a global allocator around each
//! `Mpc::solve` of a closed loop (RTI and full SQP, starting 5 m off the line in a
//! cross-current, so that line searches, damping and shifted plans all run). With
//! `qp_solver = "dense"` a cycle after the first allocates exactly nothing. With clarabel the
//! allocations allowed are clarabel's own inside each QP solve (it rebuilds a map of its
//! timers per call), counted here on a QP of clarabel's alone; the MPC's code adds none.

mod common;

use std::cell::Cell;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT};
use eddy_mpc::{CountingAllocator, Mpc, MpcConfig, MpcInput, MpcOutput, QpSolver, SqpMode};
use eddy_simulator::ConstantCurrent;

#[global_allocator]
static COUNTING: CountingAllocator = CountingAllocator;

/// Allocations of one clarabel solve after its first, on min x² s.t. x ≥ 1.
fn clarabel_allocations_per_solve() -> u64 {
    let p = CscMatrix::new(1, 1, vec![0, 1], vec![0], vec![2.0]);
    let a = CscMatrix::new(1, 1, vec![0, 1], vec![0], vec![-1.0]);
    let settings = DefaultSettingsBuilder::default().verbose(false).presolve_enable(false).build().unwrap();
    let mut solver = DefaultSolver::new(&p, &[0.0], &a, &[-1.0], &[NonnegativeConeT(1)], settings).unwrap();
    solver.solve();
    let before = CountingAllocator::allocations();
    solver.solve();
    CountingAllocator::allocations() - before
}

#[test]
fn a_cycle_allocates_nothing_after_the_first() {
    let per_qp = clarabel_allocations_per_solve();
    assert!(per_qp <= 2, "clarabel allocates {per_qp} times per solve");
    closed_loops(QpSolver::Clarabel, per_qp);
}

#[test]
fn with_the_dense_qp_solver_a_cycle_allocates_nothing_at_all() {
    closed_loops(QpSolver::Dense, 0);
}

/// The closed loops of both modes with `qp_solver`, asserting `per_qp` allocations per QP
/// solve in each cycle after the first, and none besides.
fn closed_loops(qp_solver: QpSolver, per_qp: u64) {
    let current = ConstantCurrent { speed: 0.8, direction: 1.2 };
    for mode in [SqpMode::RealTimeIteration, SqpMode::Full { max_iter: 10, tol: 1e-4 }] {
        let mut mpc = Mpc::new(MpcConfig { mode, qp_solver, ..MpcConfig::default() }, common::nominal()).unwrap();
        let allocations = Cell::new(0);
        let solve = |mpc: &mut Mpc, input: &MpcInput| -> MpcOutput {
            let before = CountingAllocator::allocations();
            let out = mpc.solve(input);
            allocations.set(CountingAllocator::allocations() - before);
            out
        };
        let (mut cycles, mut qp_solves, mut simulations) = (0, 0, 0);
        common::closed_loop_solving(common::plant_off_line(5.0), &mut mpc, &current, true, 15.0, solve, |out, _, _| {
            cycles += 1;
            qp_solves += out.work.qp_solves;
            simulations += out.work.simulations;
            let expected = u64::from(out.work.qp_solves) * per_qp;
            if cycles > 1 {
                let got = allocations.get();
                let qps = out.work.qp_solves;
                assert_eq!(got, expected, "{qp_solver:?}, {mode:?}, cycle {cycles}: {got} allocations for {qps} QPs");
            }
        });
        assert_eq!(cycles, 300);
        assert!(qp_solves >= 300 && simulations >= 300, "{mode:?}: {qp_solves} QPs, {simulations} simulations");
        assert_eq!(mpc.failures(), 0, "{qp_solver:?}, {mode:?}");
    }
}
