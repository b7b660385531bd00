//! clarabel on the condensed QP. One solver object is built at construction with the QP's fixed
//! sparsity (P upper-triangular CSC) and reused every iteration through `update_P/q/A/b`, which
//! needs presolve off. Its equilibration is computed once on that first problem, so the cost is
//! rescaled here to a unit largest Hessian diagonal before each solve (the minimiser does not
//! change), which keeps the data close to the scale the equilibration saw. Reuse costs no QP
//! time against a fresh solver per QP and saves its allocations (docs/performance.md).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};

use crate::condense::QpData;
use crate::config::QpSolver;
use crate::dense_qp::DenseQp;

/// Why a QP gave no step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpFailure {
    /// The solver was stopped at the cycle's deadline.
    TimeLimit,
    /// Any other solver status, or a non-finite solution.
    Failed,
}

/// The solver `MpcConfig::qp_solver` names, built once for the QP's shape.
pub(crate) enum Solver {
    Clarabel(Box<Qp>),
    Dense(Box<DenseQp>),
}

impl Solver {
    pub(crate) fn new(kind: QpSolver, data: &QpData) -> Self {
        match kind {
            QpSolver::Clarabel => Self::Clarabel(Box::new(Qp::new(data))),
            QpSolver::Dense => Self::Dense(Box::new(DenseQp::new(data.n, data.m))),
        }
    }

    /// Solves `data`, stopping at the deadline (the cycle's time budget) if any; the primal
    /// solution [δz; s] on success.
    pub(crate) fn solve(&mut self, data: &QpData, deadline: Option<Instant>) -> Result<&[f64], QpFailure> {
        match self {
            Self::Clarabel(qp) => qp.solve(data, deadline),
            Self::Dense(qp) => qp.solve(data, deadline),
        }
    }
}

/// A fixed CSC pattern over a dense row-major matrix.
struct Pattern {
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    /// Dense index (row · ncols + col) of each stored entry, in CSC order.
    dense_index: Vec<usize>,
}

impl Pattern {
    fn new(mask: &[bool], nrows: usize, ncols: usize) -> Self {
        let (mut colptr, mut rowval, mut dense_index) = (vec![0], Vec::new(), Vec::new());
        for c in 0..ncols {
            for r in (0..nrows).filter(|&r| mask[r * ncols + c]) {
                rowval.push(r);
                dense_index.push(r * ncols + c);
            }
            colptr.push(rowval.len());
        }
        Self { colptr, rowval, dense_index }
    }

    fn gather(&self, dense: &[f64], out: &mut [f64], scale: f64) {
        for (o, &i) in out.iter_mut().zip(&self.dense_index) {
            *o = dense[i] * scale;
        }
    }

    fn matrix(&self, nrows: usize, ncols: usize, dense: &[f64]) -> CscMatrix<f64> {
        let mut nzval = vec![0.0; self.dense_index.len()];
        self.gather(dense, &mut nzval, 1.0);
        CscMatrix::new(nrows, ncols, self.colptr.clone(), self.rowval.clone(), nzval)
    }
}

pub(crate) struct Qp {
    solver: DefaultSolver<f64>,
    /// The deadline of the solve under way in ns after `epoch` (`u64::MAX`: none), which
    /// clarabel's termination callback reads at each of its iterations.
    deadline: Arc<AtomicU64>,
    epoch: Instant,
    p_pattern: Pattern,
    a_pattern: Pattern,
    p_values: Vec<f64>,
    a_values: Vec<f64>,
    q_scaled: Vec<f64>,
}

impl Qp {
    /// The solver for QPs shaped like `data` (whose constant rows must be set).
    pub(crate) fn new(data: &QpData) -> Self {
        Self::with_settings(data, settings())
    }

