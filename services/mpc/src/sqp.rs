//! The SQP loop: from the previous plan shifted by one control period, Gauss-Newton steps on the
//! condensed problem (Jacobians of the horizon simulation, analytic or by finite differences),
//! each QP solved by clarabel or the dense interior-point solver (`qp_solver`), each step accepted by a backtracking line search on the cost with its slack
//! penalties; when no step length along the Gauss-Newton step lowers the cost, the step is
//! recomputed with growing Levenberg-Marquardt damping.

use std::time::{Duration, Instant};

use eddy_model::{Actuators, Remus100};

use crate::condense::{Iterate, QpData};
use crate::config::{MpcConfig, MpcConfigError};
use crate::cost::{Weights, N_ERR};
use crate::horizon::{in_parallel, Candidate, Problem};
use crate::plan::Moves;
use crate::prediction::{Predictor, Sensitivities};
use crate::qp::{QpFailure, Solver};
use crate::weights::{body_disturbance, q_v, r_weight};
use crate::{MpcInput, MpcOutput, MpcStatus, PhaseTimes, Work};

/// Levenberg-Marquardt damping levels tried in turn, relative to the Hessian's largest diagonal.
const DAMPING: [f64; 4] = [0.0, 1e-3, 1e-1, 10.0];
/// Backtracking line search: step fractions 1, ½, …, 2^−(LINE_SEARCH_TRIALS−1).
const LINE_SEARCH_TRIALS: usize = 5;

/// How one cycle's iterations ended.
enum Outcome {
    Usable(MpcStatus),
    Failed,
}

/// The environment-adaptive NMPC of Sec. 2.3.
pub struct Mpc {
    config: MpcConfig,
    moves: Moves,
    predictor: Predictor,
    qp_data: QpData,
    qp: Solver,
    /// The accepted candidate: the plan the SQP steps from, and at the end the cycle's plan.
    accepted: Candidate,
    /// The accepted plan on the linearisation's grid, when that is coarser than the cost's.
    coarse: Candidate,
    /// One scratch candidate per thread: the finite differences' and the line search's trials.
    scratch: Vec<Candidate>,
    /// The analytic linearisation's matrices.
    sensitivities: Sensitivities,
    /// The shifted previous plan: the start of the iterations and the fallback.
    shifted: Vec<f64>,
    step: Vec<f64>,
    jac: Vec<f64>,
    /// Normalised absolute commands of the last plan, if any.
    plan: Vec<[f64; 3]>,
    /// The same in physical units.
    plan_commands: Vec<Actuators>,
    has_plan: bool,
    /// The thrust of the last command sent: u(k−1) of the thrust's constraint (16).
    last_thrust: Option<f64>,
    failures: u64,
    cold_starts: u64,
    cuts: u64,
    overruns: u64,
}

impl Mpc {
    /// An MPC for `config` on the nominal model `nominal` (used without current).
    pub fn new(config: MpcConfig, nominal: Remus100) -> Result<Self, MpcConfigError> {
        config.validate()?;
        let moves = Moves::new(&config);
        let predictor = Predictor::new(nominal, &config);
        let qp_data = QpData::new(&moves);
        let qp = Solver::new(config.qp_solver, &qp_data);
        Ok(Self {
            moves,
            predictor,
            qp,
            accepted: Candidate::new(&config),
            coarse: Candidate::new(&config),
            scratch: (0..config.linearise_threads).map(|_| Candidate::new(&config)).collect(),
            sensitivities: Sensitivities::new(3 * config.n_c),
            shifted: vec![0.0; 3 * config.n_c],
            step: vec![0.0; 3 * config.n_c],
            jac: vec![0.0; 3 * config.n_c * N_ERR * config.n_p],
            plan: vec![[0.0; 3]; config.n_c],
            plan_commands: vec![Actuators::default(); config.n_c],
            has_plan: false,
            last_thrust: None,
            failures: 0,
            cold_starts: 0,
            cuts: 0,
            overruns: 0,
            qp_data,
            config,
        })
    }

