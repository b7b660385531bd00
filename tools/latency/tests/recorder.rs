//! The recorder against hand-made samples: known stamps give known stage values, misses, sample
//! accounting and the worst cycle.

use eddy_latency::{Provenance, Recorder, Report, Stage, StageStats, LATE_WINDOW};
use eddy_shared_types::{Command, Cycle, Header, Measurement, StageStamps};

const US: u64 = 1_000;
const MS: u64 = 1_000_000;
const BUDGET_NS: u64 = 50 * MS;
/// Offsets of the six stamps from the measurement's publication in a healthy cycle, ns.
const HEALTHY: [u64; 6] = [0, 10 * US, 110 * US, 130 * US, 1_130 * US, 1_150 * US];

/// The stamps of cycle `seq` with these offsets (0 = not passed), the cycle starting at
/// `seq` × 50 ms.
fn stamps(seq: u64, offsets: [Option<u64>; 6]) -> StageStamps {
    let at = |i: usize| offsets[i].map_or(0, |o| (seq + 1) * BUDGET_NS + o);
    StageStamps {
        measurement_published_ns: at(0),
        observer_received_ns: at(1),
        estimate_published_ns: at(2),
        mpc_received_ns: at(3),
        command_published_ns: at(4),
        command_received_ns: at(5),
    }
}

fn header(seq: u64, stamps: StageStamps) -> Header {
    Header { seq, sim_time_s: seq as f64 * 0.05, stamps, ..Header::default() }
}

fn complete(seq: u64, offsets: [u64; 6]) -> Cycle {
    Cycle { header: header(seq, stamps(seq, offsets.map(Some))), flags: Cycle::REALTIME, reserved: 0 }
}

/// A realtime cycle whose command did not come in time: only the measurement stamp.
fn missed(seq: u64) -> Cycle {
    let mut only_measured = [None; 6];
    only_measured[0] = Some(0);
    Cycle {
        header: header(seq, stamps(seq, only_measured)),
        flags: Cycle::FAILSAFE | Cycle::MISSED | Cycle::REALTIME,
        reserved: 0,
    }
}

/// The command of cycle `seq` as the MPC published it (no `command_received_ns`).
fn command(seq: u64, offsets: [u64; 6]) -> Command {
    let mut o = offsets.map(Some);
    o[5] = None;
    Command { header: header(seq, stamps(seq, o)), ..Command::default() }
}

fn report(recorder: Recorder) -> Report {
    let provenance = Provenance { git_commit: "test".into(), config_hash: None, run: "test".into() };
    Report::new(&recorder.finish(), 50.0, provenance)
}

fn stage(report: &Report, stage: Stage) -> &StageStats {
    &report.stages[&stage]
}

/// `actual` µs is `expected` µs to the histogram's resolution (0.512 µs below 1 ms, 0.1 % above).
fn assert_near(actual: f64, expected: f64) {
    assert!((actual - expected).abs() <= 0.6 + expected * 1e-3, "{actual} µs, expected {expected} µs");
}

#[test]
fn known_stamps_give_known_stage_values() {
    let mut recorder = Recorder::new(BUDGET_NS);
    for seq in 0..10 {
        recorder.cycle(&complete(seq, HEALTHY));
    }
    let r = report(recorder);
    assert_eq!((r.cycles, r.misses, r.failsafe_cycles, r.mode.as_str()), (10, 0, 0, "realtime"));
    let expected = [10.0, 100.0, 20.0, 1_000.0, 20.0, 1_150.0];
    assert_eq!(r.stages.keys().copied().collect::<Vec<_>>(), Stage::ALL);
    for (s, us) in Stage::ALL.into_iter().zip(expected) {
        let stats = stage(&r, s);
        assert_eq!(stats.count, 10, "{s:?}");
        for value in [stats.mean_us, stats.p50_us, stats.p99_us, stats.max_us] {
            assert_near(value, us);
        }
    }
    let worst = r.worst.unwrap();
    assert_eq!(worst.stage, Stage::MpcCompute);
    assert_near(worst.us, 1_150.0);
}

