//! HHT-alpha: unknowns are the new accelerations; Newmark updates with
//! gamma = (1 - 2 alpha)/2, beta = (1 - alpha)^2/4; residual
//! `M a1 + (1 + alpha)(f_int(x1, v1) - f_ext(t1)) - alpha (f_int - f_ext)_n = 0`;
//! Newton matrix `M + (1 + alpha)(gamma h D + beta h^2 K)`.
//!
//! Convergence as in Chrono: |R|_2 < abstol, or WRMS of the acceleration correction with weights
//! 1/(reltol |a_n| + abstol) below 1. Chrono-compatible mode is alpha = 0, zero initial
//! acceleration and one Jacobian per step; the defaults are full Newton and a
//! consistent initial acceleration. A failed step restores the whole state and is retried with
//! half the step.

use super::wrms;
use crate::model::Dof;
use crate::scene::{JacobianUpdate, TangentKind};
use crate::simulation::{AttemptError, Simulation, SolveError};

impl Simulation {
    /// Advances the time by `dt` (s), covering it by internal steps of at most the scene's step
    /// size, cutting back on failure. On error the state is left exactly as it was.
    pub fn advance(&mut self, dt: f64) -> Result<(), SolveError> {
        let Some(dynamic) = self.dynamic.clone() else {
            return Err(SolveError::WrongAnalysis("advance() needs a dynamic analysis"));
        };
        if self.stats.steps == 0 && self.state.t == 0.0 && self.stats.element_evaluations == 0 {
            self.initialize()?;
        }
        // rollback copies in buffers kept by the simulation (no allocation after the first step)
        let mut saved = std::mem::take(&mut self.saved);
        saved.clone_from(&self.state);
        let mut backup = std::mem::take(&mut self.backup);
        let t_start = self.state.t;
        let t_end = self.state.t + dt;
        self.hold = (t_start, dt);
        let h_nominal = dynamic.dt;
        while self.state.t < t_end - 1e-12 * h_nominal.max(t_end.abs() * 1e-3) {
            let remaining = t_end - self.state.t;
            let mut h = self.state.h_next.min(h_nominal);
            if remaining < h * (1.0 + 1e-9) {
                h = remaining;
            }
            // the time must advance: at a large t a small step vanishes in rounding (fuzz
            // finding: the loop never ended)
            if self.state.t + h <= self.state.t {
                let t = self.state.t;
                self.state.clone_from(&saved);
                self.saved = saved;
                self.backup = backup;
                return Err(SolveError::TimeResolution { t, h });
            }
            loop {
                backup.clone_from(&self.state);
                let mut result = self.try_step(h);
                if result.is_err() && self.integrator.jacobian == JacobianUpdate::Reuse && self.jac_h.is_some() {
                    // the kept matrix may be too old: retry once with a fresh one
                    self.state.clone_from(&backup);
                    self.jac_h = None;
                    result = self.try_step(h);
                }
                match result {
                    Ok(()) => {
                        self.stats.steps += 1;
                        self.state.good_steps += 1;
                        // regrow a cut-back step (from h_next: a short final step of an
                        // interval must not shrink it)
                        if self.state.h_next < h_nominal && self.state.good_steps >= 4 {
                            self.state.h_next = (2.0 * self.state.h_next).min(h_nominal);
                            self.state.good_steps = 0;
                        }
                        break;
                    }
                    Err(e) => {
                        self.state.clone_from(&backup);
                        self.jac_h = None;
                        self.stats.cutbacks += 1;
                        self.state.good_steps = 0;
                        h *= 0.5;
                        if h < self.integrator.min_step {
                            let t = self.state.t;
                            self.state.clone_from(&saved);
                            self.saved = saved;
                            self.backup = backup;
                            return Err(SolveError::NoConvergence { t, h: 2.0 * h, reason: format!("{e}") });
                        }
                        self.state.h_next = h;
                    }
                }
            }
        }
        self.state.t = t_end.max(self.state.t);
        self.state.inputs_prev.clone_from(&self.state.inputs);
        self.saved = saved;
        self.backup = backup;
        Ok(())
    }

