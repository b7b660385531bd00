//! The recorder: matches each cycle's records by `seq`, puts every stage it passed into that
//! stage's histogram, and counts deadline misses and lost, duplicated or out-of-order samples.
//!
//! A cycle's [`Cycle`] record carries all six stamps when the simulator received the command in
//! time. When it did not (the failsafe acted), the stamps up to the MPC's publication can only
//! come from the [`Command`] itself, which may arrive before or after the record, or never. The
//! recorder therefore holds such a cycle until its command shows up, or until
//! [`LATE_WINDOW`] newer cycles have been closed, or the end.

use std::collections::BTreeMap;

use eddy_shared_types::{Command, Cycle, Measurement, Sample, StageStamps, MAX_LEAD};
use hdrhistogram::Histogram;

use crate::sequence::{Arrival, SeqAccount};
use crate::stage::{reach, Stage};
use crate::swap::{Closed, SwapWindow, SwapWindows};

/// Lowest discernible value of the histograms: 1 µs, in ns.
pub const LOWEST_NS: u64 = 1_000;
/// Highest trackable value: 60 s, in ns. Longer spans are recorded as 60 s.
pub const HIGHEST_NS: u64 = 60_000_000_000;
/// Significant decimal digits of the histograms.
pub const SIGNIFICANT_DIGITS: u8 = 3;
/// How many newer cycles a cycle without a command waits for its late command.
pub const LATE_WINDOW: u64 = 64;

/// A histogram of spans in ns, 1 µs to 60 s, 3 significant digits.
pub fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(LOWEST_NS, HIGHEST_NS, SIGNIFICANT_DIGITS).expect("valid bounds")
}

/// The longest cycle so far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorstCycle {
    pub seq: u64,
    pub sim_time_s: f64,
    /// The stage that took longest in it.
    pub stage: Stage,
    /// Measurement published → the latest stamp it reached (command received, if it was), ns.
    pub ns: u64,
    /// Whether it missed its deadline; missed cycles rank above all others.
    pub missed: bool,
}

/// Counts of what arrived, and how.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Samples {
    /// Cycle records never received although later ones (or the cycle's measurement) were.
    pub lost: u64,
    /// Cycle records or commands received twice.
    pub duplicated: u64,
    /// Cycle records or commands received after a later one.
    pub out_of_order: u64,
    /// Samples that failed validation (NaN, unknown flags, foreign layout).
    pub rejected: u64,
    /// Valid commands or records more than `MAX_LEAD` cycles past the newest record (a
    /// far-future `seq`), refused so that they do not count every real one out of order.
    pub ahead: u64,
}

/// What a finished recording holds.
#[derive(Clone, Debug)]
pub struct Recording {
    /// Cycles closed (distinct cycle records).
    pub cycles: u64,
    /// Cycles the simulator flagged missed ([`Cycle::missed`]).
    pub misses: u64,
    /// Cycles longer than the budget, missed or not (in lockstep there is no deadline).
    pub over_budget: u64,
    /// Cycles flown without a command in time.
    pub failsafe: u64,
    /// Of those, the cycles whose command never came at all, not even late.
    pub unanswered: u64,
    /// Whether the simulator ran in realtime (any record said so).
    pub realtime: bool,
    pub worst: Option<WorstCycle>,
    pub samples: Samples,
    /// One histogram per stage, in [`Stage::ALL`] order, in ns.
    pub histograms: [Histogram<u64>; 6],
    /// The observer hand-overs (swaps, restarts), each with the worst cycle around it.
    pub swaps: Vec<SwapWindow>,
}

/// One half of a cycle whose other half has not arrived yet.
enum Waiting {
    /// The record of a cycle that closed without its command, waiting for the late command.
    Record(Cycle),
    /// A command's stamps, waiting for its cycle's record (usually it is complete, and then
    /// they are not needed).
    Command(StageStamps),
}

pub struct Recorder {
    budget_ns: u64,
    records: SeqAccount,
    commands: SeqAccount,
    waiting: BTreeMap<u64, Waiting>,
    swaps: SwapWindows,
    recording: Recording,
}

impl Recorder {
    /// A recorder that counts the simulator's deadline misses and the cycles longer than
    /// `budget_ns`.
    pub fn new(budget_ns: u64) -> Self {
        Self {
            budget_ns,
            records: SeqAccount::default(),
            commands: SeqAccount::default(),
            waiting: BTreeMap::new(),
            swaps: SwapWindows::default(),
            recording: Recording {
                cycles: 0,
                misses: 0,
                over_budget: 0,
                failsafe: 0,
                unanswered: 0,
                realtime: false,
                worst: None,
                samples: Samples::default(),
                histograms: std::array::from_fn(|_| histogram()),
                swaps: Vec::new(),
            },
        }
    }

    /// Deadline misses so far.
    pub fn misses(&self) -> u64 {
        self.recording.misses
    }

    /// Cycles closed so far.
    pub fn cycles(&self) -> u64 {
        self.recording.cycles
    }

