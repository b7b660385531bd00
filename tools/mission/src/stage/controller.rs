//! The controller stage: Measurement + Estimate → Command (guidance and the adaptive MPC).

use eddy_mpc::guidance::{Guidance, PathPosition};
use eddy_mpc::{Mpc, MpcInput, MpcOutput, MpcStatus, RefPoint};
use eddy_shared_types::{self as st, Command, Estimate, Header, Measurement};
use eddy_simulator::kinematics::nu_from_eta_dot;
use eddy_simulator::{Actuators, State};
use nalgebra::{Vector2, Vector6};

/// Guidance and MPC with their reference buffer.
pub struct ControllerStage {
    guidance: Guidance,
    mpc: Mpc,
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
    pub fn new(guidance: Guidance, mpc: Mpc) -> Self {
        let reference = vec![RefPoint::default(); mpc.config().n_p];
        Self { guidance, mpc, reference }
    }

    pub fn complete(&self) -> bool {
        self.guidance.complete()
    }

    pub fn failures(&self) -> u64 {
        self.mpc.failures()
    }

    /// The command for measurement `m` with the estimate `e` of the same cycle: x̂ = [η_meas, ν̂]
    /// with ν̂ = J(z1)⁻¹ z2, and d̂ for the prediction (Eq. 11) and the weights (Eqs. 13–14).
    pub fn process(&mut self, m: &Measurement, e: &Estimate) -> Decision {
        let eta = Vector6::from(m.eta);
        let here = self.guidance.update(&Vector2::new(eta[0], eta[1]));
        self.guidance.fill_reference(&here, self.mpc.config().pred_dt, &mut self.reference);
        let nu_hat = nu_from_eta_dot(&Vector6::from(e.z1), &Vector6::from(e.z2));
        let d_hat = Vector6::from(e.d_hat);
        let output = self.mpc.solve(&MpcInput {
            x_hat: State { eta, nu: nu_hat },
            d_hat,
            actuators: Actuators::from_array(m.actuators),
            reference: &self.reference,
        });
        let t = output.times;
        let command = Command {
            header: Header { seq: m.header.seq, sim_time_s: m.header.sim_time_s, stamps: m.header.stamps, generation: e.header.generation, ..Header::default() },
            u_c: output.command.to_array(),
            status: status_code(output.status),
            flags: 0,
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

fn status_code(s: MpcStatus) -> u32 {
    (match s {
        MpcStatus::Converged => st::MpcStatus::Converged,
        MpcStatus::IterationLimit => st::MpcStatus::IterationLimit,
        MpcStatus::TimeBudget => st::MpcStatus::TimeBudget,
        MpcStatus::Failed => st::MpcStatus::Failed,
    }) as u32
}
