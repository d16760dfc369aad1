//! The Newton driver shared by every analysis: iteration, matrix update policy, factorization
//! and solve on the kept symbolic structure, residual history, timings and typed failures.
//! An analysis describes one nonlinear solve as a [`NewtonSystem`] (its residual, matrix,
//! correction and convergence test); the driver runs it.

use super::{AttemptError, Stats};
use crate::linsolve::{LinearError, LinearSolver};
use std::time::Instant;

/// One nonlinear system `R(u) = 0` as the driver iterates it.
pub(crate) trait NewtonSystem {
    /// Whether convergence is judged on the residual ([`NewtonSystem::residual_converged`],
    /// tested after every evaluation, so the residual after the last correction is evaluated
    /// too) rather than on the correction alone.
    const RESIDUAL_TEST: bool;

    /// Evaluates the residual at the current iterate, writing `-R` into `rhs` (reduced
    /// coordinates); with `matrix`, assembles the Newton matrix dR/du too. Returns `|R|_2`.
    fn residual(&mut self, matrix: bool, rhs: &mut [f64]) -> Result<f64, AttemptError>;

    /// The assembled Newton matrix (values on the reduced pattern) and whether it is symmetric.
    fn matrix(&self) -> (&[f64], bool);

    /// The residual test (used when [`NewtonSystem::RESIDUAL_TEST`]).
    fn residual_converged(&mut self, _norm: f64) -> bool {
        false
    }

    /// Applies the correction `du`; true when the iteration has converged. `residual` is the
    /// norm of the residual the correction was computed from.
    fn correct(&mut self, du: &[f64], residual: f64) -> Result<bool, AttemptError>;

    /// Whether the system has a second right-hand side ([`NewtonSystem::second_rhs`]).
    const SECOND_RHS: bool = false;

    /// A second right-hand side solved with the same factorization in every iteration (path
    /// following: the tangent response to the reference load), written into `rhs2`.
    fn second_rhs(&mut self, _rhs2: &mut [f64]) {}

    /// Applies the correction from both solutions (called instead of
    /// [`NewtonSystem::correct`] when [`NewtonSystem::second_rhs`] gave one).
    fn correct_two(&mut self, du: &[f64], _du2: &[f64], residual: f64) -> Result<bool, AttemptError> {
        self.correct(du, residual)
    }

    /// The failure reported when the linear solve gives non-finite values.
    fn singular(&self) -> AttemptError {
        AttemptError::Linear(LinearError::NonFiniteSolution)
    }
}

/// How one nonlinear solve iterates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct NewtonSettings {
    /// Most corrections before the solve fails.
    pub max_iterations: usize,
    /// Full Newton: the matrix is rebuilt and refactorized every iteration; else at the first
    /// iteration only (modified Newton).
    pub every_iteration: bool,
    /// The parameter the Newton matrix depends on besides the iterate (the step size of a time
    /// step): each factorization is tagged with it.
    pub matrix_key: f64,
    /// Start from the kept factorization when its tag equals `matrix_key` (Jacobian reuse
    /// across solves).
    pub reuse_kept: bool,
}

/// The driver and the linear solver it factorizes with (symbolic structure once per pattern,
/// numeric factorization per update), plus the reduced right-hand side buffer.
pub(crate) struct Newton {
    pub lin: LinearSolver,
    rhs: Vec<f64>,
    /// The second right-hand side (sized on first use).
    rhs2: Vec<f64>,
    /// The tag of the factorization held by `lin` (None: none, or not of a Newton matrix).
    kept: Option<f64>,
}

impl Newton {
    pub fn new(lin: LinearSolver, n: usize) -> Newton {
        Newton { lin, rhs: vec![0.0; n], rhs2: Vec::new(), kept: None }
    }

    /// Whether a Newton matrix factorization is kept.
    pub fn has_kept(&self) -> bool {
        self.kept.is_some()
    }

    /// Drops the kept factorization: the next solve factorizes afresh.
    pub fn forget(&mut self) {
        self.kept = None;
    }

