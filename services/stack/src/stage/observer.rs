//! The observer stage: Measurement → Estimate.

use eddy_model::Actuators;
use eddy_observer::{EsoState, NominalModel, Observer, ObserverConfig, ObserverError, ObserverInput, ObserverKind};
use eddy_shared_types::{self as st, Estimate, Header, Measurement};
use nalgebra::Vector6;

/// An observer of one generation with the last estimate it published.
pub struct ObserverStage {
    observer: Observer,
    generation: u32,
    last: Option<Estimate>,
    /// In a swap: the cycle this generation takes over at; its estimates of earlier cycles are
    /// flagged [`Estimate::SHADOW`]. 0 for an observer in charge from the start.
    takeover: u64,
}

impl ObserverStage {
    /// A fresh observer of `config.kind`, publishing as `generation`.
    pub fn new(config: ObserverConfig, generation: u32) -> Result<Self, ObserverError> {
        let observer = Observer::new(config, NominalModel::default())?;
        Ok(Self { observer, generation, last: None, takeover: 0 })
    }

    /// An observer of `config.kind` that takes over from `previous` (another observer's latest
    /// estimate) at the measurement `at`: the bumpless hand-over.
    pub fn resume(
        config: ObserverConfig,
        generation: u32,
        previous: &Estimate,
        at: &Measurement,
    ) -> Result<Self, ObserverError> {
        let state =
            EsoState { z1: Vector6::from(previous.z1), z2: Vector6::from(previous.z2), z3: Vector6::from(previous.z3) };
        let filter = Vector6::from(previous.d_hat_filter);
        let observer = Observer::resume(config, NominalModel::default(), state, filter, &input(at))?;
        Ok(Self { observer, generation, last: Some(*previous), takeover: 0 })
    }

    /// The make-before-break swap: an observer that resumes from `previous` at `at` as
    /// [`ObserverStage::resume`] does, runs in shadow for `shadow_cycles` cycles (its
    /// estimates flagged [`Estimate::SHADOW`]), and is in charge from cycle
    /// `at.seq + 1 + shadow_cycles` on, after [`ObserverStage::realign`].
    pub fn shadow(
        config: ObserverConfig,
        generation: u32,
        previous: &Estimate,
        at: &Measurement,
        shadow_cycles: u64,
    ) -> Result<Self, ObserverError> {
        let stage = Self::resume(config, generation, previous, at)?;
        Ok(Self { takeover: at.header.seq + 1 + shadow_cycles, ..stage })
    }

    /// Re-aligns a shadow, at the cycle it takes over, with the observer in charge: it
    /// continues from that observer's estimate `previous` of the cycle before, at its
    /// measurement `at`, so d̂ goes on from where the MPC's last one was (the shadow cycles
    /// proved that this observer runs; its own state may have drifted from the other's).
    pub fn realign(&mut self, previous: &Estimate, at: &Measurement) -> Result<(), ObserverError> {
        let stage = Self::resume(self.observer.config().clone(), self.generation, previous, at)?;
        *self = Self { takeover: self.takeover, ..stage };
        Ok(())
    }

    /// The cycle this observer takes over at; none for one in charge from its start.
    pub fn takeover(&self) -> Option<u64> {
        (self.takeover > 0).then_some(self.takeover)
    }

    /// The shadow's announcement, published once before its first estimate: the state it
    /// resumed from, under its generation, with `header.seq` the cycle it takes over at.
    pub fn announcement(&self) -> Option<Estimate> {
        let previous = self.last.filter(|_| self.takeover > 0)?;
        let header = Header { seq: self.takeover, generation: self.generation, ..previous.header };
        let kind = kind_code(self.observer.config().kind);
        Some(Estimate { header, kind, flags: Estimate::SHADOW | Estimate::TAKEOVER, ..previous })
    }

    pub fn generation(&self) -> u32 {
        self.generation
    }

    pub fn kind(&self) -> ObserverKind {
        self.observer.config().kind
    }

    pub fn rejected(&self) -> u64 {
        self.observer.rejected()
    }

    /// The estimate for measurement `m`. A rejected measurement (NaN, Inf) leaves the observer
    /// untouched and republishes the last good estimate under the new sequence number; the
    /// rejection is counted in `rejected_inputs`.
    pub fn process(&mut self, m: &Measurement) -> Estimate {
        let header = Header {
            seq: m.header.seq,
            sim_time_s: m.header.sim_time_s,
            stamps: m.header.stamps,
            generation: self.generation,
            ..Header::default()
        };
        let flags = if m.header.seq < self.takeover { Estimate::SHADOW } else { 0 };
        let estimate = match self.observer.update(&input(m)) {
            Ok(out) => Estimate {
                header,
                kind: kind_code(self.observer.config().kind),
                flags,
                z1: out.state.z1.into(),
                z2: out.state.z2.into(),
                z3: out.state.z3.into(),
                d_hat: out.d_hat.into(),
                d_hat_filter: out.d_hat_filter.into(),
                rejected_inputs: self.observer.rejected(),
            },
            Err(_) => Estimate {
                header,
                flags,
                rejected_inputs: self.observer.rejected(),
                ..self.last.unwrap_or_else(|| passthrough(m, self.observer.config().kind))
            },
        };
        self.last = Some(estimate);
        estimate
    }
}

fn input(m: &Measurement) -> ObserverInput {
    ObserverInput { eta: Vector6::from(m.eta), nu: Vector6::from(m.nu), actuators: Actuators::from_array(m.actuators) }
}

fn kind_code(kind: ObserverKind) -> u32 {
    (match kind {
        ObserverKind::None => st::ObserverKind::None,
        ObserverKind::Leso => st::ObserverKind::Leso,
        ObserverKind::Fteso => st::ObserverKind::Fteso,
    }) as u32
}

/// Before any good measurement: the measured pose, zero velocity and no disturbance.
fn passthrough(m: &Measurement, kind: ObserverKind) -> Estimate {
    let finite = |a: [f64; 6]| a.map(|v| if v.is_finite() { v } else { 0.0 });
    Estimate { kind: kind_code(kind), z1: finite(m.eta), ..Estimate::default() }
}
