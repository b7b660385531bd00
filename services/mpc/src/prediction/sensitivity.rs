//! The analytic linearisation of the prediction: ∂x_i/∂z along a plan, by forward sensitivities
//! of each RK4 step (the exact derivative of the discrete map, stage by stage, with the plant's
//! analytic ∂f/∂x, ∂f/∂u and the slopes of the fins' slew law).
//!
//! Only the columns of the moves that have started are propagated: before move j's first step
//! its columns are zero.

use eddy_model::kinematics::{nu_from_eta_dot, Attitude};
use eddy_model::{ActuatorRamp, Actuators, DerivativeJacobian, RampSlopes, State};
use nalgebra::{SVector, Vector3};

use super::{add_scaled, rk4_combine, DisturbanceFrame, Predictor, Trajectory, RK4_NODES};
use crate::plan::Moves;

/// ∂x/∂z: one 12-vector per decision variable.
pub(crate) type StateSensitivity = [SVector<f64, 12>];

/// RK4's weights of the stage slopes (over 6).
const RK4_WEIGHTS: [f64; 4] = [1.0, 2.0, 2.0, 1.0];

/// One decision variable's sensitivities during a step, besides its state's.
#[derive(Clone, Copy, Default)]
struct Column {
    /// ∂a/∂z_k of the actuators standing at that start.
    actuators: Vector3<f64>,
    /// ∂u_j/∂z_k of the command of the move being flown.
    command: Vector3<f64>,
    /// ∂k_s/∂z_k of the last stage, and Σ w_s ∂k_s/∂z_k.
    slope: SVector<f64, 12>,
    slope_sum: SVector<f64, 12>,
}

/// The propagation's columns, allocated once for n_z decision variables.
pub(crate) struct Sensitivities {
    columns: Vec<Column>,
    /// ∂x/∂z_k of the state at the start of the step being taken, per column k.
    state: Vec<SVector<f64, 12>>,
}

impl Sensitivities {
    pub(crate) fn new(n_z: usize) -> Self {
        Self { columns: vec![Column::default(); n_z], state: vec![SVector::zeros(); n_z] }
    }
}

/// ∂a(τ)/∂a(0) ⊙ `start` + ∂a(τ)/∂u ⊙ `command`.
fn ramp_sensitivity(start: &Vector3<f64>, command: &Vector3<f64>, slopes: &RampSlopes) -> Vector3<f64> {
    Vector3::from_fn(|a, _| slopes.wrt_start[a] * start[a] + slopes.wrt_command[a] * command[a])
}

impl Predictor {
    /// [`Predictor::simulate`] of the whole horizon with its sensitivities: after step i,
    /// `on_step(i, x_{i+1}, ∂x_{i+1}/∂z, n)`, the columns from `n` on being zero. Step i is
    /// commanded by move `moves.move_of_step(i)` of `commands`; the states are those of
    /// `simulate`, bit for bit.
    pub(crate) fn simulate_sensitivities(
        &self,
        traj: &mut Trajectory,
        substeps: u32,
        commands: &[Actuators],
        moves: &Moves,
        sens: &mut Sensitivities,
        mut on_step: impl FnMut(usize, &State, &StateSensitivity, usize),
    ) {
        sens.columns.fill(Column::default());
        sens.state.fill(SVector::zeros());
        let h = self.dt / f64::from(substeps);
        for i in 0..traj.states.len() - 1 {
            let j = moves.move_of_step(i);
            let n = 3 * (j + 1);
            for a in 0..3 {
                sens.columns[3 * j + a].command[a] = moves.scale(a);
            }
            let ramp = ActuatorRamp::new(&self.limits, traj.actuators[i], commands[j]);
            let mut x = traj.states[i];
            for s in 0..substeps {
                x = self.rk4_sensitivity(
                    &x,
                    f64::from(s) * h,
                    h,
                    &ramp,
                    &commands[j],
                    &mut sens.columns[..n],
                    &mut sens.state[..n],
                );
            }
            traj.states[i + 1] = x;
            traj.actuators[i + 1] = ramp.at(self.dt);
            let end = ramp.slopes(&commands[j], self.dt);
            for c in &mut sens.columns[..n] {
                c.actuators = ramp_sensitivity(&c.actuators, &c.command, &end);
            }
            on_step(i, &x, &sens.state, n);
        }
    }

