//! The decision variables: N_c moves Δu_j of [thrust, δ_s, δ_r], normalised by each actuator's
//! range (thrust / thrust_max, fins / fin_max), so z_{3j+a} = Δu_{j,a} / range_a. Move j's
//! command is u_j = u(k−1) + Σ_{l≤j} Δu_l, u(k−1) being the actuators standing now.

use eddy_model::Actuators;

use crate::config::MpcConfig;

/// Normalised range of each actuator: thrust 0…1, fins −1…1 (constraint (15)).
const LO: [f64; 3] = [0.0, -1.0, -1.0];
const HI: [f64; 3] = [1.0, 1.0, 1.0];

/// Move layout and the constraints (15)–(16) on it.
pub(crate) struct Moves {
    /// First prediction step of each move, then n_p.
    starts: Vec<usize>,
    /// The move that commands each prediction step.
    move_of_step: Vec<usize>,
    /// Physical value of one normalised unit per actuator.
    scale: [f64; 3],
    /// |z_k| bound of constraint (16), per variable.
    step_max: Vec<f64>,
    /// The shift per cycle, in prediction steps.
    shift_steps: f64,
}

impl Moves {
    pub(crate) fn new(c: &MpcConfig) -> Self {
        let mut starts: Vec<usize> = c.move_starts().collect();
        starts[c.n_c] = c.n_p;
        let move_of_step = (0..c.n_p).map(|i| starts.partition_point(|&s| s <= i) - 1).collect();
        let scale = [c.limits.thrust_max, c.limits.fin_max, c.limits.fin_max];
        let step_max = c
            .move_blocks
            .iter()
            .enumerate()
            .flat_map(|(j, &n)| {
                let duration = n as f64 * c.pred_dt;
                let thrust_time = if j == 0 { duration.min(c.ts) } else { duration };
                let thrust = (c.thrust_rate_max * thrust_time / c.limits.thrust_max).min(1.0);
                let fin = (c.limits.fin_rate_max * duration / c.limits.fin_max).min(2.0);
                [thrust, fin, fin]
            })
            .collect();
        Self { starts, move_of_step, scale, step_max, shift_steps: c.ts / c.pred_dt }
    }

    pub(crate) fn n_vars(&self) -> usize {
        self.step_max.len()
    }

    pub(crate) fn n_moves(&self) -> usize {
        self.starts.len() - 1
    }

    /// First prediction step of move j.
    pub(crate) fn start(&self, j: usize) -> usize {
        self.starts[j]
    }

    pub(crate) fn move_of_step(&self, i: usize) -> usize {
        self.move_of_step[i]
    }

    pub(crate) fn step_max(&self) -> &[f64] {
        &self.step_max
    }

    pub(crate) fn scale(&self, a: usize) -> f64 {
        self.scale[a]
    }

    pub(crate) fn range(a: usize) -> (f64, f64) {
        (LO[a], HI[a])
    }

    /// The standing actuators, normalised and clamped into their ranges; `None` if not finite.
    pub(crate) fn normalise(&self, a: Actuators) -> Option<[f64; 3]> {
        let v = a.to_array();
        a.is_finite().then(|| std::array::from_fn(|k| (v[k] / self.scale[k]).clamp(LO[k], HI[k])))
    }

    /// Normalised absolute commands u_j of the plan z from the standing u0.
    pub(crate) fn absolute(&self, u0: &[f64; 3], z: &[f64], out: &mut [[f64; 3]]) {
        let mut u = *u0;
        for (j, cmd) in out.iter_mut().enumerate() {
            for a in 0..3 {
                u[a] += z[3 * j + a];
            }
            *cmd = u;
        }
    }

    /// Physical commands of normalised absolute ones.
    pub(crate) fn physical(&self, cmds: &[[f64; 3]], out: &mut [Actuators]) {
        for (o, c) in out.iter_mut().zip(cmds) {
            *o = Actuators::from_array(std::array::from_fn(|a| c[a] * self.scale[a]));
        }
    }

    /// The previous plan (normalised absolute commands) moved on by one control period, as
    /// moves from the standing u0, projected onto (15)–(16). Move j takes the command the
    /// previous plan had at t_j + T_s; the last command is held.
    pub(crate) fn shift(&self, previous: &[[f64; 3]], u0: &[f64; 3], z: &mut [f64]) {
        let mut last = *u0;
        for j in 0..self.n_moves() {
            let step = (self.starts[j] as f64 + self.shift_steps + 1e-9).floor() as usize;
            let target = previous[self.move_of_step[step.min(self.move_of_step.len() - 1)]];
            for a in 0..3 {
                z[3 * j + a] = target[a] - last[a];
            }
            last = target;
        }
        self.project(u0, z);
    }

    /// Clamps each move into the slew box (16) and its command into the range (15), in order,
    /// so that the result is feasible for both.
    pub(crate) fn project(&self, u0: &[f64; 3], z: &mut [f64]) {
        let mut u = *u0;
        for (k, zk) in z.iter_mut().enumerate() {
            let a = k % 3;
            let lo = (LO[a] - u[a]).max(-self.step_max[k]);
            let hi = (HI[a] - u[a]).min(self.step_max[k]);
            *zk = zk.clamp(lo.min(hi), hi);
            u[a] += *zk;
        }
    }
}