    /// A measurement: its cycle's record is expected from now on.
    pub fn measurement(&mut self, m: &Measurement) {
        if self.accept(m) {
            self.records.expect_from(m.header.seq);
        }
    }

    /// The simulator's record of a closed cycle. Its miss is counted at once; its stages once
    /// its stamps are complete.
    pub fn cycle(&mut self, c: &Cycle) {
        let seq = c.header.seq;
        if !self.accept(c) || !self.within_lead(seq) || self.records.observe(seq) == Arrival::Duplicate {
            return;
        }
        let r = &mut self.recording;
        r.cycles += 1;
        r.misses += u64::from(c.missed());
        r.over_budget += u64::from(Stage::Cycle.span(&c.header.stamps).is_some_and(|ns| ns > self.budget_ns));
        r.failsafe += u64::from(c.has(Cycle::FAILSAFE));
        r.realtime |= c.has(Cycle::REALTIME);
        match (c.has(Cycle::FAILSAFE), self.waiting.remove(&seq)) {
            (false, _) => self.close(c, c.header.stamps),
            (true, Some(Waiting::Command(stamps))) => self.close(c, late(c, stamps)),
            (true, _) => {
                self.waiting.insert(seq, Waiting::Record(*c));
            }
        }
        self.expire((seq + 1).saturating_sub(LATE_WINDOW));
    }

    /// A command as the MPC published it; only needed for a cycle that closed without it.
    pub fn command(&mut self, c: &Command) {
        let seq = c.header.seq;
        if !self.accept(c) || !self.within_lead(seq) || self.commands.observe(seq) == Arrival::Duplicate {
            return;
        }
        match self.waiting.remove(&seq) {
            Some(Waiting::Record(cycle)) => self.close(&cycle, late(&cycle, c.header.stamps)),
            _ if self.records.contains(seq) => {} // closed with all its stamps already
            _ => {
                self.waiting.insert(seq, Waiting::Command(c.header.stamps));
            }
        }
    }

    /// Closes every cycle still waiting for its command and returns the recording.
    pub fn finish(mut self) -> Recording {
        self.expire(u64::MAX);
        let mut recording = self.recording;
        recording.samples.lost = self.records.lost();
        recording.samples.duplicated = self.records.duplicates() + self.commands.duplicates();
        recording.samples.out_of_order = self.records.out_of_order() + self.commands.out_of_order();
        recording.swaps = self.swaps.finish();
        recording
    }

    /// Validates a sample, counting it if rejected.
    fn accept(&mut self, s: &impl Sample) -> bool {
        let valid = s.validate().is_ok();
        // Not `+= u64::from(!valid)`: rustc 1.95 drops that store on the caller's early return
        // (rust-lang/rust#158206); the rejection test catches it in release builds.
        if !valid {
            self.recording.samples.rejected += 1;
        }
        valid
    }

    /// Whether `seq` is at most `MAX_LEAD` past the newest record (any before the first);
    /// counts it as ahead if not.
    fn within_lead(&mut self, seq: u64) -> bool {
        let ok = self.records.newest().is_none_or(|n| seq <= n.saturating_add(MAX_LEAD));
        if !ok {
            self.recording.samples.ahead += 1;
        }
        ok
    }

    /// Closes the cycles before `seq` that still wait for their command, without it, and
    /// forgets the commands whose record never came (that loss is counted by the sequence
    /// accounting).
    fn expire(&mut self, seq: u64) {
        let kept = self.waiting.split_off(&seq);
        for (_, waiting) in std::mem::replace(&mut self.waiting, kept) {
            if let Waiting::Record(cycle) = waiting {
                self.close(&cycle, cycle.header.stamps);
            }
        }
    }

    /// Records the stages cycle `c` passed, by `stamps`, and keeps it if it is the worst.
    fn close(&mut self, c: &Cycle, stamps: StageStamps) {
        self.recording.unanswered += u64::from(stamps.command_published_ns == 0);
        for (stage, histogram) in Stage::ALL.iter().zip(&mut self.recording.histograms) {
            if let Some(ns) = stage.span(&stamps) {
                histogram.saturating_record(ns);
            }
        }
        let missed = c.missed();
        let measured = reach(&stamps).map(|(ns, stage)| WorstCycle {
            seq: c.header.seq,
            sim_time_s: c.header.sim_time_s,
            stage,
            ns,
            missed,
        });
        self.swaps.cycle(Closed { seq: c.header.seq, missed, measured }, c.header.generation, c.header.sim_time_s);
        let Some(cycle) = measured else { return };
        let worst = &mut self.recording.worst;
        if worst.is_none_or(|w| (cycle.missed, cycle.ns) > (w.missed, w.ns)) {
            *worst = Some(cycle);
        }
    }
}

/// The stamps of a cycle whose command came late: the command's, up to its publication.
fn late(c: &Cycle, command: StageStamps) -> StageStamps {
    StageStamps {
        measurement_published_ns: c.header.stamps.measurement_published_ns,
        command_received_ns: 0,
        ..command
    }
}
