//! Observer swaps of a running stack, make-before-break: the new observer (the next
//! generation) starts beside the one in charge and resumes from its latest estimate, runs in
//! shadow for the configured cycles, and takes over; then the old one is told to exit. If the
//! new one does not start, exits, or gives up on an invalid shadow output before taking over,
//! the swap is abandoned and the old one stays in charge. Swaps come from the launch file or
//! `--swap-at` (at a simulated time; in lockstep the simulator waits at the swap's cycle for
//! the new observer, so the run is reproducible) and from `eddy swap-observer` (at once).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use eddy_runtime::ClockMode;
use eddy_shared_types::{Estimate, Measurement};
use eddy_stack::swap::ObserverKind;
use serde::{Deserialize, Serialize};

use super::children::{save_resume, Children, Shadow};
use super::Plan;

/// How long a swap may take from its start to the hand-over.
const PATIENCE: Duration = Duration::from_secs(10);
/// Measurements kept to pair with an estimate of the same cycle.
const RECENT: usize = 16;

/// One swap, as `eddy status` shows it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SwapRecord {
    pub kind: String,
    /// "queued", "shadow", "took over" or "abandoned".
    pub state: String,
    /// The new observer's generation, once started.
    pub generation: Option<u32>,
    /// The cycle it takes over at, as it announced.
    pub takeover_cycle: Option<u64>,
    /// What happened, in words.
    pub detail: String,
}

/// What the supervisor sees of the samples: the cycle, the estimates in charge, and a swap's
/// announcement and abandonment.
#[derive(Default)]
pub struct Watch {
    /// The newest measurement's cycle index.
    pub cycle: Option<u64>,
    /// The newest estimate of an observer in charge: a restarted observer resumes from it.
    pub last: Option<Estimate>,
    recent: VecDeque<Measurement>,
    /// The newest generation seen in charge.
    newest_generation: u32,
    /// A shadow's announced generation and take-over cycle.
    announced: Option<(u32, u64)>,
    /// The generation of a shadow that gave up.
    abandoned: Option<u32>,
    /// Estimates refused as malformed (never kept as `last`).
    pub malformed: u64,
}

impl Watch {
    pub fn measurement(&mut self, m: &Measurement) {
        self.cycle = self.cycle.max(Some(m.header.seq));
        if self.recent.len() == RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(*m);
    }

    pub fn estimate(&mut self, e: &Estimate) {
        let generation = e.header.generation;
        if e.malformed() {
            // Never the state a restarted or swapped-in observer resumes from.
            self.malformed += 1;
        } else if e.in_charge() {
            self.newest_generation = self.newest_generation.max(generation);
            if self.last.is_none_or(|l| e.header.seq >= l.header.seq) {
                self.last = Some(*e);
            }
        } else if e.flags & Estimate::TAKEOVER != 0 {
            self.announced = Some((generation, e.header.seq));
        } else if e.flags & Estimate::ABANDON != 0 {
            self.abandoned = Some(generation);
        }
    }

    /// The newest estimate in charge of generation `generation` and cycle `seq`, with that
    /// cycle's measurement.
    fn pair(&self, generation: u32, seq: u64) -> Option<(Estimate, Measurement)> {
        let e = self.last.filter(|e| e.header.generation == generation && e.header.seq == seq)?;
        self.recent.iter().find(|m| m.header.seq == seq).map(|m| (e, *m))
    }
}

/// A swap asked for: to which kind, with which testing fault.
struct Request {
    record: usize,
    kind: ObserverKind,
    fault: Option<String>,
}

/// The swaps of a run: those scripted by cycle, those asked for, and the one under way.
pub struct Swaps {
    scripted: VecDeque<(u64, ObserverKind)>,
    requested: VecDeque<Request>,
    /// The record of the swap under way, and when it started.
    current: Option<(usize, Instant)>,
    shadow_cycles: u64,
    records: Vec<SwapRecord>,
}

impl Swaps {
    pub fn new(plan: &Plan) -> Self {
        let scripted = plan.swaps.steps(plan.mission.plant.ts).into();
        Self {
            scripted,
            requested: VecDeque::new(),
            current: None,
            shadow_cycles: plan.swaps.shadow_cycles,
            records: Vec::new(),
        }
    }

    pub fn records(&self) -> &[SwapRecord] {
        &self.records
    }

    /// Queues a swap to `kind`; returns its index in [`Swaps::records`].
    pub fn request(&mut self, kind: ObserverKind, fault: Option<String>) -> usize {
        let record = self.record(kind, "queued");
        self.requested.push_back(Request { record, kind, fault });
        record
    }

    /// Follows the swap under way, or starts the next one that is due.
    pub fn poll(&mut self, plan: &Plan, children: &mut Children, watch: &Watch) {
        match self.current {
            Some((record, since)) => self.follow(plan, record, since, children, watch),
            None => self.start_due(plan, children, watch),
        }
    }