    /// With clarabel's tolerances tightened to 1e-12 and iterative refinement on: the reference
    /// the dense solver is tested against.
    #[cfg(test)]
    pub(crate) fn precise(data: &QpData) -> Self {
        let mut s = settings();
        (s.tol_gap_abs, s.tol_gap_rel, s.tol_feas, s.tol_ktratio) = (1e-12, 1e-12, 1e-12, 1e-10);
        (s.iterative_refinement_enable, s.max_iter) = (true, 400);
        Self::with_settings(data, s)
    }

    fn with_settings(data: &QpData, settings: DefaultSettings<f64>) -> Self {
        let (p_mask, a_mask) = data.masks();
        let p_pattern = Pattern::new(&p_mask, data.n, data.n);
        let a_pattern = Pattern::new(&a_mask, data.m, data.n);
        // A representative first problem for the equilibration: unit Hessian diagonal, unit
        // soft-row entries.
        let p0: Vec<f64> = (0..data.n * data.n).map(|e| f64::from(u8::from(e / data.n == e % data.n))).collect();
        let a0: Vec<f64> = data.a.iter().zip(&a_mask).map(|(&v, &m)| if m && v == 0.0 { 1.0 } else { v }).collect();
        let mut solver = DefaultSolver::new(
            &p_pattern.matrix(data.n, data.n, &p0),
            &vec![0.0; data.n],
            &a_pattern.matrix(data.m, data.n, &a0),
            &vec![1.0; data.m],
            &[NonnegativeConeT(data.m)],
            settings,
        )
        .expect("the QP layout is consistent by construction");
        let (deadline, epoch) = (Arc::new(AtomicU64::new(u64::MAX)), Instant::now());
        let limit = Arc::clone(&deadline);
        solver.set_termination_callback(move |_| {
            let at = limit.load(Ordering::Relaxed);
            at != u64::MAX && epoch.elapsed().as_nanos() >= u128::from(at)
        });
        Self {
            deadline,
            epoch,
            p_values: vec![0.0; p_pattern.dense_index.len()],
            a_values: vec![0.0; a_pattern.dense_index.len()],
            q_scaled: vec![0.0; data.n],
            solver,
            p_pattern,
            a_pattern,
        }
    }

    /// Solves `data`, stopping at the first of clarabel's iterations that ends after
    /// `deadline` (the cycle's time budget) if any; the primal solution [δz; s] on success.
    pub(crate) fn solve(&mut self, data: &QpData, deadline: Option<Instant>) -> Result<&[f64], QpFailure> {
        let diag_max = (0..data.n).map(|i| data.p[i * data.n + i]).fold(0f64, f64::max);
        if !(diag_max.is_finite() && diag_max > 0.0) {
            return Err(QpFailure::Failed);
        }
        let scale = 1.0 / diag_max;
        self.p_pattern.gather(&data.p, &mut self.p_values, scale);
        self.a_pattern.gather(&data.a, &mut self.a_values, 1.0);
        for (o, q) in self.q_scaled.iter_mut().zip(&data.q) {
            *o = q * scale;
        }
        self.solver
            .update_data(&self.p_values, &self.q_scaled, &self.a_values, &data.b)
            .map_err(|_| QpFailure::Failed)?;
        let at = deadline.map_or(u64::MAX, |d| d.saturating_duration_since(self.epoch).as_nanos() as u64);
        self.deadline.store(at, Ordering::Relaxed);
        self.solver.solve();
        let solution = &self.solver.solution;
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved if solution.x.iter().all(|v| v.is_finite()) => {
                Ok(&solution.x)
            }
            SolverStatus::CallbackTerminated => Err(QpFailure::TimeLimit),
            _ => Err(QpFailure::Failed),
        }
    }
}

/// clarabel's settings for the condensed QP: its default tolerances (looser ones change the
/// closed loop of `tests/closed_loop.rs`), iterative refinement off: the KKT system is small
/// and regularised by R(d̂) > 0, and refinement cost much of the QP time (docs/performance.md).
fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .direct_solve_method("qdldl".to_string())
        .max_iter(100)
        .iterative_refinement_enable(false)
        .build()
        .expect("valid clarabel settings")
}
