//! The observer's side of the service loop: the measurements it is given, the predecessor's
//! estimates it resumes from (a restart) or re-aligns with (a swap's take-over), the shadow's
//! announcement and judgement.

use std::collections::VecDeque;

use eddy_runtime::service::{Screen, Service, Wake};
use eddy_runtime::Fault;
use eddy_shared_types::{monotonic_ns, Estimate, Measurement};
use eddy_stack::stage::{ObserverSnapshot, ObserverStage, Stage};
use eddy_stack::swap::shadow_fault;
use eddy_stack::MissionConfig;

use crate::InjectedFault;

/// How many recent measurements are kept to match a predecessor's estimate on `--resume`.
const RECENT: usize = 16;
/// Measurements a `--resume` waits for its predecessor's estimate and the measurement of that
/// cycle. A dead predecessor (SIGKILLed, then restarted by the supervisor) publishes nothing
/// more, and iceoryx2 keeps no sample of a dead publisher for a newcomer, so after this many
/// the observer resumes from the newest predecessor estimate it has (from `--resume-file`,
/// which the supervisor writes from the estimates it watched) at the newest measurement
/// (d̂ continues), or, with none at all, starts fresh.
const RESUME_PATIENCE: usize = 4;

/// The loop's state: the observer once started, the newest predecessor estimate and the
/// recent measurements it is matched against.
pub struct Node {
    config: MissionConfig,
    generation: u32,
    resume: bool,
    shadow_cycles: Option<u64>,
    inject: Option<InjectedFault>,
    /// The announcement of a shadow that started, still to be published.
    announcement: Option<Estimate>,
    stage: Option<ObserverStage>,
    predecessor: Option<Estimate>,
    /// The predecessor's recent estimates: a swap's shadow re-aligns with the one of the
    /// cycle before its take-over (the predecessor may have sent a newer one already).
    earlier: VecDeque<Estimate>,
    recent: VecDeque<Measurement>,
    /// Measurements drained, not yet taken.
    fresh: VecDeque<Measurement>,
    /// An estimate held back while the announcement goes first.
    held: Option<Estimate>,
    /// Refuses what must not reach the observer: invalid (`Sample::validate`: NaN, Inf, out of
    /// range, a foreign layout), of a cycle already processed (the floor) or too far ahead of
    /// it (`eddy_runtime::screen::MAX_LEAD`); it resynchronises after a jump. Published in
    /// every estimate's `rejected_inputs`, with the observer's own count.
    screen: Screen,
    /// Measurements seen while a `--resume` waited.
    waited: usize,
    /// Why the shadow's last estimate was replaced by the abandonment.
    fault: Option<String>,
}

/// The `--resume-file` at `path`: the observer stage's snapshot (a bad one is a configuration
/// error, nothing started).
pub fn read_snapshot(path: &std::path::Path) -> Result<ObserverSnapshot, Fault> {
    let bad = |e: String| Fault::Config(format!("--resume-file {}: {e}", path.display()));
    ObserverSnapshot::from_json(&std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?).map_err(bad)
}

impl Node {
    pub fn new(config: MissionConfig, args: &crate::Args, saved: Option<ObserverSnapshot>) -> Result<Self, Fault> {
        let mut node = Self {
            config,
            generation: args.generation,
            resume: args.resume,
            shadow_cycles: args.shadow_cycles,
            inject: args.inject_fault,
            announcement: None,
            stage: None,
            predecessor: None,
            earlier: VecDeque::with_capacity(RECENT),
            recent: VecDeque::with_capacity(RECENT),
            fresh: VecDeque::new(),
            held: None,
            screen: Screen::default(),
            waited: 0,
            fault: None,
        };
        if let Some(s) = saved {
            match s.measurement() {
                Some(at) => node.start_from(&s.estimate(), &at)?,
                None => node.offer_predecessor(&s.estimate()),
            }
        }
        Ok(node)
    }
}

impl Service for Node {
    type First = Measurement;
    type Second = Estimate;
    type Output = Estimate;

