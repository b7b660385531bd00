//! The environment-adaptive NMPC of the paper's Sec. 2.3 (Eqs. 11–16, Table 2), pure library
//! code: the nominal REMUS 100 model with the observer's lumped disturbance as its prediction
//! (Eq. 11), the cost of Eq. (12) with the disturbance-adaptive weights of Eqs. (13)–(14), the
//! actuator constraints (15)–(16), Table 2's soft state limits, and a Gauss-Newton SQP whose
//! condensed QPs a dense interior-point solver (default) or clarabel solves.
//!
//! Ocean-current-adaptive prediction (default, [`Prediction::CurrentEstimate`]): [`current`]
//! recovers the water velocity V̂_c that explains d̂, the prediction runs the nominal model in
//! that current plus the part of d̂ it leaves unexplained, and the guidance (`eddy_guidance`) crabs against it.
//! [`Prediction::LumpedDisturbance`] is Eq. (11) as printed.
//!
//! Decision variables: N_c moves of the actuator commands [thrust, δ_s, δ_r]; the input is held
//! after the last move. [`MpcConfig::default`] has Table 2's values; see `config` for the options
//! beyond the paper and [`MpcConfig::paper`] for the paper's exact layout.
//!
//! Allocation: every buffer is allocated in [`Mpc::new`]; with the default
//! [`QpSolver::Dense`] (`dense_qp`, sized at construction) a cycle after the first allocates
//! nothing at all (`tests/allocations.rs`, with [`CountingAllocator`]). clarabel's `solve`
//! allocates once per call (it rebuilds a map of its internal timers), which cannot be avoided
//! from outside; its solver object is built once and updated in place (docs/performance.md).

mod allocations;
mod condense;
mod config;
mod cost;
pub mod current;
mod dense_qp;
mod horizon;
mod plan;
mod prediction;
mod qp;
mod sqp;
mod weights;

use std::time::Duration;

use eddy_model::{Actuators, State};
use nalgebra::{Vector3, Vector6};

pub use eddy_guidance::RefPoint;

pub use allocations::CountingAllocator;
pub use config::{DisturbanceFrame, Jacobian, MpcConfig, MpcConfigError, Prediction, QpSolver, SoftLimits, SqpMode};
pub use current::{CurrentEstimation, CurrentEstimator, FalFeedback, ObserverResponse};
pub use sqp::Mpc;
pub use weights::{body_disturbance, q_v, r_weight, AdaptiveWeights, R_DOF};

/// One cycle's input.
#[derive(Clone, Copy, Debug)]
pub struct MpcInput<'a> {
    /// x̂ = [η_meas, ν̂].
    pub x_hat: State,
    /// d̂: the earth-frame lumped disturbance (accelerations of η̈), Eq. (8).
    pub d_hat: Vector6<f64>,
    /// V̂_c: the earth-frame current estimate (m/s) that [`Prediction::CurrentEstimate`]
    /// predicts with, normally [`CurrentEstimator::update`] of this cycle's x̂ and d̂ (zero:
    /// the paper's prediction). Ignored by [`Prediction::LumpedDisturbance`].
    pub current: Vector3<f64>,
    /// The actuators standing now (the fins where their slew has brought them).
    pub actuators: Actuators,
    /// `n_p` points: `reference[i − 1]` is the reference i prediction steps (i · `pred_dt`) ahead.
    pub reference: &'a [RefPoint],
}

/// How a cycle's SQP ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MpcStatus {
    /// The last step was below the tolerance (normalised inputs).
    Converged,
    /// Usable, not converged: the iteration limit was reached (RTI: one step that was not
    /// small) or the line search found no descent.
    IterationLimit,
    /// Usable, not converged: the time budget ran out.
    TimeBudget,
    /// No usable result: the command is the shifted previous plan's.
    Failed,
}

/// Wall-clock time per phase of one cycle, summed over its SQP iterations (reporting only).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Horizon simulations of the plans tried (first evaluation and line search).
    pub simulate: Duration,
    /// Finite-difference Jacobians.
    pub linearise: Duration,
    /// Building the condensed QP.
    pub condense: Duration,
    /// The QP solver ([`MpcConfig::qp_solver`]).
    pub qp: Duration,
    /// The rest of the cycle: the disturbance and sub-step set-up, the weights, the plan's
    /// storage. With the four phases, the cycle's wall time.
    pub other: Duration,
}

impl PhaseTimes {
    /// The four phases' sum (without `other`).
    pub fn phases(&self) -> Duration {
        self.simulate + self.linearise + self.condense + self.qp
    }

    /// The cycle's wall time: the phases and `other`.
    pub fn total(&self) -> Duration {
        self.phases() + self.other
    }
}

/// The work one cycle did, in the units that bound it (reporting).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Work {
    /// RK4 sub-steps per prediction step of this cycle's cost (at least `pred_substeps`, more
    /// when the state now is stiff).
    pub substeps: u32,
    /// Horizon simulations of candidate plans: the first evaluation (where the linearisation
    /// does not give it) and the line-search trials.
    pub simulations: u32,
    /// Horizon passes of the linearisation (each gives the Jacobian of one plan).
    pub linearisations: u32,
    /// QPs solved, Levenberg-Marquardt levels included.
    pub qp_solves: u32,
    /// The time budget stopped an SQP iteration, a damping level, a line-search batch, a
    /// cold start or a QP this cycle ([`Mpc::cuts`]).
    pub cut: bool,
}

/// One cycle's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcOutput {
    /// The first move's command, within the actuator ranges.
    pub command: Actuators,
    pub status: MpcStatus,
    /// QP steps taken.
    pub sqp_iterations: u32,
    /// The QP from the shifted plan could not be solved; this cycle started again from holding
    /// the actuators ([`Mpc::cold_starts`]).
    pub cold_start: bool,
    /// Q_v's diagonal this cycle, Eq. (13).
    pub q_v: [f64; 6],
    /// R's diagonal this cycle (thrust, δ_s, δ_r), Eq. (14).
    pub r_weight: [f64; 3],
    /// The returned plan's cost, Eq. (12) plus the slack penalties; NaN when `Failed`.
    pub cost: f64,
    pub times: PhaseTimes,
    pub work: Work,
}
