//! Swapping the observer while the vehicle flies, make-before-break: at the swap cycle k a new
//! observer of the next generation resumes from the estimate of cycle k − 1 (its full z1, z2,
//! z3 state) at that cycle's measurement, runs in shadow for `shadow_cycles` cycles beside the
//! one in charge, and takes over at cycle X = k + `shadow_cycles`, re-aligned first with the
//! old one's estimate of cycle X − 1 so that d̂ continues; the old one is dropped then. A
//! shadow estimate that is not finite abandons the swap and the old observer stays.
//!
//! The stack does the same with processes (`eddy up --swap-at`, `eddy swap-observer`): the
//! observer node runs the shadow through [`ObserverStage::shadow`] and judges it with
//! [`shadow_fault`], so in lockstep both fly the same samples to the bit.

use std::collections::VecDeque;
use std::fmt;
use std::str::FromStr;

use eddy_observer::ObserverConfig;
pub use eddy_observer::ObserverKind;
use eddy_shared_types::{Estimate, Measurement};
use serde::{Deserialize, Deserializer};

use crate::stage::{ObserverStage, Stage};

/// Shadow cycles of a swap unless configured otherwise.
pub const DEFAULT_SHADOW_CYCLES: u64 = 10;
/// At most this many shadow cycles (5 s at 50 ms).
pub const MAX_SHADOW_CYCLES: u64 = 100;
/// Cycles between the end of one swap's shadow and the next swap (1 s at 50 ms).
pub const SWAP_GAP: u64 = 20;

/// `SECONDS:KIND`: swap to an observer of `kind` at simulated time `at_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwapAt {
    pub at_s: f64,
    pub kind: ObserverKind,
}

impl SwapAt {
    /// The swap cycle k: the first cycle the new observer estimates (k ≥ 1, since it resumes
    /// from the estimate of cycle k − 1).
    pub fn step(&self, ts: f64) -> u64 {
        ((self.at_s / ts).round() as u64).max(1)
    }
}

impl FromStr for SwapAt {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (at, kind) = s.split_once(':').ok_or_else(|| format!("{s:?}: expected SECONDS:KIND, e.g. 30:leso"))?;
        let at_s: f64 = at.trim().parse().map_err(|e| format!("{s:?}: seconds {at:?}: {e}"))?;
        if !(at_s > 0.0 && at_s <= 1e6) {
            return Err(format!("{s:?}: seconds must be greater than 0 and at most 1e6"));
        }
        let kind = kind.parse().map_err(|e| format!("{s:?}: {e}"))?;
        Ok(Self { at_s, kind })
    }
}

impl fmt::Display for SwapAt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.at_s, self.kind)
    }
}

/// The scripted swaps of a mission and the shadow cycles of every swap; the `[swap]` table of
/// `eddy up`'s launch file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SwapPlan {
    /// `"SECONDS:KIND"` each in a launch file.
    #[serde(deserialize_with = "swap_list")]
    pub at: Vec<SwapAt>,
    pub shadow_cycles: u64,
}

fn swap_list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<SwapAt>, D::Error> {
    let texts = Vec::<String>::deserialize(d)?;
    texts.iter().map(|s| s.parse().map_err(serde::de::Error::custom)).collect()
}

impl Default for SwapPlan {
    fn default() -> Self {
        Self { at: Vec::new(), shadow_cycles: DEFAULT_SHADOW_CYCLES }
    }
}

impl SwapPlan {
    /// The swaps' first cycles, in order.
    pub fn steps(&self, ts: f64) -> Vec<(u64, ObserverKind)> {
        let mut steps: Vec<(u64, ObserverKind)> = self.at.iter().map(|s| (s.step(ts), s.kind)).collect();
        steps.sort_by_key(|(k, _)| *k);
        steps
    }