    /// One RK4 step of `rk4` with ∂x/∂z carried along each column (`states` the columns' ∂x):
    /// ∂k_s = ∂f/∂x ∂y_s + ∂f/∂u ∂a(τ_s), ∂y_s = ∂x + c_s h ∂k_{s−1}, ∂x' = ∂x + h/6 Σ w_s ∂k_s.
    #[allow(clippy::too_many_arguments)]
    fn rk4_sensitivity(
        &self,
        x: &State,
        t0: f64,
        h: f64,
        ramp: &ActuatorRamp,
        command: &Actuators,
        columns: &mut [Column],
        states: &mut [SVector<f64, 12>],
    ) -> State {
        let mut k = [State::default(); 4];
        for s in 0..4 {
            let tau = t0 + RK4_NODES[s] * h;
            let y = if s == 0 { *x } else { add_scaled(x, &k[s - 1], RK4_NODES[s] * h) };
            let jac = self.derivative_jacobian(&y, &ramp.at(tau));
            let slopes = ramp.slopes(command, tau);
            for (c, state) in columns.iter_mut().zip(states.iter()) {
                let stage = if s == 0 { *state } else { state + c.slope * (RK4_NODES[s] * h) };
                let stage_actuators = ramp_sensitivity(&c.actuators, &c.command, &slopes);
                c.slope = jac.wrt_state * stage.fixed_rows::<9>(3) + jac.wrt_actuators * stage_actuators;
                c.slope_sum = if s == 0 { c.slope } else { c.slope_sum + c.slope * RK4_WEIGHTS[s] };
            }
            k[s] = jac.f;
        }
        for (c, state) in columns.iter().zip(states.iter_mut()) {
            *state += c.slope_sum * (h / 6.0);
        }
        rk4_combine(x, &k, h)
    }

    /// [`Predictor::derivative`] with its Jacobians.
    fn derivative_jacobian(&self, x: &State, act: &Actuators) -> DerivativeJacobian {
        let mut jac = self.model.derivative_jacobian(x, act, &self.current);
        match self.frame {
            DisturbanceFrame::Body => jac.f.nu += self.d_nu,
            DisturbanceFrame::Earth => {
                jac.f.nu += nu_from_eta_dot(&x.eta, &self.d_earth);
                let att = Attitude::of(&x.eta);
                let d = &self.d_earth;
                let mut lin = jac.wrt_state.fixed_view_mut::<3, 3>(6, 0);
                lin += att.body_vector_jacobian(&d.fixed_rows::<3>(0).into_owned());
                let mut ang = jac.wrt_state.fixed_view_mut::<3, 3>(9, 0);
                ang += att.body_rates_jacobian(&d.fixed_rows::<3>(3).into_owned());
            }
        }
        jac
    }
}

#[cfg(test)]
mod tests {
    use eddy_model::{Remus100, Remus100Params};
    use nalgebra::{Vector3, Vector6};

    use super::*;
    use crate::config::{MpcConfig, Prediction};

    /// The sensitivities' pass predicts the states and actuators of `simulate`, bit for bit, for
    /// both disturbance frames, on either grid.
    #[test]
    fn the_sensitivity_pass_predicts_the_same_trajectory() {
        let x0 = State {
            eta: Vector6::new(0.0, 0.0, 45.0, 0.05, -0.1, 0.4),
            nu: Vector6::new(1.8, 0.2, -0.1, 0.02, 0.01, -0.03),
        };
        let a0 = Actuators::new(8.0, 0.05, -0.05);
        for frame in [DisturbanceFrame::Body, DisturbanceFrame::Earth] {
            for substeps in [1, 2] {
                let config = MpcConfig {
                    prediction: Prediction::LumpedDisturbance,
                    disturbance_frame: frame,
                    ..MpcConfig::default()
                };
                let mut predictor = Predictor::new(Remus100::new(Remus100Params::default()), &config);
                predictor.set_disturbance(&Vector6::new(0.2, -0.5, 0.1, 0.3, -0.1, 0.2), &Vector3::zeros(), &x0, &a0);
                let moves = Moves::new(&config);
                let commands: Vec<Actuators> =
                    (0..config.n_c).map(|j| Actuators::new(10.0 + j as f64, 0.1 - 0.05 * j as f64, 0.2)).collect();
                let (mut plain, mut with_sens) = (Trajectory::new(config.n_p), Trajectory::new(config.n_p));
                for t in [&mut plain, &mut with_sens] {
                    t.states[0] = x0;
                    t.actuators[0] = a0;
                }
                predictor.simulate(&mut plain, 0, substeps, &commands, |i| moves.move_of_step(i));
                let mut sens = Sensitivities::new(3 * config.n_c);
                let mut steps = 0;
                predictor.simulate_sensitivities(
                    &mut with_sens,
                    substeps,
                    &commands,
                    &moves,
                    &mut sens,
                    |_, _, _, _| steps += 1,
                );
                assert_eq!(steps, config.n_p);
                assert_eq!(plain.states, with_sens.states, "{frame:?}, {substeps} sub-steps");
                assert_eq!(plain.actuators, with_sens.actuators, "{frame:?}, {substeps} sub-steps");
            }
        }
    }
}