#[test]
fn flagged_cycles_are_misses_and_long_ones_over_budget() {
    let mut recorder = Recorder::new(BUDGET_NS);
    let mut slow = HEALTHY;
    slow[4] = 52 * MS; // the MPC took 52 ms, yet the simulator had the command in time
    slow[5] = 52 * MS + 20 * US;
    recorder.cycle(&complete(0, HEALTHY));
    recorder.cycle(&complete(1, slow));
    assert_eq!(recorder.misses(), 0, "a miss is the simulator's flag (Cycle::missed), not a long cycle");
    recorder.cycle(&missed(2));
    assert_eq!(recorder.misses(), 1, "a flagged cycle is a miss at once, before its command");
    let r = report(recorder);
    assert_eq!((r.cycles, r.misses, r.over_budget_cycles, r.failsafe_cycles), (3, 1, 1, 1));
    assert_eq!(stage(&r, Stage::Cycle).count, 2);
    assert!(r.over_budget());
}

#[test]
fn far_future_commands_and_records_are_counted_ahead_not_out_of_order() {
    let mut recorder = Recorder::new(BUDGET_NS);
    recorder.cycle(&complete(0, HEALTHY)); // the lead counts from the newest record
    for seq in 1..=10 {
        recorder.command(&command(seq, HEALTHY));
        recorder.command(&command(seq + 1_000_000, HEALTHY));
        recorder.cycle(&complete(seq, HEALTHY));
        recorder.cycle(&complete(seq + 2_000_000, HEALTHY));
    }
    let r = report(recorder);
    assert_eq!((r.cycles, r.ahead_samples, r.out_of_order_samples, r.lost_samples), (11, 20, 0, 0));
}

#[test]
fn a_late_command_supplies_the_stamps_of_its_missed_cycle() {
    let mut late = HEALTHY;
    late[4] = 61 * MS; // published after the 50 ms deadline
    for command_first in [false, true] {
        let mut recorder = Recorder::new(BUDGET_NS);
        recorder.cycle(&complete(0, HEALTHY));
        if command_first {
            recorder.command(&command(1, late));
            recorder.cycle(&missed(1));
        } else {
            recorder.cycle(&missed(1));
            recorder.command(&command(1, late));
        }
        recorder.command(&command(0, HEALTHY)); // already closed: ignored
        let r = report(recorder);
        let mpc = stage(&r, Stage::MpcCompute);
        assert_eq!(mpc.count, 2);
        assert_near(mpc.max_us, 61_000.0 - 130.0);
        assert_eq!((stage(&r, Stage::MpcToSim).count, stage(&r, Stage::Cycle).count), (1, 1));
        let worst = r.worst.unwrap();
        assert_eq!((worst.seq, worst.stage), (1, Stage::MpcCompute), "the missed cycle is the worst");
        assert_near(worst.us, 61_000.0);
        assert_eq!((r.misses, r.unanswered_cycles), (1, 0));
    }
}

#[test]
fn a_missed_cycle_without_command_is_closed_after_the_window() {
    let mut recorder = Recorder::new(BUDGET_NS);
    recorder.cycle(&missed(0));
    for seq in 1..=LATE_WINDOW {
        recorder.cycle(&complete(seq, HEALTHY));
    }
    recorder.command(&command(0, HEALTHY)); // too late even for the window
    let r = report(recorder);
    assert_eq!((r.cycles, r.misses, r.unanswered_cycles), (LATE_WINDOW + 1, 1, 1));
    assert_eq!(stage(&r, Stage::MpcCompute).count, LATE_WINDOW);
}

#[test]
fn lost_duplicated_and_out_of_order_samples_are_counted() {
    let mut recorder = Recorder::new(BUDGET_NS);
    let m = |seq| Measurement { header: header(seq, StageStamps::default()), ..Measurement::default() };
    recorder.measurement(&m(0));
    for seq in [1, 2, 4, 3, 3, 6] {
        recorder.cycle(&complete(seq, HEALTHY));
    }
    recorder.command(&command(7, HEALTHY));
    recorder.command(&command(7, HEALTHY));
    let r = report(recorder);
    // 0 was measured but its record never came, nor did 5's.
    assert_eq!((r.cycles, r.lost_samples), (5, 2));
    assert_eq!((r.duplicate_samples, r.out_of_order_samples), (2, 1));
    assert_eq!(stage(&r, Stage::Cycle).count, 5, "the duplicate is not recorded twice");
}

#[test]
fn invalid_samples_are_rejected_and_counted() {
    let mut recorder = Recorder::new(BUDGET_NS);
    let mut bad = complete(0, HEALTHY);
    bad.header.sim_time_s = f64::NAN;
    recorder.cycle(&bad);
    recorder.cycle(&Cycle { flags: 1 << 7, ..complete(1, HEALTHY) });
    let r = report(recorder);
    assert_eq!((r.cycles, r.rejected_samples), (0, 2));
    assert!(r.worst.is_none() && !r.over_budget());
}