    pub fn config(&self) -> &MpcConfig {
        &self.config
    }

    /// The last cycle's plan: the command of each move (move j held for `move_blocks[j]`
    /// prediction steps, the last one to the end of the horizon); all zero before the first
    /// cycle.
    pub fn plan(&self) -> &[Actuators] {
        &self.plan_commands
    }

    /// Cycles that fell back to the shifted previous plan (failed QP, non-finite result or
    /// invalid input).
    pub fn failures(&self) -> u64 {
        self.failures
    }

    /// Cycles whose QP from the shifted plan could not be solved and that started again from
    /// holding the actuators standing (a [`Mpc::failures`] only if that failed too).
    pub fn cold_starts(&self) -> u64 {
        self.cold_starts
    }

    /// Cycles whose time budget stopped an SQP iteration, a damping level, a line-search batch,
    /// a cold start or a QP ([`Work::cut`]).
    pub fn cuts(&self) -> u64 {
        self.cuts
    }

    /// Cycles that took longer than their time budget: the budget is checked between the
    /// horizon passes and QP iterations, and one of these had started before it ran out.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// One control cycle. Never fails. A QP that cannot be solved from the shifted previous plan
    /// (its far end can predict a loop through θ = 90°, where the Euler angles are singular and
    /// the Jacobian explodes) is tried once more from holding the actuators standing, counted
    /// by [`Mpc::cold_starts`]. If that fails too, or on a non-finite prediction or an invalid
    /// input (reference not n_p long, non-finite state, disturbance or current), the command is
    /// the shifted previous plan's, the status `Failed`, and [`Mpc::failures`] counts it.
    pub fn solve(&mut self, input: &MpcInput) -> MpcOutput {
        let started = Instant::now();
        let d_body = body_disturbance(&input.x_hat.eta, &input.d_hat);
        let (q_v, r_weight) = (q_v(&self.config.weights, &d_body), r_weight(&self.config.weights, &d_body));
        // Constraint (16) bounds the change of the command: thrust moves start from the thrust
        // last commanded, not the measured one a lagging propeller holds back (departures.md 1.7).
        let base = Actuators { thrust: self.last_thrust.unwrap_or(input.actuators.thrust), ..input.actuators };
        let u0 = self.moves.normalise(base).unwrap_or(self.plan[0]);
        self.start_from_shifted_plan(&u0);
        let valid = input.reference.len() == self.config.n_p
            && input.x_hat.is_finite()
            && input.d_hat.iter().all(|v| v.is_finite())
            && input.current.iter().all(|v| v.is_finite())
            && input.actuators.is_finite();
        let mut cold_start = false;
        let (mut times, mut work) = (PhaseTimes::default(), Work::default());
        let (outcome, iterations) = if valid {
            self.predictor.set_disturbance(&input.d_hat, &input.current, &input.x_hat, &input.actuators);
            let mut tracking = [0.0; N_ERR];
            tracking[..6].copy_from_slice(&self.config.q_eta);
            tracking[6..].copy_from_slice(&q_v);
            let weights = Weights { tracking, effort: r_weight };
            let problem = Problem::new(&self.predictor, &self.moves, &self.config, input, u0, weights);
            let mut parts = Parts {
                mode_limits: self.config.mode.limits(),
                deadline: self.config.time_budget.map(|b| started + b),
                qp_data: &mut self.qp_data,
                qp: &mut self.qp,
                accepted: &mut self.accepted,
                coarse: &mut self.coarse,
                scratch: &mut self.scratch,
                sensitivities: &mut self.sensitivities,
                step: &mut self.step,
                jac: &mut self.jac,
                times: PhaseTimes::default(),
                work: Work { substeps: self.predictor.substeps(), ..Work::default() },
            };
            let result = match iterate(&mut parts, &problem) {
                // From the shifted plan the QP could not be solved: once more from holding the
                // actuators standing (all moves zero), whose prediction is the benign one, if
                // the cycle's time budget allows.
                (Outcome::Failed, done) if !parts.over_budget() => {
                    cold_start = true;
                    parts.accepted.z.fill(0.0);
                    let (outcome, more) = iterate(&mut parts, &problem);
                    (outcome, done + more)
                }
                usable => usable,
            };
            (times, work) = (parts.times, parts.work);
            result
        } else {
            (Outcome::Failed, 0)
        };
        let status = match outcome {
            Outcome::Usable(status) => status,
            Outcome::Failed => {
                self.failures += 1;
                self.accepted.z.copy_from_slice(&self.shifted);
                self.accepted.cost = f64::NAN;
                MpcStatus::Failed
            }
        };
        self.store_plan(&u0);
        let command = self.config.limits.clamp(self.plan_commands[0], input.actuators);
        self.last_thrust = Some(command.thrust).filter(|t| t.is_finite());
        self.cold_starts += u64::from(cold_start);
        self.cuts += u64::from(work.cut);
        let elapsed = started.elapsed();
        self.overruns += u64::from(self.config.time_budget.is_some_and(|b| elapsed > b));
        times.other = elapsed.saturating_sub(times.phases());
        MpcOutput {
            command,
            status,
            sqp_iterations: iterations,
            cold_start,
            q_v,
            r_weight,
            cost: self.accepted.cost,
            times,
            work,
        }
    }