    fn wake(&self) -> Wake {
        Wake::First
    }

    fn first(&mut self, m: &Measurement) {
        self.fresh.push_back(*m);
    }

    /// After the measurements: an estimate of the cycle before a measurement was sent
    /// before it, so it is here for a swap's re-alignment at its take-over cycle.
    fn second(&mut self, e: &Estimate) {
        self.offer_predecessor(e);
    }

    /// The pending announcement first, then the estimate of the next measurement taken.
    fn next(&mut self) -> Result<Option<Estimate>, Fault> {
        if let Some(a) = self.announcement.take() {
            eddy_runtime::exit::say(&format!(
                "observer: generation {} in shadow, taking over at cycle {}",
                self.generation, a.header.seq
            ));
            return Ok(Some(a));
        }
        if let Some(e) = self.held.take() {
            return Ok(Some(e));
        }
        while let Some(mut m) = self.fresh.pop_front() {
            m.header.stamps.observer_received_ns = monotonic_ns();
            let Some(mut e) = self.accept(m)? else { continue };
            e.rejected_inputs += self.screen.refused();
            self.judge(&mut e);
            if self.announcement.is_some() {
                self.held = Some(e);
                return self.next();
            }
            return Ok(Some(e));
        }
        Ok(None)
    }

    /// An abandonment ends the process: the swap is abandoned.
    fn sent(&mut self, e: &Estimate) -> Result<(), Fault> {
        if e.flags & Estimate::ABANDON == 0 {
            return Ok(());
        }
        let why = self.fault.take().unwrap_or_default();
        Err(Fault::Runtime(format!("generation {} {why}; the swap is abandoned", self.generation)))
    }

    fn finish(&mut self) {
        if self.screen.refused() > 0 {
            let s = &self.screen;
            eddy_runtime::exit::say(&format!(
                "observer: {} measurements rejected ({} invalid, {} of an old cycle, {} too far ahead); {} resyncs",
                s.refused(),
                s.invalid,
                s.old,
                s.ahead,
                s.resyncs
            ));
        }
    }
}

impl Node {
    /// Keeps the newest estimate in charge of an older generation (the observer being
    /// replaced): a restart resumes from it, a swap's shadow re-aligns with it.
    fn offer_predecessor(&mut self, e: &Estimate) {
        if !(self.resume && e.in_charge() && e.header.generation < self.generation) {
            return;
        }
        if self.predecessor.is_none_or(|p| e.header.seq >= p.header.seq) {
            self.predecessor = Some(*e);
        }
        if self.earlier.len() == RECENT {
            self.earlier.pop_front();
        }
        self.earlier.push_back(*e);
    }

    /// Takes measurement `m`; returns the estimate to publish for it, if any.
    /// An invalid measurement (`Sample::validate`: NaN, Inf, out of range, a foreign layout,
    /// unknown flags; angles are continuous, see `eddy_shared_types::validate::ANGLE_RAD`)
    /// or one of an old cycle is counted and dropped before it reaches the observer, which
    /// keeps its last good state; the cycle's real measurement is still to come.
    fn accept(&mut self, m: Measurement) -> Result<Option<Estimate>, Fault> {
        if !self.screen.pass(&m) {
            return Ok(None); // garbage, or a repeated or old cycle: never processed twice
        }
        if self.recent.len() == RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(m);
        if self.stage.is_none() && !self.start()? {
            return Ok(None);
        }
        let stage = self.stage.as_mut().expect("started");
        if self.screen.floor().is_some_and(|s| m.header.seq <= s) {
            return Ok(None); // the cycle the hand-over started from
        }
        self.screen.done(m.header.seq);
        if stage.takeover() == Some(m.header.seq) {
            self.realign(m.header.seq)?;
        }
        Ok(Some(self.stage.as_mut().expect("started").process(&m)))
    }

