//! The simulator stage: the plant publishes a Measurement, applies the Command of the same cycle,
//! and records the period (truth beside the estimate) for `timeseries.csv` and the metrics.

use eddy_guidance::Guidance;
use eddy_model::kinematics::Attitude;
use eddy_model::{ActuatorLimits, Actuators};
use eddy_shared_types::validate::{FIN_MAX_RAD, THRUST_MAX_N};
use eddy_shared_types::{Command, Header, Measurement};
use eddy_simulator::suite::SensedTruth;
use eddy_simulator::{SensorSuite, Simulator, Truth};
use nalgebra::Vector2;

use crate::metrics::{MetricSample, Metrics, MetricsSummary, NavigationErrors};
use crate::navigation::Navigator;
use crate::steady::SteadySample;
use crate::telemetry::TelemetryRow;

// The plant's actuator ranges are the bounds every command sample is screened with: one set of
// numbers, held together here where both crates meet (docs/model.md, "Actuators and thrust").
const _: () = assert!(
    ActuatorLimits::TABLE_1.thrust_max == THRUST_MAX_N && ActuatorLimits::TABLE_1.fin_max == FIN_MAX_RAD,
    "eddy_model's Table 1 ranges and eddy_shared_types' command bounds differ"
);

/// The simulated vehicle and its recorder.
pub struct SimulatorStage {
    sim: Simulator,
    /// A guidance of its own, fed the same measured positions as the controller's, so the
    /// recorder knows the active segment without being told.
    guidance: Guidance,
    metrics: Metrics,
    /// The navigation sensors and the filter that turns their readings into the measurement;
    /// none with ideal sensors (the state itself, with the simulator's white noise).
    navigation: Option<Navigation>,
    pending: Option<(Measurement, Truth)>,
}

/// A sensor suite, its navigation filter and the filter's errors.
pub struct Navigation {
    suite: SensorSuite,
    navigator: Navigator,
    errors: NavigationErrors,
}

impl Navigation {
    pub fn new(suite: SensorSuite, navigator: Navigator) -> Self {
        Self { suite, navigator, errors: NavigationErrors::default() }
    }
}

impl SimulatorStage {
    /// With `navigation`, the measurement is its filter's solution from the suite's readings;
    /// without, the simulator's (ideal, or white noise on every value).
    pub fn new(sim: Simulator, guidance: Guidance, metrics: Metrics, navigation: Option<Navigation>) -> Self {
        Self { sim, guidance, metrics, navigation, pending: None }
    }

    pub fn step_count(&self) -> u64 {
        self.sim.plant().step_count()
    }

    /// True once the vehicle has passed the last waypoint.
    pub fn complete(&self) -> bool {
        self.guidance.complete()
    }

    pub fn metrics(&self) -> MetricsSummary {
        let navigation =
            self.navigation.as_ref().map(|n| n.errors.summary(n.navigator.invalid_readings(), n.suite.dropouts()));
        MetricsSummary { navigation, ..self.metrics.summary() }
    }

    /// The measurement of cycle k = the step count (draws the sensor noise once per cycle).
    pub fn measure(&mut self) -> Measurement {
        let seq = self.step_count();
        let header = |t| Header { seq, sim_time_s: t, ..Header::default() };
        let truth = self.sim.truth();
        let sample = match self.navigation.as_mut() {
            None => {
                let m = self.sim.measure();
                Measurement {
                    header: header(m.t),
                    eta: m.eta.into(),
                    nu: m.nu.into(),
                    nu_r: m.nu_r.into(),
                    actuators: m.actuators.to_array(),
                    fresh: Measurement::ALL_SENSORS,
                    ..Measurement::default()
                }
            }
            Some(n) => {
                let (t, actuators) = (self.sim.plant().time(), self.sim.plant().actuators());
                let readings = n.suite.sample(&SensedTruth { t, state: &truth.state, current: &truth.current });
                let m = n.navigator.update(t, &readings, actuators);
                n.errors.push(&truth.state.eta.into(), &m.eta);
                Measurement { header: header(t), actuators: actuators.to_array(), ..m }
            }
        };
        self.pending = Some((sample, truth));
        sample
    }

    /// Applies `command` (the command of the cycle last measured) for one period and returns the
    /// period's telemetry. `flags` marks failsafe or fallback periods.
    pub fn apply(&mut self, command: &Command, flags: u32) -> TelemetryRow {
        let (m, truth) = self.pending.take().expect("apply follows measure");
        let here = self.guidance.update(&Vector2::new(m.eta[0], m.eta[1]));
        let true_pos = Vector2::new(truth.state.eta[0], truth.state.eta[1]);
        let path = self.guidance.path().locate(here.segment, &true_pos);
        let act = Actuators::from_array(m.actuators);
        self.metrics.push(&MetricSample {
            cross_track: path.cross_track,
            depth_error: truth.state.eta[2] - self.guidance.path().depth,
            surge_relative: truth.state.nu[0] - truth.current_surge,
            steady: SteadySample {
                t: m.header.sim_time_s,
                segment: path.segment,
                psi: truth.state.eta[5],
                theta: truth.state.eta[4],
                psi_crab: crab_heading(path.course, &truth),
                delta_s: act.delta_s,
                delta_r: act.delta_r,
                thrust: act.thrust,
            },
        });
        self.sim.step(Actuators::from_array(command.u_c));
        let totals = self.metrics.summary();
        TelemetryRow {
            t: m.header.sim_time_s,
            eta: truth.state.eta.into(),
            nu: truth.state.nu.into(),
            thrust: act.thrust,
            delta_s: act.delta_s,
            delta_r: act.delta_r,
            cross_track: path.cross_track,
            segment: path.segment,
            d_true: truth.d.into(),
            d_hat: command.d_hat_used,
            q_v: command.q_v,
            r_weight: command.r_weight,
            command: command.u_c,
            mpc_status: command.status,
            sqp_iterations: command.sqp_iterations,
            flags,
            generation: command.header.generation,
            e_total: totals.e_total_j,
            e_steer: totals.e_steer_rad2s,
        }
    }
}

/// The simulator owns the clock and the results: it is never restarted, so it has no snapshot.
/// Its input is the cycle's command with the period's telemetry flags (after [`SimulatorStage::measure`]).
impl super::Stage for SimulatorStage {
    type Input = (Command, u32);
    type Output = TelemetryRow;
    type Snapshot = ();
    type Error = std::convert::Infallible;

    fn process(&mut self, (command, flags): &(Command, u32)) -> TelemetryRow {
        self.apply(command, *flags)
    }

    fn snapshot(&self) -> Option<()> {
        None
    }

    fn restore(&mut self, (): &()) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// The heading that holds a leg of `course` in the current at the vehicle, at the vehicle's
/// horizontal speed through the water.
fn crab_heading(course: f64, truth: &Truth) -> f64 {
    let ground = Attitude::of(&truth.state.eta).rotation() * truth.state.nu.fixed_rows::<3>(0);
    let water = Vector2::new(truth.current[0], truth.current[1]);
    let speed = (ground.xy() - water).norm();
    eddy_guidance::crab(course, speed, &water).heading
}