    fn start_from_shifted_plan(&mut self, u0: &[f64; 3]) {
        if !self.has_plan {
            self.plan.fill(*u0);
        }
        self.moves.shift(&self.plan, u0, &mut self.accepted.z);
        self.shifted.copy_from_slice(&self.accepted.z);
    }

    fn store_plan(&mut self, u0: &[f64; 3]) {
        self.moves.absolute(u0, &self.accepted.z, &mut self.plan);
        self.moves.physical(&self.plan, &mut self.plan_commands);
        self.has_plan = true;
    }
}

/// The mutable state the iterations work on.
struct Parts<'a> {
    mode_limits: (u32, f64),
    /// The end of the cycle's time budget, if it has one.
    deadline: Option<Instant>,
    qp_data: &'a mut QpData,
    qp: &'a mut Solver,
    accepted: &'a mut Candidate,
    coarse: &'a mut Candidate,
    scratch: &'a mut [Candidate],
    sensitivities: &'a mut Sensitivities,
    step: &'a mut Vec<f64>,
    jac: &'a mut Vec<f64>,
    times: PhaseTimes,
    work: Work,
}

impl Parts<'_> {
    /// Whether the cycle's time budget has run out: no further iteration, damping level,
    /// line-search batch or cold start starts, and the cycle counts as cut.
    fn over_budget(&mut self) -> bool {
        let over = self.deadline.is_some_and(|d| Instant::now() >= d);
        self.work.cut |= over;
        over
    }
}

fn timed<T>(slot: &mut Duration, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let r = f();
    *slot += t.elapsed();
    r
}

