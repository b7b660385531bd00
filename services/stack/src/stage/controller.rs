//! The controller stage: Measurement + Estimate → Command (guidance and the adaptive MPC).

use eddy_guidance::{Guidance, PathPosition};
use eddy_model::dynamics::body_current;
use eddy_model::kinematics::{eta_dot, nu_from_eta_dot, Attitude};
use eddy_model::{Actuators, State};
use eddy_mpc::{CurrentEstimator, Mpc, MpcInput, MpcOutput, MpcStatus, RefPoint};
use eddy_shared_types::{self as st, Command, Estimate, Header, Measurement};
use nalgebra::{Vector2, Vector3, Vector6};

use crate::controller::ControllerKind;

/// Where the velocity ν of the MPC's state x̂ comes from (a scenario's `[controller]`
/// `velocity = "water-track" | "measured" | "observer" | "through-water"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VelocitySource {
    /// The measured velocity through the water ν_r (a DVL's water track) plus the estimated
    /// current: ν = ν_r + [R(Θ)ᵀ V̂_c; 0] (the default with an observer). The prediction's
    /// hydrodynamics, which act on ν_r, start from the measured ν_r whatever V̂_c's error; only
    /// the predicted drift carries it (`docs/departures.md`, 4.1).
    WaterTrack,
    /// The measured ground velocity ν of the Measurement sample. The MPC's ν_r = ν − Rᵀ V̂_c
    /// then carries V̂_c's error, which after each turn rings in the heading. The observers'
    /// ν̂ lags by seconds when d changes fast, as it does in a current within seconds of the
    /// start at rest: ν̂ is then off by metres per second (`docs/departures.md`, 4.1).
    Measured,
    /// ν̂ = J(z1)⁻¹ z2 of the observer: x̂ = [η_meas, ν̂], the paper's Sec. 2.5.
    Observer,
    /// The measured velocity through the water ν_r, and no current (V̂_c = 0): the
    /// observer-less MPC's (the default for `mpc`). Its still-water model then predicts the
    /// vehicle's own motion right and only the drift wrong. Fed the ground velocity instead,
    /// the model reads a 2 m/s current as the vehicle's own sway and surge and does not
    /// propel (`docs/departures.md`, 4.2).
    ThroughWater,
}

impl VelocitySource {
    /// The source of `controller`'s x̂: through the water without an observer, the water track
    /// in the estimated current with one.
    pub fn of(controller: ControllerKind) -> Self {
        match controller {
            ControllerKind::Mpc => Self::ThroughWater,
            ControllerKind::LesoMpc | ControllerKind::FtesoMpc => Self::WaterTrack,
        }
    }
}

/// Guidance, current estimator and MPC with their reference buffer.
pub struct ControllerStage {
    guidance: Guidance,
    current: CurrentEstimator,
    mpc: Mpc,
    velocity: VelocitySource,
    reference: Vec<RefPoint>,
}

/// What the controller decided this period, beside the command sample.
#[derive(Clone, Copy, Debug)]
pub struct Decision {
    pub command: Command,
    pub output: MpcOutput,
    /// Where the measured vehicle stands on the active segment.
    pub here: PathPosition,
}

impl ControllerStage {
    /// `current` estimates the water's velocity for the guidance and the prediction; `velocity`
    /// picks the ν of x̂.
    pub fn new(guidance: Guidance, current: CurrentEstimator, mpc: Mpc, velocity: VelocitySource) -> Self {
        let reference = vec![RefPoint::default(); mpc.config().n_p];
        Self { guidance, current, mpc, velocity, reference }
    }

    pub fn complete(&self) -> bool {
        self.guidance.complete()
    }

    pub fn failures(&self) -> u64 {
        self.mpc.failures()
    }

    pub fn cold_starts(&self) -> u64 {
        self.mpc.cold_starts()
    }

    /// The command for measurement `m` with the estimate `e` of the same cycle: x̂ = [η_meas, ν]
    /// with ν from `velocity`, d̂ for the current estimate V̂_c, the prediction and the weights
    /// (Eqs. 13–14), and V̂_c for the guidance's crab angle and the prediction.
    pub fn process(&mut self, m: &Measurement, e: &Estimate) -> Decision {
        let eta = Vector6::from(m.eta);
        let nu = match self.velocity {
            VelocitySource::WaterTrack | VelocitySource::Measured => Vector6::from(m.nu),
            VelocitySource::Observer => nu_from_eta_dot(&Vector6::from(e.z1), &Vector6::from(e.z2)),
            VelocitySource::ThroughWater => Vector6::from(m.nu_r),
        };
        let x_hat = State { eta, nu };
        let (d_hat, actuators) = (Vector6::from(e.d_hat), Actuators::from_array(m.actuators));
        let current = match self.velocity {
            VelocitySource::ThroughWater => Vector3::zeros(),
            _ => self.current.update(&x_hat, &actuators, &d_hat),
        };
        let x_hat = match self.velocity {
            VelocitySource::WaterTrack => {
                State { eta, nu: Vector6::from(m.nu_r) + body_current(&Attitude::of(&eta), &current) }
            }
            _ => x_hat,
        };
        let here = self.guidance.update(&Vector2::new(eta[0], eta[1]));
        self.guidance.fill_reference(&here, eta[2], eta[5], &current, self.mpc.config().pred_dt, &mut self.reference);
        let output = self.mpc.solve(&MpcInput { x_hat, d_hat, current, actuators, reference: &self.reference });
        let t = output.times;
        let command = Command {
            header: Header {
                seq: m.header.seq,
                sim_time_s: m.header.sim_time_s,
                stamps: m.header.stamps,
                generation: e.header.generation,
                ..Header::default()
            },
            u_c: output.command.to_array(),
            status: status_code(output.status),
            flags: if output.cold_start { Command::COLD_START } else { 0 },
            sqp_iterations: output.sqp_iterations,
            reserved: 0,
            solve_ns: (t.simulate + t.linearise + t.condense + t.qp).as_nanos() as u64,
            q_v: output.q_v,
            r_weight: output.r_weight,
            d_hat_used: e.d_hat,
        };
        Decision { command, output, here }
    }
}

/// The MPC's fallback estimate when the observer's is missing: the measured state with d̂ = 0,
/// under `generation` (the MPC service's, and `eddy replay`'s of a flagged command).
pub fn measured_state(m: &Measurement, generation: u32) -> Estimate {
    let x2 = eta_dot(&Vector6::from(m.eta), &Vector6::from(m.nu));
    let mut e = Estimate { z1: m.eta, z2: x2.into(), ..Estimate::default() };
    e.header.generation = generation;
    e
}

/// The MPC restarts cold: no state is carried over (its warm start rebuilds within cycles).
impl super::Stage for ControllerStage {
    type Input = (Measurement, Estimate);
    type Output = Decision;
    type Snapshot = ();
    type Error = std::convert::Infallible;

    fn process(&mut self, (m, e): &(Measurement, Estimate)) -> Decision {
        ControllerStage::process(self, m, e)
    }

    fn snapshot(&self) -> Option<()> {
        None
    }

    fn restore(&mut self, (): &()) -> Result<(), Self::Error> {
        Ok(())
    }
}

fn status_code(s: MpcStatus) -> u32 {
    (match s {
        MpcStatus::Converged => st::MpcStatus::Converged,
        MpcStatus::IterationLimit => st::MpcStatus::IterationLimit,
        MpcStatus::TimeBudget => st::MpcStatus::TimeBudget,
        MpcStatus::Failed => st::MpcStatus::Failed,
    }) as u32
}
