//! One cycle's problem: simulating a candidate plan over the horizon, its cost, and the
//! finite-difference linearisation of its tracking errors with respect to the moves.

use eddy_simulator::{Actuators, State};

use crate::config::{MpcConfig, SoftLimits};
use crate::cost::{merit, tracking_errors, wrap_angle, Origin, Weights, ANGLES, N_ERR};
use crate::plan::Moves;
use crate::prediction::{Predictor, Trajectory};
use crate::{MpcInput, RefPoint};

/// Forward-difference step in the normalised moves (2e-4 N of thrust, 3.5e-7 rad of fin).
const FD_STEP: f64 = 1e-6;

/// The per-cycle problem: everything that stays fixed during one cycle's SQP iterations.
pub(crate) struct Problem<'a> {
    predictor: &'a Predictor,
    pub(crate) moves: &'a Moves,
    pub(crate) soft: &'a SoftLimits,
    reference: &'a [RefPoint],
    /// The vehicle's position now (predicted positions are relative to it) and the current.
    origin: Origin,
    /// The state now (position zeroed: relative to `origin`) and the actuators standing now.
    x0: State,
    a0: Actuators,
    /// The standing actuators, normalised: u(k−1) of (15).
    pub(crate) u0: [f64; 3],
    pub(crate) weights: Weights,
}

/// One candidate plan with its prediction.
pub(crate) struct Candidate {
    pub(crate) z: Vec<f64>,
    /// Normalised absolute command of each move.
    absolute: Vec<[f64; 3]>,
    commands: Vec<Actuators>,
    traj: Trajectory,
    pub(crate) err: Vec<f64>,
    pub(crate) cost: f64,
}

impl Candidate {
    pub(crate) fn new(c: &MpcConfig) -> Self {
        Self {
            z: vec![0.0; 3 * c.n_c],
            absolute: vec![[0.0; 3]; c.n_c],
            commands: vec![Actuators::default(); c.n_c],
            traj: Trajectory::new(c.n_p),
            err: vec![0.0; N_ERR * c.n_p],
            cost: f64::NAN,
        }
    }
}

impl<'a> Problem<'a> {
    /// The problem of `input`, `u0` being its standing actuators normalised.
    pub(crate) fn new(
        predictor: &'a Predictor,
        moves: &'a Moves,
        soft: &'a SoftLimits,
        input: &MpcInput<'a>,
        u0: [f64; 3],
        weights: Weights,
    ) -> Self {
        let mut x0 = input.x_hat;
        x0.eta.fixed_rows_mut::<3>(0).fill(0.0);
        Self {
            predictor,
            moves,
            soft,
            reference: input.reference,
            origin: Origin { position: input.x_hat.position(), current: predictor.current() },
            x0,
            a0: input.actuators,
            u0,
            weights,
        }
    }

    /// Simulates the candidate's plan and evaluates its cost.
    pub(crate) fn evaluate(&self, c: &mut Candidate) {
        self.moves.absolute(&self.u0, &c.z, &mut c.absolute);
        self.moves.physical(&c.absolute, &mut c.commands);
        c.traj.states[0] = self.x0;
        c.traj.actuators[0] = self.a0;
        self.predictor.simulate(&mut c.traj, 0, &c.commands, |i| self.moves.move_of_step(i));
        tracking_errors(&c.traj, &self.origin, self.reference, 0, &mut c.err);
        c.cost = merit(&c.err, &c.z, &self.weights, self.soft);
    }

    /// ∂err/∂z by forward differences into `jac` (column-major), each column re-simulated from
    /// the move's first step. The columns are dealt round-robin to one thread per `scratch`
    /// candidate ([`in_parallel`]); a column's arithmetic does not depend on which thread
    /// computes it, so the result is the same for any thread count.
    pub(crate) fn linearise(&self, base: &Candidate, scratch: &mut [Candidate], jac: &mut [f64]) {
        let threads = scratch.len();
        let mut shares: Vec<Vec<(usize, &mut [f64])>> = (0..threads).map(|_| Vec::new()).collect();
        for (k, col) in jac.chunks_exact_mut(base.err.len()).enumerate() {
            shares[k % threads].push((k, col));
        }
        in_parallel(shares.into_iter().zip(scratch.iter_mut()), |(columns, scratch)| self.jacobian_columns(base, scratch, columns));
    }

    /// The columns `k` of ∂err/∂z; `scratch` is overwritten. The step points toward z = 0, away
    /// from the slew limit's kink.
    fn jacobian_columns(&self, base: &Candidate, scratch: &mut Candidate, columns: Vec<(usize, &mut [f64])>) {
        for (k, col) in columns {
            let (j, a) = (k / 3, k % 3);
            let from = self.moves.start(j);
            let h = if base.z[k] > 0.0 { -FD_STEP } else { FD_STEP };
            scratch.commands.copy_from_slice(&base.commands);
            for cmd in &mut scratch.commands[j..] {
                let mut v = cmd.to_array();
                v[a] += h * self.moves.scale(a);
                *cmd = Actuators::from_array(v);
            }
            scratch.traj.copy_prefix(&base.traj, from);
            self.predictor.simulate(&mut scratch.traj, from, &scratch.commands, |i| self.moves.move_of_step(i));
            tracking_errors(&scratch.traj, &self.origin, self.reference, from, &mut scratch.err);
            col[..N_ERR * from].fill(0.0);
            for (r, g) in col.iter_mut().enumerate().skip(N_ERR * from) {
                let diff = scratch.err[r] - base.err[r];
                *g = if ANGLES.contains(&(r % N_ERR)) { wrap_angle(diff) } else { diff } / h;
            }
        }
    }
}

/// Runs `work` on every item at once: the first on this thread, each other on a scoped thread of
/// its own; returns when all are done.
pub(crate) fn in_parallel<T: Send>(items: impl IntoIterator<Item = T>, work: impl Fn(T) + Sync) {
    let mut items = items.into_iter().peekable();
    let Some(own) = items.next() else { return };
    if items.peek().is_none() {
        return work(own); // one item (one thread): no scope to set up on the cycle's path
    }
    std::thread::scope(|s| {
        for item in items {
            let work = &work;
            s.spawn(move || work(item));
        }
        work(own);
    });
}