/// The SQP iterations from `p.accepted.z` (already shifted and projected); returns the outcome
/// and the number of QP steps taken.
fn iterate(p: &mut Parts, problem: &Problem) -> (Outcome, u32) {
    let (max_iter, tol) = p.mode_limits;
    // The first linearisation's pass also gives the cost where it runs on the cost's grid.
    let mut linearised = problem.linearises_while_evaluating();
    if linearised {
        timed(&mut p.times.linearise, || problem.evaluate_linearised(p.accepted, p.sensitivities, p.jac));
        p.work.linearisations += 1;
    } else {
        timed(&mut p.times.simulate, || problem.evaluate(p.accepted));
        p.work.simulations += 1;
    }
    if !p.accepted.cost.is_finite() {
        return (Outcome::Failed, 0);
    }
    for it in 0..max_iter {
        if it > 0 && p.over_budget() {
            return (Outcome::Usable(MpcStatus::TimeBudget), it);
        }
        if !std::mem::take(&mut linearised) {
            timed(&mut p.times.linearise, || {
                problem.linearise(p.accepted, p.coarse, p.scratch, p.sensitivities, p.jac)
            });
            p.work.linearisations += 1;
        }
        let iterate = Iterate { err: &p.accepted.err, jac: p.jac, z: &p.accepted.z, u0: &problem.u0 };
        timed(&mut p.times.condense, || p.qp_data.assemble(&iterate, &problem.weights, problem.moves, problem.soft));
        match damped_step(p, problem) {
            Ok(Some(taken)) if taken > tol => {}
            Ok(Some(_)) => return (Outcome::Usable(MpcStatus::Converged), it + 1),
            // No descent even with the strongest damping: the plan so far is usable.
            Ok(None) => return (Outcome::Usable(MpcStatus::IterationLimit), it + 1),
            Err(QpFailure::TimeLimit) => return (Outcome::Usable(MpcStatus::TimeBudget), it + 1),
            Err(QpFailure::Failed) => return (Outcome::Failed, it + 1),
        }
    }
    (Outcome::Usable(MpcStatus::IterationLimit), max_iter)
}

/// One SQP step on the assembled QP: the Gauss-Newton step, and if no step length along it
/// lowers the cost, Levenberg-Marquardt steps of growing damping. Returns the largest entry of
/// the step taken, `None` if none was.
fn damped_step(p: &mut Parts, problem: &Problem) -> Result<Option<f64>, QpFailure> {
    for (level, mu) in DAMPING.into_iter().enumerate() {
        if level > 0 && p.over_budget() {
            return Err(QpFailure::TimeLimit);
        }
        p.qp_data.damp(mu);
        p.work.qp_solves += 1;
        let x = match timed(&mut p.times.qp, || p.qp.solve(p.qp_data, p.deadline)) {
            Ok(x) => x,
            Err(failure) => {
                p.work.cut |= failure == QpFailure::TimeLimit;
                return Err(failure);
            }
        };
        let n = p.step.len();
        p.step.copy_from_slice(&x[..n]);
        let started = Instant::now();
        let accepted = line_search(p, problem);
        p.times.simulate += started.elapsed();
        if let Some(alpha) = accepted {
            return Ok(Some(alpha * p.step.iter().fold(0f64, |m, s| m.max(s.abs()))));
        }
    }
    Ok(None)
}

/// Tries z + α δz for α = 1, ½, …; the first that lowers the cost becomes `p.accepted`.
/// Returns the accepted α. The trials are evaluated as many at a time as there are threads
/// ([`in_parallel`]), and the first in that order is taken: the same α as one at a time.
fn line_search(p: &mut Parts, problem: &Problem) -> Option<f64> {
    let alphas: [f64; LINE_SEARCH_TRIALS] = std::array::from_fn(|i| 0.5f64.powi(i as i32));
    for (b, batch) in alphas.chunks(p.scratch.len()).enumerate() {
        if b > 0 && p.over_budget() {
            return None;
        }
        let trials = &mut p.scratch[..batch.len()];
        for (trial, &alpha) in trials.iter_mut().zip(batch) {
            for ((t, z), s) in trial.z.iter_mut().zip(&p.accepted.z).zip(p.step.iter()) {
                *t = z + alpha * s;
            }
            problem.moves.project(&problem.u0, &mut trial.z);
        }
        in_parallel(trials.iter_mut(), |trial| problem.evaluate(trial));
        p.work.simulations += batch.len() as u32;
        if let Some(i) = trials.iter().position(|t| t.cost < p.accepted.cost) {
            std::mem::swap(p.accepted, &mut trials[i]);
            return Some(batch[i]);
        }
    }
    None
}
