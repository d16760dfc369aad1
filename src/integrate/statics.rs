//! Static nonlinear solve: Newton with the exact tangent on `f_int(x) = lambda f_ext(x)`,
//! load factor lambda stepped from 0 to 1 in the scene's increments, halved on failure and
//! grown back after successes. Prescribed motions follow x = X + lambda (motion(time) - X).

use crate::model::Dof;
use crate::simulation::{AttemptError, Simulation, SolveError};

/// One converged load increment.
#[derive(Clone, Debug)]
pub struct StaticStep {
    pub load_factor: f64,
    pub iterations: usize,
    /// Residual norms of the Newton iterations (N).
    pub residuals: Vec<f64>,
}

impl Simulation {
    /// Solves the static problem from the reference state to the full load, calling
    /// `on_step` after each converged increment.
    pub fn solve_static(
        &mut self,
        mut on_step: impl FnMut(&Simulation, &StaticStep),
    ) -> Result<Vec<StaticStep>, SolveError> {
        let Some(spec) = self.statics.clone() else {
            return Err(SolveError::WrongAnalysis("solve_static() needs a static analysis"));
        };
        let mut steps = Vec::new();
        let nominal = 1.0 / spec.load_steps as f64;
        let mut inc = nominal;
        let mut lambda = 0.0;
        self.state.t = 0.0;
        while lambda < 1.0 - 1e-14 {
            let mut l1 = (lambda + inc).min(1.0);
            // keep load factors on a clean grid (0.6, not 0.6000000000000001)
            l1 = (l1 * 1e12).round() / 1e12;
            let backup = self.state.clone();
            match self.static_increment(l1, spec.max_iterations, spec.tolerance) {
                Ok((iterations, residuals)) => {
                    lambda = l1;
                    self.state.t = lambda;
                    self.stats.steps += 1;
                    let st = StaticStep { load_factor: lambda, iterations, residuals };
                    on_step(self, &st);
                    steps.push(st);
                    if iterations <= 6 && inc < nominal {
                        inc = (2.0 * inc).min(nominal);
                    }
                }
                Err(e) => {
                    self.state = backup;
                    self.stats.cutbacks += 1;
                    inc *= 0.5;
                    if inc < spec.min_increment {
                        return Err(SolveError::StaticFailed { load_factor: lambda, reason: format!("{e}") });
                    }
                }
            }
        }
        Ok(steps)
    }

    fn static_increment(&mut self, lambda: f64, maxit: usize, tol: f64) -> Result<(usize, Vec<f64>), AttemptError> {
        let ndof = self.model.ndof();
        let time = 0.0;
        // prescribed coordinates along the load path
        let reference = self.model.reference_state();
        let mut target = reference.clone();
        for k in 0..self.model.constraints.len() {
            self.model.apply_motion(k, time, &self.state.inputs, &mut target);
        }
        for g in 0..ndof {
            if let Dof::Prescribed(_) = self.model.dofs[g] {
                self.state.x[g] = reference[g] + lambda * (target[g] - reference[g]);
            }
        }
        self.state.v.fill(0.0);
        let zero_v = vec![0.0; ndof];
        let length = self.model.mesh.extent().max(1e-300);
        let mut residuals = Vec::new();
        // set when the last correction was at round-off size (1e-13 of the model size): the
        // residual has then reached its floating-point floor
        let mut tiny_step = false;
        for it in 0..=maxit {
            let t_as = std::time::Instant::now();
            let e = self
                .asm
                .internal(&self.model, &self.state.x, &zero_v, 1.0, 0.0, true, &mut self.state.eas, &mut self.fi)
                .map_err(AttemptError::Assembly)?;
            self.stats.element_evaluations += 1;
            self.state.strain_energy = e;
            self.asm
                .external(&self.model, time, &self.state.x, &self.state.inputs, lambda, 1.0, true, &mut self.fe)
                .map_err(AttemptError::Assembly)?;
            self.stats.time_assembly += t_as.elapsed().as_secs_f64();
            let mut rn = 0.0;
            for (i, &g) in self.model.free.iter().enumerate() {
                let r = self.fi[g] - self.fe[g];
                self.rhs[i] = -r;
                rn += r * r;
            }
            let rn = rn.sqrt();
            residuals.push(rn);
            // force scale: applied loads and the internal forces they balance (reactions too)
            let fscale = self.fe.iter().chain(self.fi.iter()).map(|v| v * v).sum::<f64>().sqrt();
            if !rn.is_finite() {
                return Err(AttemptError::Diverged("non-finite residual".into()));
            }
            if rn <= tol * fscale.max(1e-300) || tiny_step {
                for g in 0..ndof {
                    self.state.reactions[g] =
                        if matches!(self.model.dofs[g], Dof::Free(_)) { 0.0 } else { self.fi[g] - self.fe[g] };
                }
                self.stats.last_residuals = residuals.clone();
                return Ok((it, residuals));
            }
            if it == maxit {
                break;
            }
            let t_f = std::time::Instant::now();
            self.lin.factorize(&self.asm.vals, self.asm.symmetric).map_err(AttemptError::Linear)?;
            self.stats.time_factor += t_f.elapsed().as_secs_f64();
            self.stats.factorizations += 1;
            let t_s = std::time::Instant::now();
            let solved = self.lin.solve(&mut self.rhs);
            self.stats.time_solve += t_s.elapsed().as_secs_f64();
            if !solved {
                return Err(AttemptError::Diverged(
                    "the tangent is singular: is rigid-body motion left unconstrained?".into(),
                ));
            }
            self.stats.newton_iterations += 1;
            let mut dmax = 0.0f64;
            for (i, &g) in self.model.free.iter().enumerate() {
                self.state.x[g] += self.rhs[i];
                dmax = dmax.max(self.rhs[i].abs());
            }
            tiny_step = dmax <= 1e-13 * length;
            if dmax > 10.0 * length {
                return Err(AttemptError::Diverged(format!(
                    "Newton correction {dmax:.3e} m exceeds 10x the model size"
                )));
            }
        }
        Err(AttemptError::Diverged(format!(
            "Newton did not converge in {maxit} iterations (residuals {:?})",
            residuals.iter().map(|r| format!("{r:.2e}")).collect::<Vec<_>>()
        )))
    }
}
