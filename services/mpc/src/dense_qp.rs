//! A dense primal-dual interior-point solver for the condensed QP (`condense`), the option
//! `qp_solver = "dense"`:
//!
//! min ½ xᵀ P x + qᵀ x  s.t.  A x + s = b, s ≥ 0,
//!
//! by Mehrotra's predictor-corrector method (S. Mehrotra, "On the implementation of a
//! primal-dual interior point method", SIAM J. Optim. 2(4), 1992; in the QP form of
//! S. J. Wright, "Primal-Dual Interior-Point Methods", SIAM 1997, ch. 11 and 16). Each Newton
//! system is reduced to the n × n normal equations (P + Aᵀ W A) Δx = r, W = diag(z / s),
//! factored by Cholesky; the predictor and the corrector share the factor. The starting
//! point is the least-squares one of Mehrotra (the QP's residuals minimised with W = I, then s
//! and z shifted into the positive orthant). Every buffer is sized from (n, m) at
//! construction: a solve allocates nothing. A's rows are stored as their nonzero columns,
//! found per solve, so the normal matrix costs one product per nonzero pair of a row.
//!
//! P and q are scaled to a unit largest Hessian diagonal as for clarabel (`qp`), which does not
//! change the minimiser.

use std::time::Instant;

use crate::condense::QpData;
use crate::qp::QpFailure;

/// Iteration limit: a solvable QP of this size converges in 10–25 iterations.
const MAX_ITER: usize = 60;
/// Relative tolerance of the primal and dual residuals and of the duality gap. Tight: the
/// observer-less missions follow the QP's accuracy (docs/results.md, 2.1), and the extra
/// iterations are cheap at this size.
const TOL: f64 = 1e-11;
/// The same, for a solve that stops (iteration limit, loss of positive definiteness) at an
/// iterate this close: clarabel's `AlmostSolved`, which `qp` takes too.
const TOL_REDUCED: f64 = 1e-6;
/// Fraction of the step to the boundary of the positive orthant that is taken.
const STEP_TO_BOUNDARY: f64 = 0.99;

#[derive(Default)]
pub(crate) struct DenseQp {
    n: usize,
    m: usize,
    /// Scaled P, full (both triangles), n × n row-major.
    p: Vec<f64>,
    q: Vec<f64>,
    /// The normal matrix P + Aᵀ W A and then its Cholesky factor L (lower triangle), n × n.
    h: Vec<f64>,
    /// Nonzero columns of each row of A: `cols[row_start[i]..row_start[i + 1]]`.
    cols: Vec<usize>,
    row_start: Vec<usize>,
    x: Vec<f64>,
    /// The previous iterate's x, returned when a step from an almost solved iterate fails.
    x_last: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    dx: Vec<f64>,
    ds: Vec<f64>,
    dz: Vec<f64>,
    /// Dual residual P x + q + Aᵀ z (n) and primal residual A x + s − b (m).
    rd: Vec<f64>,
    rp: Vec<f64>,
    /// The complementarity right-hand side of the Newton step (m).
    rc: Vec<f64>,
    /// Scratch of length n and m.
    rhs: Vec<f64>,
    tmp: Vec<f64>,
}

impl DenseQp {
    /// The solver for QPs of `n` variables and `m` inequality rows.
    pub(crate) fn new(n: usize, m: usize) -> Self {
        let mut qp = Self { n, m, cols: vec![0; m * n], row_start: vec![0; m + 1], ..Self::default() };
        for v in [&mut qp.p, &mut qp.h] {
            v.resize(n * n, 0.0);
        }
        for v in [&mut qp.q, &mut qp.x, &mut qp.x_last, &mut qp.dx, &mut qp.rd, &mut qp.rhs] {
            v.resize(n, 0.0);
        }
        for v in [&mut qp.s, &mut qp.z, &mut qp.ds, &mut qp.dz, &mut qp.rp, &mut qp.rc, &mut qp.tmp] {
            v.resize(m, 0.0);
        }
        qp
    }

