//! The closed loop in one process, deterministic: simulator → observer → guidance and MPC →
//! simulator, once per control period, through the same stage functions and samples as the
//! service processes.

use eddy_guidance::{Guidance, GuidanceError, Path};
use eddy_model::{Remus100, Remus100Params, State};
use eddy_mpc::{CurrentEstimation, CurrentEstimator, FalFeedback, Mpc, MpcConfig, ObserverResponse, PhaseTimes, Work};
use eddy_observer::{NominalModel, ObserverConfig, ObserverKind};
use eddy_shared_types::{Command, Estimate, Measurement};
use eddy_simulator::{
    ConstantCurrent, CurrentField, NoCurrent, Plant, PlantConfig, Sensor, SensorNoise, SensorSuite, Simulator, Vortex,
};
use nalgebra::Vector6;

use crate::controller::ControllerKind;
use crate::metrics::{Metrics, MetricsSummary};
use crate::navigation::Navigator;
use crate::scenario::{CurrentSpec, Scenario};
use crate::stage::controller::VelocitySource;
use crate::stage::simulator::Navigation;
use crate::stage::{ControllerStage, ObserverStage, SimulatorStage};
use crate::swap::{Observers, SwapEvent, SwapPlan};
use crate::telemetry::TelemetryRow;

/// Nominal guidance speed (m/s) through the water. The propeller's roll torque caps level flight
/// near 2.6 m/s at Table 2's 15° roll limit (trim roll 15.2° at 2.6 m/s, 14.6° at 2.55), and the
/// 2 m/s current toward 120° needs about that to finish in time (`docs/departures.md`, 6.1).
pub const DEFAULT_SPEED: f64 = 2.6;

/// Everything a mission needs: the scenario's settings, wired to the controller (the
/// observer's kind) and the plant (the control period of the observer and the MPC).
#[derive(Clone, Debug)]
pub struct MissionConfig {
    pub scenario: Scenario,
    pub controller: ControllerKind,
    pub plant: PlantConfig,
    pub observer: ObserverConfig,
    pub mpc: MpcConfig,
    /// Nominal guidance speed U (m/s).
    pub speed: f64,
    /// The ν of the MPC's state x̂. Default: measured, through the water for `mpc`
    /// ([`VelocitySource::of`]); the paper's: the observer's ν̂.
    pub velocity: VelocitySource,
}

impl MissionConfig {
    pub fn new(scenario: Scenario, controller: ControllerKind) -> Self {
        let plant = PlantConfig::default().with_dynamics(&scenario.actuators);
        let observer = ObserverConfig { kind: controller.observer(), ts: plant.ts, ..scenario.observer.clone() };
        let current = CurrentEstimation { response: observer_response(&observer), ..scenario.estimator.clone() };
        let mpc = MpcConfig { ts: plant.ts, current, ..scenario.mpc.clone() };
        let speed = scenario.controller.speed_m_s;
        let velocity = scenario.controller.velocity.unwrap_or(VelocitySource::of(controller));
        Self { scenario, controller, plant, observer, mpc, speed, velocity }
    }

    /// Number of control periods the duration allows.
    pub fn max_steps(&self) -> u64 {
        (self.scenario.duration_s / self.plant.ts).round() as u64
    }

    /// The guidance of the scenario's path.
    pub fn guidance(&self) -> Result<Guidance, GuidanceError> {
        let s = &self.scenario;
        let waypoints: Vec<_> = s.waypoints_en.iter().map(|p| (p[0], p[1])).collect();
        let params = NominalModel::default().model().params().clone();
        let guidance = Guidance::new(Path::from_east_north(&waypoints, s.depth_m)?, self.speed, &params);
        Ok(guidance.with_turns(s.controller.turns).with_heading_ramp(s.controller.heading_ramp_deg_s.to_radians()))
    }