    /// Checks the plan: `shadow_cycles` in 1 … [`MAX_SHADOW_CYCLES`], and the swaps' cycles at
    /// least `shadow_cycles` + [`SWAP_GAP`] apart (one swap at a time, the old observer gone
    /// before the next begins).
    pub fn check(&self, ts: f64) -> Result<(), String> {
        let n = self.shadow_cycles;
        if !(1..=MAX_SHADOW_CYCLES).contains(&n) {
            return Err(format!("shadow_cycles = {n}: must be 1 … {MAX_SHADOW_CYCLES}"));
        }
        let steps = self.steps(ts);
        match steps.windows(2).find(|w| w[1].0 < w[0].0 + n + SWAP_GAP) {
            Some(w) => Err(format!(
                "the swaps at cycles {} and {} are too close: at least {} cycles ({} s) apart",
                w[0].0,
                w[1].0,
                n + SWAP_GAP,
                (n + SWAP_GAP) as f64 * ts
            )),
            None => Ok(()),
        }
    }
}

/// Why a shadow's output does not qualify it to take over: a foreign header, or a state or d̂
/// that is not finite. (Not the plausibility ranges of `Sample::validate`: an observer's
/// state may leave them while being what the observer in charge publishes too.)
pub fn shadow_fault(e: &Estimate) -> Option<String> {
    let invalid = |what: String| Some(format!("its shadow estimate of cycle {} is invalid: {what}", e.header.seq));
    if let Err(err) = e.header.validate() {
        return invalid(err.to_string());
    }
    let fields = [("z1", &e.z1), ("z2", &e.z2), ("z3", &e.z3), ("d_hat", &e.d_hat)];
    let (name, _) = fields.into_iter().find(|(_, v)| v.iter().any(|x| !x.is_finite()))?;
    invalid(format!("{name} is not finite"))
}

/// What became of one swap.
#[derive(Clone, Debug, PartialEq)]
pub enum SwapEvent {
    /// Generation `generation` took over at cycle `seq`.
    TookOver { seq: u64, generation: u32, kind: ObserverKind },
    /// The swap to `kind` that started at cycle `seq` was abandoned; the old observer stays.
    Abandoned { seq: u64, kind: ObserverKind, why: String },
}

/// The observers of an in-process mission: the one in charge, a shadow during a swap, and
/// the swaps still to come, by cycle.
pub struct Observers {
    config: ObserverConfig,
    active: ObserverStage,
    shadow: Option<ObserverStage>,
    pending: VecDeque<(u64, ObserverKind)>,
    shadow_cycles: u64,
    events: Vec<SwapEvent>,
}

impl Observers {
    /// `active` in charge; `config` is the observers' configuration but for their kind.
    pub fn new(config: ObserverConfig, active: ObserverStage) -> Self {
        Self {
            config,
            active,
            shadow: None,
            pending: VecDeque::new(),
            shadow_cycles: DEFAULT_SHADOW_CYCLES,
            events: Vec::new(),
        }
    }

    /// Swaps at the cycles of `plan` (see [`SwapAt::step`]); a swap due while another is in
    /// shadow waits for its end.
    pub fn schedule(&mut self, plan: &SwapPlan, ts: f64) {
        self.pending = plan.steps(ts).into();
        self.shadow_cycles = plan.shadow_cycles;
    }

    /// What the swaps so far came to.
    pub fn events(&self) -> &[SwapEvent] {
        &self.events
    }

    /// The estimate in charge for measurement `m`; the shadow, if any, processes it too.
    pub fn process(&mut self, m: &Measurement) -> Estimate {
        let seq = m.header.seq;
        if self.shadow.is_none() && self.pending.front().is_some_and(|(k, _)| *k <= seq) {
            let (_, kind) = self.pending.pop_front().expect("checked");
            self.begin(kind, seq);
        }
        if self.shadow.as_ref().is_some_and(|s| s.takeover() == Some(seq)) {
            self.take_over(seq);
        }
        let estimate = self.active.process(m);
        if let Some(shadow) = self.shadow.as_mut() {
            if let Some(why) = shadow_fault(&shadow.process(m)) {
                self.events.push(SwapEvent::Abandoned { seq, kind: shadow.kind(), why });
                self.shadow = None;
            }
        }
        estimate
    }