    /// Solves `data`, checking `deadline` (the cycle's time budget) before each iteration;
    /// the primal solution x on success. `Failed` on non-finite data or iterates, a normal
    /// matrix that is not positive definite, a certificate of primal infeasibility or the
    /// iteration limit.
    pub(crate) fn solve(&mut self, data: &QpData, deadline: Option<Instant>) -> Result<&[f64], QpFailure> {
        debug_assert_eq!((data.n, data.m), (self.n, self.m));
        self.load(data)?;
        self.start(data)?;
        let mut almost = false;
        for it in 0..=MAX_ITER {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return Err(QpFailure::TimeLimit);
            }
            let (gap, reached, infeasible) = self.residuals(data);
            if !gap.is_finite() || infeasible {
                return Err(QpFailure::Failed);
            }
            almost = reached[1];
            if reached[0] || (almost && it == MAX_ITER) {
                return Ok(&self.x);
            }
            if it == MAX_ITER {
                break;
            }
            self.save();
            if self.iteration(data, gap).is_err() {
                if almost {
                    self.restore();
                    return Ok(&self.x);
                }
                return Err(QpFailure::Failed);
            }
        }
        if almost {
            return Ok(&self.x);
        }
        Err(QpFailure::Failed)
    }

    /// Keeps the iterate's x for `restore`.
    fn save(&mut self) {
        self.x_last.copy_from_slice(&self.x);
    }

    fn restore(&mut self) {
        self.x.copy_from_slice(&self.x_last);
    }

    /// P (mirrored from its upper triangle) and q, scaled; A's nonzero pattern.
    fn load(&mut self, data: &QpData) -> Result<(), QpFailure> {
        let n = self.n;
        let diag_max = (0..n).map(|i| data.p[i * n + i]).fold(0f64, f64::max);
        let finite = data.p.iter().chain(&data.q).chain(&data.a).chain(&data.b).all(|v| v.is_finite());
        if !(finite && diag_max > 0.0) {
            return Err(QpFailure::Failed);
        }
        let scale = 1.0 / diag_max;
        for i in 0..n {
            for j in i..n {
                let v = data.p[i * n + j] * scale;
                self.p[i * n + j] = v;
                self.p[j * n + i] = v;
            }
            self.q[i] = data.q[i] * scale;
        }
        let mut k = 0;
        for i in 0..self.m {
            self.row_start[i] = k;
            for (j, &a) in data.a[i * n..(i + 1) * n].iter().enumerate() {
                if a != 0.0 {
                    self.cols[k] = j;
                    k += 1;
                }
            }
        }
        self.row_start[self.m] = k;
        Ok(())
    }

    /// Mehrotra's starting point: x minimising ½ xᵀPx + qᵀx + ½‖A x − b‖², s = b − A x and
    /// z = −s (the multipliers of that fit), both shifted to be positive.
    fn start(&mut self, data: &QpData) -> Result<(), QpFailure> {
        self.s.fill(1.0);
        self.z.fill(1.0);
        self.normal_matrix(data);
        self.cholesky()?;
        self.rhs.copy_from_slice(&self.q);
        for v in &mut self.rhs {
            *v = -*v;
        }
        self.at_times_add(data, |i| data.b[i]);
        self.dx.copy_from_slice(&self.rhs);
        self.cholesky_solve_dx();
        self.x.copy_from_slice(&self.dx);
        self.a_times_x(data);
        for i in 0..self.m {
            self.s[i] = data.b[i] - self.tmp[i];
            self.z[i] = -self.s[i];
        }
        let shift = |v: &mut [f64]| {
            let min = v.iter().fold(f64::INFINITY, |m, &x| m.min(x));
            let norm = v.iter().fold(0f64, |m, &x| m.max(x.abs()));
            let delta = (-1.5 * min).max(0.0) + 1e-2 * norm.max(1.0);
            for x in v.iter_mut() {
                *x += delta;
            }
        };
        shift(&mut self.s);
        shift(&mut self.z);
        // Balance the two so that s ∘ z is not dominated by one of them.
        let sz: f64 = self.s.iter().zip(&self.z).map(|(s, z)| s * z).sum();
        let (ss, zs): (f64, f64) = (self.s.iter().sum(), self.z.iter().sum());
        let (ds, dz) = (0.5 * sz / zs, 0.5 * sz / ss);
        self.s.iter_mut().for_each(|s| *s += ds);
        self.z.iter_mut().for_each(|z| *z += dz);
        if self.s.iter().chain(&self.z).chain(&self.x).all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(QpFailure::Failed)
        }
    }

    /// rd, rp and the mean complementarity μ = sᵀz / m; whether the iterate is optimal to
    /// [`TOL`] and to [`TOL_REDUCED`], and whether z certifies primal infeasibility (Aᵀz ≈ 0
    /// with bᵀz < 0).
    fn residuals(&mut self, data: &QpData) -> (f64, [bool; 2], bool) {
        let n = self.n;
        self.a_times_x(data);
        let (mut rp_norm, mut ax_norm, mut b_norm) = (0f64, 0f64, 0f64);
        for i in 0..self.m {
            self.rp[i] = self.tmp[i] + self.s[i] - data.b[i];
            rp_norm = rp_norm.max(self.rp[i].abs());
            ax_norm = ax_norm.max(self.tmp[i].abs());
            b_norm = b_norm.max(data.b[i].abs());
        }
        // Aᵀz in rhs, then rd = P x + q + Aᵀz.
        self.rhs.fill(0.0);
        for (i, &zi) in self.z.iter().enumerate() {
            for &j in &self.cols[self.row_start[i]..self.row_start[i + 1]] {
                self.rhs[j] += data.a[i * n + j] * zi;
            }
        }
        let z = &self.z;
        let atz_norm = self.rhs.iter().fold(0f64, |m, v| m.max(v.abs()));
        let (mut rd_norm, mut px_norm, mut q_norm, mut xpx, mut qx) = (0f64, 0f64, 0f64, 0.0, 0.0);
        for i in 0..n {
            let px: f64 = self.p[i * n..(i + 1) * n].iter().zip(&self.x).map(|(p, x)| p * x).sum();
            self.rd[i] = px + self.q[i] + self.rhs[i];
            rd_norm = rd_norm.max(self.rd[i].abs());
            px_norm = px_norm.max(px.abs());
            q_norm = q_norm.max(self.q[i].abs());
            xpx += self.x[i] * px;
            qx += self.q[i] * self.x[i];
        }
        let bz: f64 = data.b.iter().zip(z).map(|(b, z)| b * z).sum();
        let sz: f64 = self.s.iter().zip(z).map(|(s, z)| s * z).sum();
        let primal = 0.5 * xpx + qx;
        let dual = -0.5 * xpx - bz;
        let within = |tol: f64| {
            sz <= tol * (1.0 + primal.abs().min(dual.abs()))
                && rp_norm <= tol * (1.0 + ax_norm.max(b_norm))
                && rd_norm <= tol * (1.0 + px_norm.max(q_norm).max(atz_norm))
        };
        let z_norm = z.iter().fold(0f64, |m, v| m.max(v.abs()));
        let infeasible = bz < 0.0 && atz_norm <= TOL * -bz && -bz > TOL * z_norm;
        (sz / self.m as f64, [within(TOL), within(TOL_REDUCED)], infeasible)
    }

    /// One predictor-corrector step from the current residuals; `mu` = sᵀz / m.
    fn iteration(&mut self, data: &QpData, mu: f64) -> Result<(), QpFailure> {
        self.normal_matrix(data);
        self.cholesky()?;
        // Predictor (affine scaling): rc = s ∘ z.
        for i in 0..self.m {
            self.rc[i] = self.s[i] * self.z[i];
        }
        self.newton_step(data);
        let alpha = self.step_length();
        let mu_aff: f64 =
            (0..self.m).map(|i| (self.s[i] + alpha * self.ds[i]) * (self.z[i] + alpha * self.dz[i])).sum::<f64>()
                / self.m as f64;
        let sigma = (mu_aff / mu).clamp(0.0, 1.0).powi(3);
        // Corrector: rc = s ∘ z + Δs_aff ∘ Δz_aff − σ μ.
        for i in 0..self.m {
            self.rc[i] = self.s[i] * self.z[i] + self.ds[i] * self.dz[i] - sigma * mu;
        }
        self.newton_step(data);
        let alpha = STEP_TO_BOUNDARY * self.step_length();
        for (x, dx) in self.x.iter_mut().zip(&self.dx) {
            *x += alpha * dx;
        }
        for i in 0..self.m {
            self.s[i] += alpha * self.ds[i];
            self.z[i] += alpha * self.dz[i];
        }
        let positive = self.s.iter().chain(&self.z).all(|&v| v > 0.0 && v.is_finite());
        if positive && self.x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(QpFailure::Failed)
        }
    }

    /// The Newton step for rd, rp and rc with the factored normal matrix:
    /// (P + Aᵀ W A) Δx = −rd − Aᵀ (W rp − rc / s), Δs = −rp − A Δx, Δz = −(rc + z Δs) / s.
    fn newton_step(&mut self, data: &QpData) {
        for i in 0..self.m {
            self.tmp[i] = (self.z[i] * self.rp[i] - self.rc[i]) / self.s[i];
        }
        for (r, d) in self.rhs.iter_mut().zip(&self.rd) {
            *r = -d;
        }
        let n = self.n;
        for i in 0..self.m {
            let t = self.tmp[i];
            for &j in &self.cols[self.row_start[i]..self.row_start[i + 1]] {
                self.rhs[j] -= data.a[i * n + j] * t;
            }
        }
        self.dx.copy_from_slice(&self.rhs);
        self.cholesky_solve_dx();
        for i in 0..self.m {
            let row = &data.a[i * n..(i + 1) * n];
            let adx: f64 =
                self.cols[self.row_start[i]..self.row_start[i + 1]].iter().map(|&j| row[j] * self.dx[j]).sum();
            self.ds[i] = -self.rp[i] - adx;
            self.dz[i] = -(self.rc[i] + self.z[i] * self.ds[i]) / self.s[i];
        }
    }

    /// The largest α ≤ 1 keeping s + α Δs and z + α Δz nonnegative.
    fn step_length(&self) -> f64 {
        let mut alpha = 1f64;
        for (v, d) in self.s.iter().zip(&self.ds).chain(self.z.iter().zip(&self.dz)) {
            if *d < 0.0 {
                alpha = alpha.min(-v / d);
            }
        }
        alpha
    }

    /// h = P + Aᵀ W A with W = diag(z / s), lower triangle.
    fn normal_matrix(&mut self, data: &QpData) {
        let n = self.n;
        self.h.copy_from_slice(&self.p);
        for i in 0..self.m {
            let w = self.z[i] / self.s[i];
            let row = &data.a[i * n..(i + 1) * n];
            let cols = &self.cols[self.row_start[i]..self.row_start[i + 1]];
            for (a, &j) in cols.iter().enumerate() {
                let wa = w * row[j];
                for &k in &cols[..=a] {
                    self.h[j * n + k] += wa * row[k];
                }
            }
        }
    }

    /// In-place Cholesky factor of h's lower triangle; `Failed` if not positive definite.
    fn cholesky(&mut self) -> Result<(), QpFailure> {
        let (n, h) = (self.n, &mut self.h);
        for j in 0..n {
            let mut d = h[j * n + j];
            for k in 0..j {
                d -= h[j * n + k] * h[j * n + k];
            }
            if !(d > 0.0 && d.is_finite()) {
                return Err(QpFailure::Failed);
            }
            let d = d.sqrt();
            h[j * n + j] = d;
            for i in j + 1..n {
                let mut v = h[i * n + j];
                for k in 0..j {
                    v -= h[i * n + k] * h[j * n + k];
                }
                h[i * n + j] = v / d;
            }
        }
        Ok(())
    }

    /// dx ← (L Lᵀ)⁻¹ dx.
    fn cholesky_solve_dx(&mut self) {
        let (n, l, y) = (self.n, &self.h, &mut self.dx);
        for i in 0..n {
            let mut v = y[i];
            for k in 0..i {
                v -= l[i * n + k] * y[k];
            }
            y[i] = v / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut v = y[i];
            for k in i + 1..n {
                v -= l[k * n + i] * y[k];
            }
            y[i] = v / l[i * n + i];
        }
    }

    /// tmp = A x.
    fn a_times_x(&mut self, data: &QpData) {
        let n = self.n;
        for i in 0..self.m {
            let row = &data.a[i * n..(i + 1) * n];
            self.tmp[i] = self.cols[self.row_start[i]..self.row_start[i + 1]].iter().map(|&j| row[j] * self.x[j]).sum();
        }
    }

    /// rhs += Aᵀ v for v given by row.
    fn at_times_add(&mut self, data: &QpData, v: impl Fn(usize) -> f64) {
        let n = self.n;
        for i in 0..self.m {
            let vi = v(i);
            for &j in &self.cols[self.row_start[i]..self.row_start[i + 1]] {
                self.rhs[j] += data.a[i * n + j] * vi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::config::MpcConfig;
    use crate::plan::Moves;
    use crate::qp::Qp;

    /// A QP of the MPC's shape (default layout: 15 moves, 4 slacks, 72 rows) with random data
    /// of the MPC's scales: P_zz = 2 (Gᵀ G + R) with G of 80 rows, the slack penalties of
    /// Table 2's soft limits, soft rows that may need their slack, and a strictly feasible
    /// box at δz = 0 of half-width `box_half_width`.
    fn random_qp(rng: &mut ChaCha8Rng, box_half_width: f64) -> QpData {
        let moves = Moves::new(&MpcConfig::default());
        let mut d = QpData::new(&moves);
        let (n, nz) = (d.n, moves.n_vars());
        let rows = 80;
        let scale: f64 = 10f64.powf(rng.random_range(0.0..2.0));
        let g: Vec<f64> = (0..rows * nz).map(|_| scale * rng.random_range(-1.0..1.0)).collect();
        for k in 0..nz {
            for l in k..nz {
                d.p[k * n + l] = 2.0 * (0..rows).map(|r| g[r * nz + k] * g[r * nz + l]).sum::<f64>();
            }
            d.p[k * n + k] += 2.0 * rng.random_range(0.01..1.0);
            d.q[k] = scale * scale * rng.random_range(-20.0..20.0);
        }
        for t in 0..4 {
            d.p[(nz + t) * n + nz + t] = 2e6;
            d.q[nz + t] = 1e5;
        }
        for k in 0..2 * nz {
            d.b[k] = box_half_width * rng.random_range(0.2..1.0);
        }
        for k in 2 * nz..4 * nz {
            d.b[k] = rng.random_range(0.1..2.0);
        }
        for row in 4 * nz..4 * nz + 8 {
            for k in 0..nz {
                d.a[row * n + k] = rng.random_range(-3.0..3.0);
            }
            d.b[row] = rng.random_range(-0.5..1.5);
        }
        d
    }

    fn objective(d: &QpData, x: &[f64]) -> f64 {
        let n = d.n;
        let mut f = 0.0;
        for i in 0..n {
            f += d.q[i] * x[i] + 0.5 * d.p[i * n + i] * x[i] * x[i];
            for j in i + 1..n {
                f += d.p[i * n + j] * x[i] * x[j];
            }
        }
        f
    }

    /// The largest violation of A x ≤ b.
    fn violation(d: &QpData, x: &[f64]) -> f64 {
        (0..d.m).map(|i| (0..d.n).map(|j| d.a[i * d.n + j] * x[j]).sum::<f64>() - d.b[i]).fold(f64::MIN, f64::max)
    }

    /// Against clarabel with tight tolerances (the reference) on 300 random QPs: the dense
    /// solution is feasible, its objective and solution as close to the reference's as those
    /// of clarabel with the MPC's settings (1e-8 tolerances), to the factor 2 given here.
    #[test]
    fn the_optimum_is_clarabels() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let (mut active, mut worst_dense, mut worst_clarabel) = (0, [0f64; 2], [0f64; 2]);
        for case in 0..300 {
            let d = random_qp(&mut rng, [0.01, 0.1, 1.0][case % 3]);
            let mut dense = DenseQp::new(d.n, d.m);
            let x = dense.solve(&d, None).unwrap_or_else(|e| panic!("case {case}: {e:?}")).to_vec();
            let reference = Qp::precise(&d).solve(&d, None).unwrap().to_vec();
            let clarabel = Qp::new(&d).solve(&d, None).unwrap().to_vec();
            let f = objective(&d, &reference);
            let step = reference.iter().fold(0f64, |m, v| m.max(v.abs()));
            let error = |y: &[f64]| {
                let diff = y.iter().zip(&reference).fold(0f64, |m, (a, b)| m.max((a - b).abs()));
                [(objective(&d, y) - f).abs() / (1.0 + f.abs()), diff / (1.0 + step)]
            };
            let (e, c) = (error(&x), error(&clarabel));
            for k in 0..2 {
                worst_dense[k] = worst_dense[k].max(e[k]);
                worst_clarabel[k] = worst_clarabel[k].max(c[k]);
            }
            let v = violation(&d, &x);
            assert!(v <= 1e-7, "case {case}: A x − b up to {v:e}");
            active +=
                (0..d.m).filter(|&i| (0..d.n).map(|j| d.a[i * d.n + j] * x[j]).sum::<f64>() > d.b[i] - 1e-6).count();
        }
        for k in 0..2 {
            let what = ["objective", "solution"][k];
            assert!(
                worst_dense[k] <= 2.0 * worst_clarabel[k].max(1e-6),
                "{what}: dense {:e}, clarabel {:e} from the reference",
                worst_dense[k],
                worst_clarabel[k]
            );
        }
        eprintln!("relative error against the reference: dense {worst_dense:?}, clarabel {worst_clarabel:?}");
        // The cases bind constraints: not only unconstrained minima.
        assert!(active > 300, "{active} active rows");
    }

    #[test]
    fn an_infeasible_or_ill_posed_qp_fails_without_nan() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let d = random_qp(&mut rng, 0.1);
        let mut qp = DenseQp::new(d.n, d.m);
        // −1 ≥ δz_0 ≥ 1: the slew box of the first move empty.
        let mut infeasible = random_qp(&mut rng, 0.1);
        let nz = d.n - 4;
        infeasible.b[0] = -1.0;
        infeasible.b[nz] = -1.0;
        assert_eq!(qp.solve(&infeasible, None).err(), Some(QpFailure::Failed));
        let mut nan = random_qp(&mut rng, 0.1);
        nan.q[3] = f64::NAN;
        assert_eq!(qp.solve(&nan, None).err(), Some(QpFailure::Failed));
        let mut no_hessian = random_qp(&mut rng, 0.1);
        no_hessian.p.fill(0.0);
        assert_eq!(qp.solve(&no_hessian, None).err(), Some(QpFailure::Failed));
        // The same solver object solves a good QP after the failures.
        let x = qp.solve(&d, None).unwrap();
        assert!(x.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn a_past_deadline_stops_the_solve() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let d = random_qp(&mut rng, 0.1);
        let mut qp = DenseQp::new(d.n, d.m);
        assert_eq!(qp.solve(&d, Some(Instant::now())).err(), Some(QpFailure::TimeLimit));
        let far = Instant::now() + std::time::Duration::from_secs(3600);
        assert!(qp.solve(&d, Some(far)).is_ok());
    }
}