    /// At the take-over cycle `seq`: re-aligns the shadow with the estimate in charge of the
    /// cycle before, at its measurement; without them it takes over from its own state.
    fn realign(&mut self, seq: u64) -> Result<(), Fault> {
        let stage = self.stage.as_mut().expect("started");
        let previous = self.earlier.iter().rev().find(|p| p.header.seq + 1 == seq);
        let Some((p, at)) =
            previous.and_then(|p| self.recent.iter().find(|m| m.header.seq == p.header.seq).map(|m| (*p, *m)))
        else {
            eddy_runtime::exit::say(&format!("observer: generation {}: no estimate in charge of cycle {} to re-align with; taking over from its own state", self.generation, seq.saturating_sub(1)));
            return Ok(());
        };
        stage.restore(&ObserverSnapshot::of(&p, Some(&at))).map_err(|e| {
            Fault::Runtime(format!(
                "generation {}: re-aligning at cycle {seq}: {e}; the swap is abandoned",
                self.generation
            ))
        })
    }

    /// Starts the observer: fresh, or resumed from the predecessor at the measurement of its
    /// cycle. Returns false while a resume still waits for that pair.
    fn start(&mut self) -> Result<bool, Fault> {
        let observer = self.config.observer.clone();
        self.waited += 1;
        let patient = self.waited < RESUME_PATIENCE;
        let matched =
            self.predecessor.and_then(|p| self.recent.iter().find(|m| m.header.seq == p.header.seq).map(|m| (p, *m)));
        let stage = if let (true, Some((p, at))) = (self.resume, matched) {
            self.start_from(&p, &at)?;
            return Ok(true);
        } else if self.resume && patient {
            return Ok(false);
        } else if self.shadow_cycles.is_some() {
            return Err(Fault::Runtime(format!("generation {}: no estimate of the observer in charge with its measurement to resume from; the swap is abandoned", self.generation)));
        } else if let (true, Some(p), Some(at)) = (self.resume, self.predecessor, self.recent.back().copied()) {
            // The predecessor's cycle is out of reach: continue its state from the newest cycle.
            eddy_runtime::exit::say(&format!(
                "observer: resuming generation {}'s estimate of cycle {} at cycle {}",
                p.header.generation, p.header.seq, at.header.seq
            ));
            if let Some(before) = at.header.seq.checked_sub(1) {
                self.screen.done(before);
            }
            ObserverStage::resume(observer, self.generation, &p, &at)
        } else {
            if self.resume {
                eddy_runtime::exit::say("observer: no estimate of an older generation to resume from; starting fresh");
            }
            ObserverStage::new(observer, self.generation)
        };
        self.stage = Some(stage.map_err(|e| Fault::Config(format!("observer: {e}")))?);
        Ok(true)
    }

    /// Resumes from the predecessor's estimate `p` at the measurement of its cycle, `at`: at
    /// once for a restart, in shadow with its announcement pending for a swap.
    fn start_from(&mut self, p: &Estimate, at: &Measurement) -> Result<(), Fault> {
        let observer = self.config.observer.clone();
        let stage = match self.shadow_cycles {
            Some(n) => ObserverStage::shadow(observer, self.generation, p, at, n),
            None => ObserverStage::resume(observer, self.generation, p, at),
        };
        let stage = stage.map_err(|e| Fault::Config(format!("observer: {e}")))?;
        self.announcement = stage.announcement();
        self.screen.done(at.header.seq);
        self.stage = Some(stage);
        Ok(())
    }

    /// Judges a shadow estimate (after the fault `--inject-fault shadow` puts in): an invalid
    /// one is replaced by the abandonment, and the reason kept for [`Service::sent`].
    fn judge(&mut self, e: &mut Estimate) {
        if e.in_charge() {
            return;
        }
        if self.inject == Some(InjectedFault::Shadow) {
            e.d_hat = [f64::NAN; 6];
        }
        let Some(why) = shadow_fault(e) else { return };
        *e = Estimate {
            header: e.header,
            kind: e.kind,
            flags: Estimate::SHADOW | Estimate::ABANDON,
            ..Estimate::default()
        };
        self.fault = Some(why);
    }
}