    /// The simulator stage: true plant (the nominal parameters as `[plant]` scales them, the
    /// actuators of `[actuators]`), sensors (with a suite: its navigation filter), field, and
    /// its recorder.
    pub fn simulator_stage(&self) -> Result<SimulatorStage, MissionError> {
        let s = &self.scenario;
        let start = State { eta: Vector6::from(s.start_eta), nu: Vector6::zeros() };
        let plant = Plant::new(s.plant.apply(&Remus100Params::default()), self.plant.clone(), start);
        let noise = SensorNoise { sigma_eta: s.noise.sigma_eta, sigma_nu: s.noise.sigma_nu, seed: s.noise.seed };
        let nominal = NominalModel::default().model().clone();
        let navigation = (!s.sensors.is_ideal()).then(|| {
            let suite = SensorSuite::new(s.sensors.suite(), s.sensors.seed);
            let max_latency = suite.spec().max_latency();
            let navigator =
                Navigator::new(s.navigation.clone(), nominal.clone(), self.plant.ts, &start.eta, max_latency);
            Navigation::new(suite, navigator)
        });
        let sim = Simulator::new(plant, Sensor::new(noise), current_field(&s.current), nominal);
        Ok(SimulatorStage::new(sim, self.guidance()?, Metrics::new(s.energy, self.plant.ts), navigation))
    }

    /// The observer stage of generation `generation`.
    pub fn observer_stage(&self, generation: u32) -> Result<ObserverStage, MissionError> {
        ObserverStage::new(self.observer.clone(), generation).map_err(|e| MissionError::Observer(e.to_string()))
    }

    /// The controller stage: guidance, current estimator and MPC on the nominal model.
    pub fn controller_stage(&self) -> Result<ControllerStage, MissionError> {
        let nominal: Remus100 = NominalModel::default().model().clone();
        let current = CurrentEstimator::new(nominal.clone(), self.mpc.current.clone(), self.mpc.ts);
        let mpc = Mpc::new(self.mpc.clone(), nominal).map_err(|e| MissionError::Mpc(e.to_string()))?;
        Ok(ControllerStage::new(self.guidance()?, current, mpc, self.velocity))
    }
}

/// How the observer's d̂ follows the true d, for the current estimator: the LESO's gains and its
/// low-pass; for the FTESO its gains, fal's exponents and zone (the estimator runs a replica of
/// its nonlinear error dynamics), its small-error gains ([`ObserverConfig::linear_gains`]) when
/// δ = 0; none without observer.
pub fn observer_response(o: &ObserverConfig) -> Option<ObserverResponse> {
    let gains = o.linear_gains()?;
    let fal = (o.kind == ObserverKind::Fteso && o.delta > 0.0).then(|| FalFeedback {
        alpha: o.exponents.values(),
        delta: o.delta,
        substeps: o.substeps,
    });
    let gains = if fal.is_some() { o.beta } else { gains };
    Some(ObserverResponse { gains, lowpass: o.d_hat_lowpass_tau, fal })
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

/// One control period: its samples (as the stack's processes would exchange them), its
/// telemetry row, the MPC's wall-clock phase times and its work.
#[derive(Clone, Debug)]
pub struct CycleRecord {
    pub step: u64,
    pub measurement: Measurement,
    /// The estimate in charge.
    pub estimate: Estimate,
    pub command: Command,
    pub row: TelemetryRow,
    pub times: PhaseTimes,
    pub work: Work,
}

/// A closed-loop mission in one process.
pub struct Mission {
    config: MissionConfig,
    sim: SimulatorStage,
    observers: Observers,
    controller: ControllerStage,
}

impl Mission {
    pub fn new(config: MissionConfig) -> Result<Self, MissionError> {
        let sim = config.simulator_stage()?;
        let observers = Observers::new(config.observer.clone(), config.observer_stage(1)?);
        let controller = config.controller_stage()?;
        Ok(Self { config, sim, observers, controller })
    }

    /// Swaps the observer as `plan` says, with the stack's hand-over (see [`crate::swap`]).
    pub fn schedule_swaps(&mut self, plan: &SwapPlan) {
        self.observers.schedule(plan, self.config.plant.ts);
    }

    /// What the swaps so far came to.
    pub fn swap_events(&self) -> &[SwapEvent] {
        self.observers.events()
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

    /// MPC cycles restarted from holding the actuators ([`eddy_mpc::Mpc::cold_starts`]).
    pub fn mpc_cold_starts(&self) -> u64 {
        self.controller.cold_starts()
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
        let estimate = self.observers.process(&measurement);
        let decision = self.controller.process(&measurement, &estimate);
        let row = self.sim.apply(&decision.command, 0);
        let (times, work) = (decision.output.times, decision.output.work);
        Some(CycleRecord { step, measurement, estimate, command: decision.command, row, times, work })
    }
}