    /// Solves one linear system `A u = b` (not a Newton matrix, e.g. the mass matrix): `fill`
    /// writes `b` into the reduced buffer, the solution is returned in it.
    pub fn solve_linear(
        &mut self,
        matrix: (&[f64], bool),
        fill: impl FnOnce(&mut [f64]),
        stats: &mut Stats,
    ) -> Result<&[f64], LinearError> {
        self.kept = None;
        fill(&mut self.rhs);
        self.lin.factorize(matrix.0, matrix.1)?;
        stats.factorizations += 1;
        self.lin.solve(&mut self.rhs)?;
        Ok(&self.rhs)
    }

    /// Solves with the factorization of the last Newton matrix (e.g. to filter an error
    /// estimate through it): `fill` writes the right-hand side into the reduced buffer, the
    /// solution is returned in it. Allocates nothing.
    pub fn solve_factorized(
        &mut self,
        fill: impl FnOnce(&mut [f64]),
        stats: &mut Stats,
    ) -> Result<&[f64], LinearError> {
        fill(&mut self.rhs);
        let t_s = Instant::now();
        let solved = self.lin.solve(&mut self.rhs);
        stats.time_solve += t_s.elapsed().as_secs_f64();
        solved?;
        Ok(&self.rhs)
    }

    /// Runs Newton on `sys`. Returns the number of corrections applied; the residual norms are
    /// left in `stats.last_residuals`.
    pub fn solve<S: NewtonSystem>(
        &mut self,
        sys: &mut S,
        settings: &NewtonSettings,
        stats: &mut Stats,
    ) -> Result<usize, AttemptError> {
        let max = settings.max_iterations;
        let have_matrix = settings.reuse_kept && self.kept == Some(settings.matrix_key);
        stats.last_residuals.clear();
        // room for every residual of the solve at once (max is at most 1000), so that a solve
        // taking more iterations than any before it does not allocate
        stats.last_residuals.reserve(max + 1);
        for it in 0..=max {
            if it == max && !S::RESIDUAL_TEST {
                break;
            }
            let need_matrix = settings.every_iteration || (it == 0 && !have_matrix);
            let t_as = Instant::now();
            let norm = sys.residual(need_matrix, &mut self.rhs)?;
            stats.time_assembly += t_as.elapsed().as_secs_f64();
            stats.element_evaluations += 1;
            stats.last_residuals.push(norm);
            if !norm.is_finite() {
                return Err(AttemptError::Diverged("non-finite residual".into()));
            }
            if S::RESIDUAL_TEST && sys.residual_converged(norm) {
                return Ok(it);
            }
            if it == max {
                break;
            }
            if need_matrix {
                let t_f = Instant::now();
                let (vals, symmetric) = sys.matrix();
                self.kept = None;
                self.lin.factorize(vals, symmetric).map_err(AttemptError::Linear)?;
                stats.time_factor += t_f.elapsed().as_secs_f64();
                stats.factorizations += 1;
                self.kept = Some(settings.matrix_key);
            }
            let t_s = Instant::now();
            let solved = self.lin.solve(&mut self.rhs);
            stats.time_solve += t_s.elapsed().as_secs_f64();
            if solved.is_err() {
                return Err(sys.singular());
            }
            stats.newton_iterations += 1;
            let converged = if S::SECOND_RHS {
                if self.rhs2.len() != self.rhs.len() {
                    self.rhs2.resize(self.rhs.len(), 0.0);
                }
                sys.second_rhs(&mut self.rhs2);
                let t_s = Instant::now();
                let solved = self.lin.solve(&mut self.rhs2);
                stats.time_solve += t_s.elapsed().as_secs_f64();
                if solved.is_err() {
                    return Err(sys.singular());
                }
                sys.correct_two(&self.rhs, &self.rhs2, norm)?
            } else {
                sys.correct(&self.rhs, norm)?
            };
            if converged {
                return Ok(it + 1);
            }
        }
        Err(AttemptError::Iterations { max, residuals: stats.last_residuals.clone() })
    }
}
