//! clarabel on the condensed QP. One solver object is built at construction with the QP's fixed
//! sparsity (P upper-triangular CSC) and reused every iteration through `update_P/q/A/b`, which
//! needs presolve off. Its equilibration is computed once on that first problem, so the cost is
//! rescaled here to a unit largest Hessian diagonal before each solve (the minimiser does not
//! change), which keeps the data close to the scale the equilibration saw.
//!
//! Measured (RTI, 200 s closed loop): reuse and a fresh solver per QP take the same QP time
//! (0.22 ms per cycle at 19 variables and 72 rows) and track equally well; the fresh solver
//! costs 117 allocations per cycle, reuse 1 (inside clarabel's `solve`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};

use crate::condense::QpData;

/// Why a QP gave no step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum QpFailure {
    /// clarabel stopped at its time limit (the cycle's budget).
    TimeLimit,
    /// Any other clarabel status, or a non-finite solution.
    Failed,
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
    p_pattern: Pattern,
    a_pattern: Pattern,
    p_values: Vec<f64>,
    a_values: Vec<f64>,
    q_scaled: Vec<f64>,
}

impl Qp {
    /// The solver for QPs shaped like `data` (whose constant rows must be set). `time_limit`
    /// (s) bounds one solve; infinite when the cycle has no budget.
    pub(crate) fn new(data: &QpData, time_limit: f64) -> Self {
        let (p_mask, a_mask) = data.masks();
        let p_pattern = Pattern::new(&p_mask, data.n, data.n);
        let a_pattern = Pattern::new(&a_mask, data.m, data.n);
        // A representative first problem for the equilibration: unit Hessian diagonal, unit
        // soft-row entries.
        let p0: Vec<f64> = (0..data.n * data.n).map(|e| f64::from(u8::from(e / data.n == e % data.n))).collect();
        let a0: Vec<f64> = data.a.iter().zip(&a_mask).map(|(&v, &m)| if m && v == 0.0 { 1.0 } else { v }).collect();
        let solver = DefaultSolver::new(
            &p_pattern.matrix(data.n, data.n, &p0),
            &vec![0.0; data.n],
            &a_pattern.matrix(data.m, data.n, &a0),
            &vec![1.0; data.m],
            &[NonnegativeConeT(data.m)],
            settings(time_limit),
        )
        .expect("the QP layout is consistent by construction");
        Self {
            p_values: vec![0.0; p_pattern.dense_index.len()],
            a_values: vec![0.0; a_pattern.dense_index.len()],
            q_scaled: vec![0.0; data.n],
            solver,
            p_pattern,
            a_pattern,
        }
    }

    /// Solves `data`; the primal solution [δz; s] on success.
    pub(crate) fn solve(&mut self, data: &QpData) -> Result<&[f64], QpFailure> {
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
        self.solver.solve();
        let solution = &self.solver.solution;
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved if solution.x.iter().all(|v| v.is_finite()) => {
                Ok(&solution.x)
            }
            SolverStatus::MaxTime => Err(QpFailure::TimeLimit),
            _ => Err(QpFailure::Failed),
        }
    }
}

/// clarabel's settings for the condensed QP: its default tolerances (1e-8; 1e-6 changes the
/// closed loop of `tests/closed_loop.rs` measurably), iterative refinement off: the KKT system
/// is small and regularised by R(d̂) > 0, and refinement was 40 % of the QP time.
fn settings(time_limit: f64) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .direct_solve_method("qdldl".to_string())
        .max_iter(100)
        .time_limit(time_limit)
        .iterative_refinement_enable(false)
        .build()
        .expect("valid clarabel settings")
}
