//! `latency.json`: the summary of a recording, and its terminal table.

use std::collections::BTreeMap;

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

use crate::recorder::{Recording, WorstCycle};
use crate::stage::Stage;
use crate::swap::SwapWindow;

/// Version of the `latency.json` layout.
pub const SCHEMA_VERSION: u32 = 1;

/// Where a recording came from, supplied by the caller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Commit the tool was built from.
    pub git_commit: String,
    /// Hash of the run's configuration, as the supervisor computed it; `None` if not given.
    pub config_hash: Option<String>,
    /// The run's name.
    pub run: String,
}

/// The longest cycle of the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Worst {
    pub seq: u64,
    pub sim_time_s: f64,
    /// The stage that took longest in it.
    pub stage: Stage,
    /// Measurement published → the latest stamp the cycle reached (command received by the
    /// simulator, if it was), µs.
    pub us: f64,
}

/// Statistics of one stage's histogram, µs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageStats {
    pub count: u64,
    pub mean_us: f64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub p9999_us: f64,
    pub max_us: f64,
}

/// The `latency.json` object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub schema_version: u32,
    #[serde(flatten)]
    pub provenance: Provenance,
    /// `realtime` or `lockstep`, as the simulator's records said.
    pub mode: String,
    /// Cycles recorded (distinct cycle records received).
    pub cycles: u64,
    pub budget_ms: f64,
    /// Deadline misses: the cycles the simulator flagged missed (`Cycle::missed`, realtime
    /// only), the same cycles as `run.json`'s `missed_deadlines`.
    pub misses: u64,
    /// Cycles longer than the budget, missed or not.
    #[serde(default)]
    pub over_budget_cycles: u64,
    /// Cycles flown without a command in time.
    pub failsafe_cycles: u64,
    /// Of those, the cycles whose command never came at all (the MPC skipped or lost them).
    pub unanswered_cycles: u64,
    /// The longest cycle measured; a cycle without its command has no measured length and only
    /// counts as a miss.
    pub worst: Option<Worst>,
    /// Cycle records never received.
    pub lost_samples: u64,
    pub duplicate_samples: u64,
    pub out_of_order_samples: u64,
    /// Samples that failed validation.
    pub rejected_samples: u64,
    /// Valid commands or records far ahead of the newest record (`MAX_LEAD`).
    #[serde(default)]
    pub ahead_samples: u64,
    /// Every stage, in pipeline order.
    pub stages: BTreeMap<Stage, StageStats>,
    /// The observer hand-overs (swaps, and restarts), each with its window of cycles and the
    /// worst cycle in it.
    #[serde(default)]
    pub swaps: Vec<SwapReport>,
}

/// One observer hand-over: the first cycle flown with the new generation, and the window
/// around it (from [`crate::SWAP_BEFORE`] cycles before to [`crate::SWAP_AFTER`] after).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SwapReport {
    pub seq: u64,
    pub sim_time_s: f64,
    pub from_generation: u32,
    pub to_generation: u32,
    pub first_seq: u64,
    pub last_seq: u64,
    pub cycles: u64,
    pub misses: u64,
    pub worst: Option<Worst>,
}

impl Worst {
    fn of(w: &WorstCycle) -> Self {
        Self { seq: w.seq, sim_time_s: w.sim_time_s, stage: w.stage, us: us(w.ns as f64) }
    }

    fn line(&self) -> String {
        format!(
            "seq {} at t = {:.2} s, {:.1} µs, longest stage {}",
            self.seq,
            self.sim_time_s,
            self.us,
            self.stage.name()
        )
    }
}

impl SwapReport {
    fn of(w: &SwapWindow) -> Self {
        Self {
            seq: w.seq,
            sim_time_s: w.sim_time_s,
            from_generation: w.from_generation,
            to_generation: w.to_generation,
            first_seq: w.first,
            last_seq: w.last,
            cycles: w.cycles,
            misses: w.misses,
            worst: w.worst.as_ref().map(Worst::of),
        }
    }

