//! The closed loop in one process, deterministic: simulator → observer → guidance and MPC →
//! simulator, once per control period, through the same stage functions and samples as the
//! service processes.

use eddy_mpc::guidance::{Guidance, GuidanceError, Path};
use eddy_mpc::{Mpc, MpcConfig, PhaseTimes};
use eddy_observer::{NominalModel, ObserverConfig};
use eddy_simulator::{
    ConstantCurrent, CurrentField, NoCurrent, Plant, PlantConfig, Remus100, Remus100Params, Sensor,
    SensorNoise, Simulator, State, Vortex,
};
use nalgebra::Vector6;

use crate::controller::ControllerKind;
use crate::metrics::{Metrics, MetricsSummary};
use crate::scenario::{CurrentSpec, Scenario};
use crate::stage::{ControllerStage, ObserverStage, SimulatorStage};
use crate::telemetry::TelemetryRow;

/// Nominal guidance speed (m/s). The propeller's roll torque caps level flight near 2.6 m/s
/// through the water at Table 2's 15° roll limit; 2.2 m/s leaves the MPC room to speed up
/// against a head current without running into that limit.
pub const DEFAULT_SPEED: f64 = 2.2;

/// Everything a mission needs, with the scenario's overrides applied.
#[derive(Clone, Debug)]
pub struct MissionConfig {
    pub scenario: Scenario,
    pub controller: ControllerKind,
    pub plant: PlantConfig,
    pub observer: ObserverConfig,
    pub mpc: MpcConfig,
    /// Nominal guidance speed U (m/s).
    pub speed: f64,
}

impl MissionConfig {
    pub fn new(scenario: Scenario, controller: ControllerKind) -> Self {
        let o = &scenario.controller;
        let mut observer = ObserverConfig { kind: controller.observer(), ..Default::default() };
        if let Some(w0) = o.omega0 {
            observer.beta = ObserverConfig::from_bandwidth(w0).beta;
        }
        let mut mpc = MpcConfig::default();
        mpc.n_p = o.n_p.unwrap_or(mpc.n_p);
        mpc.n_c = o.n_c.unwrap_or(mpc.n_c);
        let speed = o.speed_m_s.unwrap_or(DEFAULT_SPEED);
        Self { scenario, controller, plant: PlantConfig::default(), observer, mpc, speed }
    }

    /// Number of control periods the duration allows.
    pub fn max_steps(&self) -> u64 {
        (self.scenario.duration_s / self.plant.ts).round() as u64
    }

    /// The guidance of the scenario's path.
    pub fn guidance(&self) -> Result<Guidance, GuidanceError> {
        let s = &self.scenario;
        let waypoints: Vec<_> = s.waypoints_en.iter().map(|p| (p[0], p[1])).collect();
        Ok(Guidance::new(Path::from_east_north(&waypoints, s.depth_m)?, self.speed))
    }

    /// The simulator stage: true plant, sensor, field, and its recorder.
    pub fn simulator_stage(&self) -> Result<SimulatorStage, MissionError> {
        let s = &self.scenario;
        let start = State { eta: Vector6::from(s.start_eta), nu: Vector6::zeros() };
        let plant = Plant::new(Remus100Params::default(), self.plant.clone(), start);
        let noise = SensorNoise { sigma_eta: s.noise.sigma_eta, sigma_nu: s.noise.sigma_nu, seed: s.noise.seed };
        let nominal = NominalModel::default().model().clone();
        let sim = Simulator::new(plant, Sensor::new(noise), current_field(&s.current), nominal);
        Ok(SimulatorStage::new(sim, self.guidance()?, Metrics::new(s.energy, self.plant.ts)))
    }

    /// The observer stage of generation `generation`.
    pub fn observer_stage(&self, generation: u32) -> Result<ObserverStage, MissionError> {
        ObserverStage::new(self.observer.clone(), generation).map_err(|e| MissionError::Observer(e.to_string()))
    }

    /// The controller stage: guidance and MPC on the nominal model.
    pub fn controller_stage(&self) -> Result<ControllerStage, MissionError> {
        let nominal: Remus100 = NominalModel::default().model().clone();
        let mpc = Mpc::new(self.mpc.clone(), nominal).map_err(|e| MissionError::Mpc(e.to_string()))?;
        Ok(ControllerStage::new(self.guidance()?, mpc))
    }
}

/// The current field a scenario names.
pub fn current_field(spec: &CurrentSpec) -> Box<dyn CurrentField> {
    match *spec {
        CurrentSpec::None => Box::new(NoCurrent),
        CurrentSpec::Constant { speed_m_s, direction_deg } => {
            Box::new(ConstantCurrent { speed: speed_m_s, direction: direction_deg.to_radians() })
        }
        CurrentSpec::Vortex { north_m, east_m, radius_m, v_max_m_s } => {
            Box::new(Vortex { north: north_m, east: east_m, radius: radius_m, v_max: v_max_m_s })
        }
    }
}

/// Why a mission cannot start.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error(transparent)]
    Guidance(#[from] GuidanceError),
    #[error("observer: {0}")]
    Observer(String),
    #[error("mpc: {0}")]
    Mpc(String),
}

/// One control period: its telemetry row and the MPC's wall-clock phase times.
#[derive(Clone, Debug)]
pub struct CycleRecord {
    pub step: u64,
    pub row: TelemetryRow,
    pub times: PhaseTimes,
}

/// A closed-loop mission in one process.
pub struct Mission {
    config: MissionConfig,
    sim: SimulatorStage,
    observer: ObserverStage,
    controller: ControllerStage,
}

impl Mission {
    pub fn new(config: MissionConfig) -> Result<Self, MissionError> {
        let sim = config.simulator_stage()?;
        let observer = config.observer_stage(1)?;
        let controller = config.controller_stage()?;
        Ok(Self { config, sim, observer, controller })
    }

    pub fn config(&self) -> &MissionConfig {
        &self.config
    }

    /// True once the last waypoint is passed.
    pub fn completed(&self) -> bool {
        self.sim.complete()
    }

    /// True when the mission is over: the last waypoint passed or the time limit reached.
    pub fn finished(&self) -> bool {
        self.completed() || self.sim.step_count() >= self.config.max_steps()
    }

    pub fn max_steps(&self) -> u64 {
        self.config.max_steps()
    }

    pub fn mpc_failures(&self) -> u64 {
        self.controller.failures()
    }

    pub fn metrics(&self) -> MetricsSummary {
        self.sim.metrics()
    }

    /// Runs one control period; `None` once the mission is finished.
    pub fn step(&mut self) -> Option<CycleRecord> {
        if self.finished() {
            return None;
        }
        let step = self.sim.step_count();
        let measurement = self.sim.measure();
        let estimate = self.observer.process(&measurement);
        let decision = self.controller.process(&measurement, &estimate);
        let row = self.sim.apply(&decision.command, 0);
        Some(CycleRecord { step, row, times: decision.output.times })
    }
}