    fn start_due(&mut self, plan: &Plan, children: &mut Children, watch: &Watch) {
        if !children.swap_settled() {
            return; // the last swap's old observer is still on its way out
        }
        let (generation, _, _) = children.observer();
        if let Some(request) = self.requested.pop_front() {
            return self.begin(plan, children, request, None);
        }
        let Some(&(k, kind)) = self.scripted.front() else { return };
        let Some(cycle) = watch.cycle.filter(|c| c + 1 >= k) else { return };
        // Lockstep: the simulator waits before cycle k, so the estimate of cycle k − 1 and its
        // measurement are the newest; resuming from exactly them makes the swap reproducible.
        let pair = watch.pair(generation, k - 1);
        if plan.mode == ClockMode::Lockstep && cycle + 1 == k && pair.is_none() {
            return; // the estimate of cycle k − 1 is still on its way
        }
        self.scripted.pop_front();
        let record = self.record(kind, "queued");
        let pair = pair.filter(|_| plan.mode == ClockMode::Lockstep);
        self.begin(plan, children, Request { record, kind, fault: None }, pair);
    }

    /// Starts the new observer of `request`, from `pair` (lockstep) or the live estimates.
    fn begin(&mut self, plan: &Plan, children: &mut Children, request: Request, pair: Option<(Estimate, Measurement)>) {
        let Request { record, kind, fault } = request;
        let (_, _, running) = children.observer();
        if !running {
            return self.abandon(record, children, plan, "the observer in charge is not running".to_owned());
        }
        let file = match pair.map(|(e, m)| save_resume(plan, &e, Some(&m))).transpose() {
            Ok(file) => file,
            Err(e) => return self.abandon(record, children, plan, format!("saving the estimate to resume from: {e}")),
        };
        let shadow =
            Shadow { shadow_cycles: self.shadow_cycles, resume_file: file.as_deref(), fault: fault.as_deref() };
        match children.begin_swap(plan, kind, &shadow) {
            Ok(generation) => {
                let r = &mut self.records[record];
                (r.state, r.generation) = ("shadow".to_owned(), Some(generation));
                r.detail = format!("generation {generation} started, in shadow for {} cycles", self.shadow_cycles);
                eprintln!("eddy up: swapping the observer to {kind}: {}", r.detail);
                self.current = Some((record, Instant::now()));
            }
            Err(e) => self.abandon(record, children, plan, format!("{e:#}")),
        }
    }

    fn follow(&mut self, plan: &Plan, record: usize, since: Instant, children: &mut Children, watch: &Watch) {
        let generation = self.records[record].generation.expect("a started swap has its generation");
        if let Some((_, at)) = watch.announced.filter(|(g, _)| *g == generation) {
            self.records[record].takeover_cycle = Some(at);
        }
        let (old, _, running) = children.observer();
        let why = if watch.newest_generation >= generation {
            children.hand_over();
            let r = &mut self.records[record];
            r.state = "took over".to_owned();
            let at = r.takeover_cycle.map_or_else(String::new, |c| format!(" at cycle {c}"));
            r.detail =
                format!("generation {generation} took over{at}; the old observer (generation {old}) was told to exit");
            eprintln!("eddy up: swap to {}: {}", r.kind, r.detail);
            self.current = None;
            return;
        } else if !running {
            "the observer in charge died during the shadow".to_owned()
        } else if let Some(status) = children.incoming_exit() {
            let invalid = if watch.abandoned == Some(generation) { " (its shadow output was invalid)" } else { "" };
            format!("the new observer {status} before taking over{invalid}")
        } else if since.elapsed() > PATIENCE {
            format!("the new observer did not take over within {} s", PATIENCE.as_secs())
        } else {
            return;
        };
        self.current = None;
        self.abandon(record, children, plan, why);
    }

    /// Abandons the swap of `record` for the reason `why`; the observer in charge stays.
    fn abandon(&mut self, record: usize, children: &mut Children, plan: &Plan, why: String) {
        children.abandon_swap();
        let (old, kind, _) = children.observer();
        let kind = kind.unwrap_or(plan.mission.controller.observer());
        let r = &mut self.records[record];
        (r.state, r.detail) = ("abandoned".to_owned(), format!("{why}; {kind} (generation {old}) stays in charge"));
        eprintln!("eddy up: swap to {} abandoned: {}", r.kind, r.detail);
    }

    fn record(&mut self, kind: ObserverKind, state: &str) -> usize {
        self.records.push(SwapRecord {
            kind: kind.to_string(),
            state: state.to_owned(),
            generation: None,
            takeover_cycle: None,
            detail: String::new(),
        });
        self.records.len() - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A NaN estimate is counted and never becomes the state a restarted observer resumes from.
    #[test]
    fn a_malformed_estimate_is_counted_and_not_kept() {
        let mut watch = Watch::default();
        let mut good = Estimate::default();
        good.header.seq = 5;
        watch.estimate(&good);
        let mut bad = good;
        bad.header.seq = 6;
        bad.z3[1] = f64::NAN;
        watch.estimate(&bad);
        assert_eq!(watch.malformed, 1);
        assert_eq!(watch.last.map(|e| e.header.seq), Some(5));
    }
}