    /// One HHT step of size `h`; on error the caller restores the state.
    pub(crate) fn try_step(&mut self, h: f64) -> Result<(), AttemptError> {
        let alpha = self.integrator.alpha;
        let gamma = 0.5 - alpha;
        let beta = 0.25 * (1.0 - alpha) * (1.0 - alpha);
        let t1 = self.state.t + h;
        let ndof = self.model.ndof();
        let (x, v, a) = (&self.state.x, &self.state.v, &self.state.a);
        // Predictor: a1 = a; prescribed coordinates from their motion.
        self.a1.copy_from_slice(a);
        self.x1.copy_from_slice(x);
        if !self.model.constraints.iter().all(|c| c.motion.is_none()) {
            // motion inputs move linearly across the advance() interval
            let (ta, span) = self.hold;
            let f = if span > 0.0 { ((t1 - ta) / span).clamp(0.0, 1.0) } else { 1.0 };
            let mut held = std::mem::take(&mut self.held_inputs);
            held.clear();
            held.extend(self.state.inputs_prev.iter().zip(&self.state.inputs).map(|(a, b)| a + f * (b - a)));
            for k in 0..self.model.constraints.len() {
                self.model.apply_motion(k, t1, &held, &mut self.x1);
            }
            self.held_inputs = held;
        }
        for g in 0..ndof {
            match self.model.dofs[g] {
                Dof::Fixed => {
                    self.a1[g] = 0.0;
                }
                Dof::Prescribed(_) => {
                    self.a1[g] = (self.x1[g] - x[g] - h * v[g] - h * h * (0.5 - beta) * a[g]) / (beta * h * h);
                }
                Dof::Free(_) => {}
            }
        }
        let ck = (1.0 + alpha) * beta * h * h;
        let cd = (1.0 + alpha) * gamma * h;
        let every = self.integrator.jacobian == JacobianUpdate::EveryIteration;
        let reuse = self.integrator.jacobian == JacobianUpdate::Reuse;
        let have_matrix = reuse && self.jac_h == Some(h);
        let symmetric_only = self.integrator.tangent == TangentKind::Symmetric;
        let maxit = self.integrator.max_iterations;
        self.stats.last_residuals.clear();
        let mut converged = false;
        for it in 0..maxit {
            for g in 0..ndof {
                if !matches!(self.model.dofs[g], Dof::Fixed) {
                    let (xg, vg, ag, a1g) = (self.state.x[g], self.state.v[g], self.state.a[g], self.a1[g]);
                    if matches!(self.model.dofs[g], Dof::Free(_)) {
                        self.x1[g] = xg + h * vg + h * h * ((0.5 - beta) * ag + beta * a1g);
                    }
                    self.v1[g] = vg + h * ((1.0 - gamma) * ag + gamma * a1g);
                } else {
                    self.v1[g] = 0.0;
                }
            }
            let need_jac = (it == 0 && !have_matrix) || every;
            let t_as = std::time::Instant::now();
            let e = self
                .asm
                .internal(&self.model, &self.x1, &self.v1, ck, cd, need_jac, &mut self.state.eas, &mut self.fi)
                .map_err(AttemptError::Assembly)?;
            self.stats.element_evaluations += 1;
            self.state.strain_energy = e;
            self.asm
                .external(&self.model, t1, &self.x1, &self.state.inputs, 1.0, ck, need_jac, &mut self.fe)
                .map_err(AttemptError::Assembly)?;
            self.asm.mass_times(&self.model, &self.a1, &mut self.ma);
            self.stats.time_assembly += t_as.elapsed().as_secs_f64();
            let mut rn = 0.0;
            for (i, &g) in self.model.free.iter().enumerate() {
                let r = self.ma[g] + (1.0 + alpha) * (self.fi[g] - self.fe[g]) - alpha * self.state.prev_force[g];
                self.rhs[i] = -r;
                rn += r * r;
            }
            let rn = rn.sqrt();
            self.stats.last_residuals.push(rn);
            if !rn.is_finite() {
                return Err(AttemptError::Diverged("non-finite residual".into()));
            }
            if need_jac {
                for (vk, mk) in self.asm.vals.iter_mut().zip(&self.asm.mass_vals) {
                    *vk += mk;
                }
                if symmetric_only && !self.asm.symmetric {
                    self.asm.symmetrize();
                }
                let t_f = std::time::Instant::now();
                self.lin.factorize(&self.asm.vals, self.asm.symmetric).map_err(AttemptError::Linear)?;
                self.stats.time_factor += t_f.elapsed().as_secs_f64();
                self.stats.factorizations += 1;
                self.jac_h = Some(h);
            }
            let t_s = std::time::Instant::now();
            let solved = self.lin.solve(&mut self.rhs);
            self.stats.time_solve += t_s.elapsed().as_secs_f64();
            if !solved {
                return Err(AttemptError::Diverged("linear solve gave non-finite values".into()));
            }
            self.stats.newton_iterations += 1;
            for (i, &g) in self.model.free.iter().enumerate() {
                self.a1[g] += self.rhs[i];
            }
            // Convergence (Chrono's test): |R|_2 < abstol, or the WRMS norm of the
            // acceleration correction with weights 1/(reltol |a_n| + abstol) below 1.
            let err = wrms(&self.rhs, &self.state.a, &self.model.free, self.integrator.reltol, self.integrator.abstol);
            if !err.is_finite() {
                return Err(AttemptError::Diverged("non-finite correction".into()));
            }
            if rn < self.integrator.abstol {
                converged = true;
                break;
            }
            if err <= 1.0 {
                converged = true;
                break;
            }
        }
        if reuse && self.stats.last_residuals.len() > self.integrator.reuse_iterations {
            self.jac_h = None;
        }
        if !converged {
            return Err(AttemptError::Diverged(format!(
                "Newton did not converge in {maxit} iterations (residuals {:?})",
                self.stats.last_residuals.iter().map(|r| format!("{r:.2e}")).collect::<Vec<_>>()
            )));
        }
        // Final state from the converged accelerations.
        for g in 0..ndof {
            if matches!(self.model.dofs[g], Dof::Free(_)) {
                self.x1[g] = self.state.x[g]
                    + h * self.state.v[g]
                    + h * h * ((0.5 - beta) * self.state.a[g] + beta * self.a1[g]);
            }
            if !matches!(self.model.dofs[g], Dof::Fixed) {
                self.v1[g] = self.state.v[g] + h * ((1.0 - gamma) * self.state.a[g] + gamma * self.a1[g]);
            }
        }
        std::mem::swap(&mut self.state.x, &mut self.x1);
        std::mem::swap(&mut self.state.v, &mut self.v1);
        std::mem::swap(&mut self.state.a, &mut self.a1);
        self.state.t = t1;
        if self.needs_final_eval {
            let e = self
                .asm
                .internal(&self.model, &self.state.x, &self.state.v, 0.0, 0.0, false, &mut self.state.eas, &mut self.fi)
                .map_err(AttemptError::Assembly)?;
            self.stats.element_evaluations += 1;
            self.state.strain_energy = e;
            self.asm
                .external(&self.model, t1, &self.state.x, &self.state.inputs, 1.0, 0.0, false, &mut self.fe)
                .map_err(AttemptError::Assembly)?;
            self.asm.mass_times(&self.model, &self.state.a, &mut self.ma);
            for g in 0..ndof {
                self.state.prev_force[g] = self.fi[g] - self.fe[g];
                self.state.reactions[g] =
                    if matches!(self.model.dofs[g], Dof::Free(_)) { 0.0 } else { self.ma[g] + self.fi[g] - self.fe[g] };
            }
        }
        Ok(())
    }
}
