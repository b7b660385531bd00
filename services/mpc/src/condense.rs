//! The condensed Gauss-Newton QP of one SQP iteration, in the step δz of the normalised moves and
//! one slack per soft-constraint type:
//!
//! min ½ [δz; s]ᵀ P [δz; s] + qᵀ [δz; s]  s.t.  A [δz; s] ≤ b,
//!
//! P_zz = 2 (Gᵀ W G + R), q_z = 2 (Gᵀ W e + R z) with G = ∂e/∂z the condensed Jacobian of the
//! tracking errors, P_ss = 2 l2, q_s = l1. Rows of A (all "≤ b"):
//! - the slew box (16) on z + δz, both sides;
//! - the range (15) on each move's command u_j = u(k−1) + Σ_{l≤j} (z_l + δz_l), both sides;
//! - per soft limit, its linearisation at the horizon step where the error is largest and at
//!   the one where it is smallest: ±(e_i + G_i δz) / bound − s ≤ 1 (dense rows, so only these);
//! - s ≥ 0.
//!
//! P and A are kept dense here and gathered into clarabel's fixed sparsity pattern in `qp`.

use crate::config::SoftLimits;
use crate::cost::{extremes, Weights, N_ERR, SOFT_COMPONENT};
use crate::plan::Moves;

const N_SOFT: usize = SOFT_COMPONENT.len();

/// One QP in dense form, with the row layout above.
pub(crate) struct QpData {
    /// Decision variables: moves, then slacks.
    pub(crate) n: usize,
    pub(crate) m: usize,
    nz: usize,
    /// n × n, row-major; only the upper triangle is read.
    pub(crate) p: Vec<f64>,
    pub(crate) q: Vec<f64>,
    /// m × n, row-major.
    pub(crate) a: Vec<f64>,
    pub(crate) b: Vec<f64>,
    /// P's undamped diagonal on the moves, for the Levenberg-Marquardt damping.
    diagonal: Vec<f64>,
    /// W G: the Jacobian's columns weighted by the tracking weights (scratch, n_z columns of
    /// N_ERR n_p rows).
    weighted: Vec<f64>,
}

/// What one condensing needs from the SQP iterate.
pub(crate) struct Iterate<'a> {
    /// Tracking errors, N_ERR per step.
    pub(crate) err: &'a [f64],
    /// ∂err/∂z, column-major (one column of err's length per variable).
    pub(crate) jac: &'a [f64],
    pub(crate) z: &'a [f64],
    /// The standing actuators, normalised.
    pub(crate) u0: &'a [f64; 3],
}

impl QpData {
    pub(crate) fn new(moves: &Moves) -> Self {
        let nz = moves.n_vars();
        let n = nz + N_SOFT;
        let m = 4 * nz + 3 * N_SOFT;
        let mut data = Self {
            n,
            m,
            nz,
            p: vec![0.0; n * n],
            q: vec![0.0; n],
            a: vec![0.0; m * n],
            b: vec![0.0; m],
            diagonal: vec![0.0; nz],
            weighted: vec![0.0; nz * N_ERR * moves.start(moves.n_moves())],
        };
        data.set_constant_rows();
        data
    }

    fn soft_row(&self, t: usize, upper: bool) -> usize {
        4 * self.nz + 2 * t + usize::from(!upper)
    }

    /// The rows of A that never change: slew box, range, slack signs.
    fn set_constant_rows(&mut self) {
        let (n, nz) = (self.n, self.nz);
        for k in 0..nz {
            self.a[k * n + k] = 1.0;
            self.a[(nz + k) * n + k] = -1.0;
            for l in (k % 3..=k).step_by(3) {
                self.a[(2 * nz + k) * n + l] = 1.0;
                self.a[(3 * nz + k) * n + l] = -1.0;
            }
        }
        for t in 0..N_SOFT {
            for upper in [true, false] {
                let row = self.soft_row(t, upper);
                self.a[row * n + nz + t] = -1.0;
            }
            self.a[(4 * nz + 2 * N_SOFT + t) * n + nz + t] = -1.0;
        }
    }