    /// The shadow, restored from the snapshot of the one in charge (its estimate of the last
    /// cycle), takes over at cycle `seq`.
    fn take_over(&mut self, seq: u64) {
        let mut shadow = self.shadow.take().expect("a shadow takes over");
        let snapshot = self.active.snapshot().expect("a shadow started from the last cycle");
        let kind = shadow.kind();
        match shadow.restore(&snapshot) {
            Ok(()) => {
                self.active = shadow;
                self.events.push(SwapEvent::TookOver { seq, generation: self.active.generation(), kind });
            }
            Err(e) => self.events.push(SwapEvent::Abandoned { seq, kind, why: e.to_string() }),
        }
    }

    /// Starts the shadow of `kind` for cycle `seq` from the snapshot of the one in charge.
    fn begin(&mut self, kind: ObserverKind, seq: u64) {
        let snapshot = self.active.snapshot();
        let pair = snapshot.as_ref().and_then(|s| Some((s.estimate(), s.measurement()?)));
        let started = pair.ok_or_else(|| "there is no estimate to resume from yet".to_owned()).and_then(|(e, m)| {
            let config = ObserverConfig { kind, ..self.config.clone() };
            ObserverStage::shadow(config, self.active.generation() + 1, &e, &m, self.shadow_cycles)
                .map_err(|e| e.to_string())
        });
        match started {
            Ok(shadow) => self.shadow = Some(shadow),
            Err(why) => self.events.push(SwapEvent::Abandoned { seq, kind, why }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measurement(k: u64) -> Measurement {
        let t = k as f64 * 0.05;
        let mut m = Measurement {
            eta: [2.0 * t, 0.3 * t, 30.0, 0.01, 0.0, 0.2 + 0.01 * t],
            nu: [2.0, 0.1, 0.0, 0.0, 0.0, 0.01],
            actuators: [20.0, 0.01, -0.02],
            ..Measurement::default()
        };
        m.header.seq = k;
        m.header.sim_time_s = t;
        m
    }

    #[test]
    fn swaps_parse_and_are_checked() {
        assert_eq!("30:leso".parse(), Ok(SwapAt { at_s: 30.0, kind: ObserverKind::Leso }));
        for bad in ["30", "x:leso", "0:leso", "30:kalman"] {
            assert!(bad.parse::<SwapAt>().is_err(), "{bad}");
        }
        let plan =
            |at: &[&str]| SwapPlan { at: at.iter().map(|s| s.parse().unwrap()).collect(), ..SwapPlan::default() };
        assert_eq!(plan(&["10:leso", "20:none"]).steps(0.05), [(200, ObserverKind::Leso), (400, ObserverKind::None)]);
        assert!(plan(&["10:leso", "11:none"]).check(0.05).unwrap_err().contains("too close"));
        assert!(SwapPlan { shadow_cycles: 0, ..SwapPlan::default() }.check(0.05).is_err());
    }

    #[test]
    fn a_swap_to_the_same_observer_continues_it_exactly() {
        let config = ObserverConfig::default();
        let mut plain = ObserverStage::new(config.clone(), 1).unwrap();
        let mut swapped = Observers::new(config.clone(), ObserverStage::new(config.clone(), 1).unwrap());
        swapped.schedule(&SwapPlan { at: vec!["1:fteso".parse().unwrap()], shadow_cycles: 5 }, 0.05);
        for k in 0..60 {
            let (a, b) = (plain.process(&measurement(k)), swapped.process(&measurement(k)));
            assert_eq!(b.header.generation, if k < 25 { 1 } else { 2 }, "cycle {k}");
            assert_eq!((a.z1, a.z2, a.z3, a.d_hat), (b.z1, b.z2, b.z3, b.d_hat), "cycle {k}");
            assert!(b.in_charge());
        }
        assert_eq!(swapped.events(), [SwapEvent::TookOver { seq: 25, generation: 2, kind: ObserverKind::Fteso }]);
    }

    #[test]
    fn a_shadow_that_is_not_finite_is_at_fault() {
        let mut e = Estimate::default();
        assert_eq!(shadow_fault(&e), None);
        e.z3[2] = f64::NAN;
        assert!(shadow_fault(&e).is_some_and(|why| why.contains("z3")));
    }
}
