//! The observer stage: Measurement → Estimate.

use eddy_observer::{EsoState, NominalModel, Observer, ObserverConfig, ObserverError, ObserverInput, ObserverKind};
use eddy_shared_types::{self as st, Estimate, Header, Measurement};
use eddy_simulator::Actuators;
use nalgebra::Vector6;

/// An observer of one generation with the last estimate it published.
pub struct ObserverStage {
    observer: Observer,
    generation: u32,
    last: Option<Estimate>,
}

impl ObserverStage {
    /// A fresh observer of `config.kind`, publishing as `generation`.
    pub fn new(config: ObserverConfig, generation: u32) -> Result<Self, ObserverError> {
        let observer = Observer::new(config, NominalModel::default())?;
        Ok(Self { observer, generation, last: None })
    }

    /// An observer of `config.kind` that takes over from `previous` (another observer's latest
    /// estimate) at the measurement `at`: the bumpless hand-over.
    pub fn resume(config: ObserverConfig, generation: u32, previous: &Estimate, at: &Measurement) -> Result<Self, ObserverError> {
        let state = EsoState {
            z1: Vector6::from(previous.z1),
            z2: Vector6::from(previous.z2),
            z3: Vector6::from(previous.z3),
        };
        let filter = Vector6::from(previous.d_hat_filter);
        let observer = Observer::resume(config, NominalModel::default(), state, filter, &input(at))?;
        Ok(Self { observer, generation, last: Some(*previous) })
    }

    pub fn generation(&self) -> u32 {
        self.generation
    }

    pub fn rejected(&self) -> u64 {
        self.observer.rejected()
    }

    /// The estimate for measurement `m`. A rejected measurement (NaN, Inf) leaves the observer
    /// untouched and republishes the last good estimate under the new sequence number; the
    /// rejection is counted in `rejected_inputs`.
    pub fn process(&mut self, m: &Measurement) -> Estimate {
        let header = Header { seq: m.header.seq, sim_time_s: m.header.sim_time_s, stamps: m.header.stamps, generation: self.generation, ..Header::default() };
        let estimate = match self.observer.update(&input(m)) {
            Ok(out) => Estimate {
                header,
                kind: kind_code(self.observer.config().kind),
                flags: 0,
                z1: out.state.z1.into(),
                z2: out.state.z2.into(),
                z3: out.state.z3.into(),
                d_hat: out.d_hat.into(),
                d_hat_filter: out.d_hat_filter.into(),
                rejected_inputs: self.observer.rejected(),
            },
            Err(_) => Estimate { header, rejected_inputs: self.observer.rejected(), ..self.last.unwrap_or_else(|| passthrough(m, self.observer.config().kind)) },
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