    /// Which entries of P (upper triangle) and A may be nonzero.
    pub(crate) fn masks(&self) -> (Vec<bool>, Vec<bool>) {
        let (n, nz) = (self.n, self.nz);
        let p = (0..n * n).map(|e| (e / n <= e % n && e % n < nz) || e / n == e % n).collect();
        let soft_rows = 4 * nz..4 * nz + 2 * N_SOFT;
        let a = (0..self.m * n).map(|e| self.a[e] != 0.0 || (soft_rows.contains(&(e / n)) && e % n < nz)).collect();
        (p, a)
    }

    /// Fills P, q, soft rows of A and b for one SQP iteration.
    pub(crate) fn assemble(&mut self, it: &Iterate, w: &Weights, moves: &Moves, soft: &SoftLimits) {
        self.hessian_and_gradient(it, w, moves);
        self.input_bounds(it, moves);
        self.soft_rows(it, soft);
    }

    /// P_zz and q_z. Column k of G is zero above its move's first step, so each product starts
    /// at the later of its two columns' first rows; the weighted columns W G are formed once.
    fn hessian_and_gradient(&mut self, it: &Iterate, w: &Weights, moves: &Moves) {
        let (n, nz, rows) = (self.n, self.nz, it.err.len());
        let col = |k: usize| &it.jac[k * rows..(k + 1) * rows];
        let first_row = |k: usize| N_ERR * moves.start(k / 3);
        for (k, wk) in self.weighted.chunks_exact_mut(rows).enumerate() {
            for (r, (o, g)) in wk.iter_mut().zip(col(k)).enumerate() {
                *o = w.tracking[r % N_ERR] * g;
            }
        }
        let dot =
            |x: &[f64], y: &[f64], from: usize| -> f64 { x[from..].iter().zip(&y[from..]).map(|(a, b)| a * b).sum() };
        for k in 0..nz {
            let wk = &self.weighted[k * rows..(k + 1) * rows];
            for l in k..nz {
                self.p[k * n + l] = 2.0 * dot(wk, col(l), first_row(l));
            }
            self.p[k * n + k] += 2.0 * w.effort[k % 3];
            self.diagonal[k] = self.p[k * n + k];
            self.q[k] = 2.0 * (dot(wk, it.err, first_row(k)) + w.effort[k % 3] * it.z[k]);
        }
    }

    /// Levenberg-Marquardt: P_zz's diagonal raised by `mu` × its largest entry (0: Gauss-Newton).
    pub(crate) fn damp(&mut self, mu: f64) {
        let largest = self.diagonal.iter().fold(0f64, |m, &d| m.max(d));
        for (k, d) in self.diagonal.iter().enumerate() {
            self.p[k * self.n + k] = d + mu * largest;
        }
    }

    fn input_bounds(&mut self, it: &Iterate, moves: &Moves) {
        let nz = self.nz;
        let mut u = *it.u0;
        for k in 0..nz {
            let a = k % 3;
            let (lo, hi) = Moves::range(a);
            u[a] += it.z[k];
            self.b[k] = moves.step_max()[k] - it.z[k];
            self.b[nz + k] = moves.step_max()[k] + it.z[k];
            self.b[2 * nz + k] = hi - u[a];
            self.b[3 * nz + k] = u[a] - lo;
        }
    }

    fn soft_rows(&mut self, it: &Iterate, soft: &SoftLimits) {
        let (n, nz, rows) = (self.n, self.nz, it.err.len());
        for (t, (&c, bound)) in SOFT_COMPONENT.iter().zip(soft.bounds()).enumerate() {
            let (hi, lo) = extremes(it.err, c);
            for (upper, step) in [(true, hi), (false, lo)] {
                let sign = if upper { 1.0 } else { -1.0 };
                let row = self.soft_row(t, upper);
                let e = N_ERR * step + c;
                for k in 0..nz {
                    self.a[row * n + k] = sign * it.jac[k * rows + e] / bound;
                }
                self.b[row] = 1.0 - sign * it.err[e] / bound;
            }
            self.p[(nz + t) * n + nz + t] = 2.0 * soft.slack_l2;
            self.q[nz + t] = soft.slack_l1;
        }
    }
}