    fn line(&self) -> String {
        let worst = self.worst.as_ref().map_or_else(|| "none measured".to_owned(), Worst::line);
        format!(
            "swap at seq {} (t = {:.2} s), generation {} → {}: cycles {} … {}, {} recorded, {} missed; worst {worst}",
            self.seq,
            self.sim_time_s,
            self.from_generation,
            self.to_generation,
            self.first_seq,
            self.last_seq,
            self.cycles,
            self.misses
        )
    }
}

/// ns → µs.
fn us(ns: f64) -> f64 {
    ns / 1e3
}

impl StageStats {
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        let at = |q: f64| us(h.value_at_quantile(q) as f64);
        Self {
            count: h.len(),
            mean_us: us(h.mean()),
            p50_us: at(0.5),
            p90_us: at(0.9),
            p99_us: at(0.99),
            p999_us: at(0.999),
            p9999_us: at(0.9999),
            max_us: us(h.max() as f64),
        }
    }
}

impl Report {
    pub fn new(recording: &Recording, budget_ms: f64, provenance: Provenance) -> Self {
        let stages = Stage::ALL.iter().zip(&recording.histograms);
        Self {
            schema_version: SCHEMA_VERSION,
            provenance,
            mode: if recording.realtime { "realtime" } else { "lockstep" }.to_owned(),
            cycles: recording.cycles,
            budget_ms,
            misses: recording.misses,
            over_budget_cycles: recording.over_budget,
            failsafe_cycles: recording.failsafe,
            unanswered_cycles: recording.unanswered,
            worst: recording.worst.as_ref().map(Worst::of),
            lost_samples: recording.samples.lost,
            duplicate_samples: recording.samples.duplicated,
            out_of_order_samples: recording.samples.out_of_order,
            rejected_samples: recording.samples.rejected,
            ahead_samples: recording.samples.ahead,
            stages: stages.map(|(&stage, h)| (stage, StageStats::of(h))).collect(),
            swaps: recording.swaps.iter().map(SwapReport::of).collect(),
        }
    }

    /// Whether the run broke its budget: a missed deadline, or a worst cycle longer than it.
    pub fn over_budget(&self) -> bool {
        self.misses > 0 || self.worst.as_ref().is_some_and(|w| w.us > self.budget_ms * 1e3)
    }

    /// The terminal summary: one row per stage, then the counts and the worst cycle.
    pub fn table(&self) -> String {
        let mut lines = vec![
            format!(
                "latency of run {} ({}, {} cycles, budget {} ms)",
                self.provenance.run, self.mode, self.cycles, self.budget_ms
            ),
            format!(
                "{:<17}{:>8}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}  (µs)",
                "stage", "count", "mean", "p50", "p90", "p99", "p99.9", "p99.99", "max"
            ),
        ];
        for (stage, s) in &self.stages {
            let values = [s.mean_us, s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.p9999_us, s.max_us];
            let cells: String = values.iter().map(|v| format!("{v:>10.1}")).collect();
            lines.push(format!("{:<17}{:>8}{cells}", stage.name(), s.count));
        }
        lines.push(format!(
            "misses {}, over budget {}, failsafe cycles {} ({} never answered), lost {}, duplicated {}, out of order {}, \
             rejected {}, ahead {}",
            self.misses,
            self.over_budget_cycles,
            self.failsafe_cycles,
            self.unanswered_cycles,
            self.lost_samples,
            self.duplicate_samples,
            self.out_of_order_samples,
            self.rejected_samples,
            self.ahead_samples
        ));
        lines.push(match &self.worst {
            Some(w) => format!("worst cycle: {}", w.line()),
            None => "worst cycle: none measured".to_owned(),
        });
        lines.extend(self.swaps.iter().map(SwapReport::line));
        lines.join("\n") + "\n"
    }
}
