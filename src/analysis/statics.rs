//! Static nonlinear solve: Newton with the exact tangent on `f_int(x) = lambda f_ext(x)`,
//! load factor lambda stepped from 0 to 1 in the scene's increments, halved on failure and
//! grown back after successes. Prescribed motions follow x = X + lambda (motion(0) - X).
//!
//! A continuation (`start_from_current`) goes from an equilibrium to new loads or motions: the
//! applied force is `(1 - lambda) f_0 + lambda f_ext(x)`, where `f_0` is the internal force of
//! the starting state (the loads it balances), and prescribed coordinates move from their
//! current values to the new ones; lambda is stepped from 0 to 1 as above.
//!
//! Linear statics is the same driver on one system: a single solve with the tangent at the
//! reference state and the loads at lambda = 1.

use super::newton::{NewtonSettings, NewtonSystem};
use super::{AttemptError, Context, Forces, SolveError, State};
use crate::assembly::{LoadPoint, TangentWeights};
use crate::memory::{try_copy, try_vec, AllocError};
use crate::model::settings::Geometry;
use crate::model::{Dof, Model, StaticSettings};
use crate::problem::Problem;

/// One converged load increment.
#[derive(Clone, Debug)]
pub struct StaticStep {
    pub load_factor: f64,
    pub iterations: usize,
    /// Residual norms of the Newton iterations (N).
    pub residuals: Vec<f64>,
}

/// Load stepping and its buffers.
pub(crate) struct Statics {
    pub settings: StaticSettings,
    forces: Forces,
    /// The reference coordinates, and the prescribed ones at full load.
    reference: Vec<f64>,
    target: Vec<f64>,
    /// Where the load path starts: the coordinates (the reference, or the state a continuation
    /// starts from) and, for a continuation, the internal force there (N).
    start_x: Vec<f64>,
    start_force: Vec<f64>,
    continuation: bool,
    zero_v: Vec<f64>,
    /// Size of the model (m): the scale of round-off and of divergence of corrections.
    length: f64,
    backup: State,
    /// The converged load factor and the next increment.
    lambda: f64,
    increment: f64,
    /// Arc-length control instead of load stepping.
    arc: Option<super::path::ArcLength>,
}

impl Statics {
    pub fn new(settings: StaticSettings, model: &Model, template: &State) -> Result<Statics, AllocError> {
        let ndof = model.ndof();
        let reference = model.reference_state();
        Ok(Statics {
            forces: Forces::new(ndof)?,
            target: try_copy(&reference, "load stepping vectors")?,
            start_x: try_copy(&reference, "load stepping vectors")?,
            start_force: try_vec(ndof, 0.0, "load stepping vectors")?,
            continuation: false,
            reference,
            zero_v: try_vec(ndof, 0.0, "load stepping vectors")?,
            length: model.mesh.extent().max(1e-300),
            backup: template.try_clone()?,
            lambda: 0.0,
            increment: 0.0,
            arc: match &settings.arc_length {
                Some(a) => Some(super::path::ArcLength::new(a.clone(), model)?),
                None => None,
            },
            settings,
        })
    }

    fn nominal_increment(&self) -> f64 {
        1.0 / self.settings.load_steps as f64
    }

    /// The forces of the current state (at the full load) and its reactions.
    pub fn initialize(&mut self, cx: &mut Context) -> Result<(), SolveError> {
        let t = cx.state.t;
        self.forces.evaluate_at(cx).map_err(|e| SolveError::NoConvergence {
            t,
            h: 0.0,
            reason: format!("initial state: {e}"),
        })?;
        self.forces.record(&cx.problem, cx.state, true);
        Ok(())
    }

    /// Starts the load path at lambda = 0 from the current coordinates.
    pub fn start(&mut self, state: &mut State) {
        self.start_x.copy_from_slice(&self.reference);
        self.continuation = false;
        self.lambda = 0.0;
        self.increment = self.nominal_increment();
        state.t = 0.0;
        if let Some(a) = &mut self.arc {
            a.start();
        }
    }

    /// The output index and magnitude at which an arc-length path stops.
    pub fn stop_output(&self) -> Option<(usize, f64)> {
        self.settings.arc_length.as_ref().and_then(|a| a.stop)
    }

    /// Starts a continuation from the current state (an equilibrium of the previous loads and
    /// motions) to the current loads, inputs and motions.
    pub fn start_from_current(&mut self, cx: &mut Context) -> Result<(), SolveError> {
        let s = &mut *cx.state;
        s.v.fill(0.0);
        cx.problem.internal((&s.x, &self.zero_v), None, &mut s.eas, &mut self.start_force).map_err(|e| {
            SolveError::StaticFailed { load_factor: 0.0, reason: format!("forces of the starting state: {e}") }
        })?;
        self.start_x.copy_from_slice(&s.x);
        self.continuation = true;
        self.lambda = 0.0;
        self.increment = self.nominal_increment();
        s.t = 0.0;
        Ok(())
    }

    /// The next converged increment (None when the full load is reached), cutting back on
    /// failure; on error the state is that of the last converged increment.
    pub fn next_increment(&mut self, cx: &mut Context) -> Result<Option<StaticStep>, SolveError> {
        if self.settings.geometry == Geometry::Linear {
            return self.linear(cx);
        }
        if let Some(arc) = &mut self.arc {
            let bufs = (&mut self.forces, &mut self.backup, &self.zero_v[..], self.length);
            let step = arc.next(cx, &self.settings, bufs)?;
            return Ok(step.map(|s| StaticStep {
                load_factor: s.load_factor,
                iterations: s.iterations,
                residuals: cx.stats.last_residuals.clone(),
            }));
        }
        let nominal = self.nominal_increment();
        while self.lambda < 1.0 - 1e-14 {
            // keep load factors on a clean grid (0.6, not 0.6000000000000001)
            let l1 = ((self.lambda + self.increment).min(1.0) * 1e12).round() / 1e12;
            self.backup.clone_from(cx.state);
            match self.solve_at(cx, l1) {
                Ok(iterations) => {
                    self.lambda = l1;
                    cx.state.t = l1;
                    cx.stats.steps += 1;
                    if iterations <= 6 && self.increment < nominal {
                        self.increment = (2.0 * self.increment).min(nominal);
                    }
                    let residuals = cx.stats.last_residuals.clone();
                    return Ok(Some(StaticStep { load_factor: l1, iterations, residuals }));
                }
                Err(e) => {
                    cx.state.clone_from(&self.backup);
                    cx.stats.cutbacks += 1;
                    self.increment *= 0.5;
                    if self.increment < self.settings.min_increment {
                        return Err(SolveError::StaticFailed { load_factor: self.lambda, reason: format!("{e}") });
                    }
                }
            }
        }
        Ok(None)
    }

    /// Equilibrium at load factor `lambda`; the number of Newton corrections.
    fn solve_at(&mut self, cx: &mut Context, lambda: f64) -> Result<usize, AttemptError> {
        // prescribed coordinates along the load path
        self.target.copy_from_slice(&self.reference);
        cx.problem.apply_motions(0.0, &cx.state.inputs, &mut self.target);
        for (g, dof) in cx.problem.dofs().iter().enumerate() {
            if let Dof::Prescribed(_) = dof {
                cx.state.x[g] = self.start_x[g] + lambda * (self.target[g] - self.start_x[g]);
            }
        }
        cx.state.v.fill(0.0);
        let settings = NewtonSettings {
            max_iterations: self.settings.max_iterations,
            every_iteration: true,
            matrix_key: lambda,
            reuse_kept: false,
        };
        let mut sys = IncrementSystem {
            problem: &mut cx.problem,
            state: cx.state,
            forces: &mut self.forces,
            zero_v: &self.zero_v,
            start_force: self.continuation.then_some(&self.start_force[..]),
            lambda,
            tolerance: self.settings.tolerance,
            length: self.length,
            force_scale: 0.0,
            tiny_step: false,
        };
        let iterations = cx.newton.solve(&mut sys, &settings, cx.stats)?;
        self.forces.record(&cx.problem, cx.state, false);
        Ok(iterations)
    }
}

impl Statics {
    /// Linear statics: `K0 u = f_ext` at the reference state (None once solved); the internal
    /// forces, reactions and strain energy of the result are the linear ones, `K0 u`.
    fn linear(&mut self, cx: &mut Context) -> Result<Option<StaticStep>, SolveError> {
        if self.lambda >= 1.0 {
            return Ok(None);
        }
        let failed = |e: AttemptError| SolveError::StaticFailed { load_factor: 0.0, reason: format!("{e}") };
        cx.state.x.copy_from_slice(&self.reference);
        cx.state.v.fill(0.0);
        let settings = NewtonSettings { max_iterations: 1, every_iteration: true, matrix_key: 1.0, reuse_kept: false };
        let mut sys =
            LinearSystem { problem: &mut cx.problem, state: cx.state, forces: &mut self.forces, zero_v: &self.zero_v };
        let iterations = cx.newton.solve(&mut sys, &settings, cx.stats).map_err(failed)?;
        // u into `target`, K0 u into the inertia buffer (unused by statics)
        let (u, ku) = (&mut self.target, &mut self.forces.ma);
        for (ug, (x, x0)) in u.iter_mut().zip(cx.state.x.iter().zip(&self.reference)) {
            *ug = x - x0;
        }
        cx.problem.stiffness_times(&self.reference, u, &mut cx.state.eas, ku).map_err(|e| failed(e.into()))?;
        cx.state.strain_energy = 0.5 * u.iter().zip(ku.iter()).map(|(a, b)| a * b).sum::<f64>();
        for (f, k) in self.forces.fi.iter_mut().zip(ku.iter()) {
            *f += k;
        }
        self.forces.record(&cx.problem, cx.state, false);
        self.lambda = 1.0;
        cx.state.t = 1.0;
        cx.stats.steps += 1;
        Ok(Some(StaticStep { load_factor: 1.0, iterations, residuals: cx.stats.last_residuals.clone() }))
    }
}

/// The linear static system: one correction from the reference state.
struct LinearSystem<'s, 'p> {
    problem: &'s mut Problem<'p>,
    state: &'s mut State,
    forces: &'s mut Forces,
    zero_v: &'s [f64],
}

impl NewtonSystem for LinearSystem<'_, '_> {
    const RESIDUAL_TEST: bool = false;

    fn residual(&mut self, matrix: bool, rhs: &mut [f64]) -> Result<f64, AttemptError> {
        let s = &mut *self.state;
        let f = &mut *self.forces;
        let tangent = matrix.then_some(TangentWeights::STIFFNESS);
        s.strain_energy = self.problem.internal((&s.x, self.zero_v), tangent, &mut s.eas, &mut f.fi)?;
        // dead loads in their reference directions: no load stiffness
        let at = LoadPoint { t: 0.0, x: &s.x, inputs: &s.inputs, load_factor: 1.0 };
        self.problem.external(&at, None, &mut f.fe)?;
        for (i, &g) in self.problem.free().iter().enumerate() {
            rhs[i] = -(f.fi[g] - f.fe[g]);
        }
        self.problem.model.reduce_links(|g| -(f.fi[g] - f.fe[g]), rhs);
        Ok(rhs.iter().map(|r| r * r).sum::<f64>().sqrt())
    }

    fn matrix(&self) -> (&[f64], bool) {
        self.problem.matrix()
    }

    fn correct(&mut self, du: &[f64], _residual: f64) -> Result<bool, AttemptError> {
        for (i, &g) in self.problem.free().iter().enumerate() {
            self.state.x[g] += du[i];
        }
        self.problem.model.update_links(&mut self.state.x);
        Ok(true)
    }

    fn singular(&self) -> AttemptError {
        AttemptError::Diverged("the tangent is singular: is rigid-body motion left unconstrained?".into())
    }
}

/// Equilibrium at one load factor, in the free coordinates.
struct IncrementSystem<'s, 'p> {
    problem: &'s mut Problem<'p>,
    state: &'s mut State,
    forces: &'s mut Forces,
    zero_v: &'s [f64],
    /// The force the path starts from, held with weight 1 - lambda (continuations only).
    start_force: Option<&'s [f64]>,
    lambda: f64,
    tolerance: f64,
    length: f64,
    /// |f_ext| + |f_int| of the last evaluation, combined: the force scale of the test.
    force_scale: f64,
    /// Set when the last correction was at round-off size (1e-13 of the model size): the
    /// residual has then reached its floating-point floor.
    tiny_step: bool,
}

impl NewtonSystem for IncrementSystem<'_, '_> {
    const RESIDUAL_TEST: bool = true;

    fn residual(&mut self, matrix: bool, rhs: &mut [f64]) -> Result<f64, AttemptError> {
        let s = &mut *self.state;
        let f = &mut *self.forces;
        let tangent = matrix.then_some(TangentWeights::STIFFNESS);
        s.strain_energy = self.problem.internal((&s.x, self.zero_v), tangent, &mut s.eas, &mut f.fi)?;
        let at = LoadPoint { t: 0.0, x: &s.x, inputs: &s.inputs, load_factor: self.lambda };
        self.problem.external(&at, tangent, &mut f.fe)?;
        if let Some(f0) = self.start_force {
            for &g in self.problem.free() {
                f.fe[g] += (1.0 - self.lambda) * f0[g];
            }
            // linked coordinates enter the reduced residual too
            for l in &self.problem.model.links {
                f.fe[l.coord] += (1.0 - self.lambda) * f0[l.coord];
            }
        }
        for (i, &g) in self.problem.free().iter().enumerate() {
            rhs[i] = -(f.fi[g] - f.fe[g]);
        }
        self.problem.model.reduce_links(|g| -(f.fi[g] - f.fe[g]), rhs);
        let rn = rhs.iter().map(|r| r * r).sum::<f64>();
        // force scale: applied loads and the internal forces they balance (reactions too)
        self.force_scale = f.fe.iter().chain(f.fi.iter()).map(|v| v * v).sum::<f64>().sqrt();
        Ok(rn.sqrt())
    }

    fn matrix(&self) -> (&[f64], bool) {
        self.problem.matrix()
    }

    fn residual_converged(&mut self, norm: f64) -> bool {
        norm <= self.tolerance * self.force_scale.max(1e-300) || self.tiny_step
    }

    fn correct(&mut self, dx: &[f64], _residual: f64) -> Result<bool, AttemptError> {
        let mut dmax = 0.0f64;
        for (i, &g) in self.problem.free().iter().enumerate() {
            self.state.x[g] += dx[i];
            dmax = dmax.max(dx[i].abs());
        }
        self.problem.model.update_links(&mut self.state.x);
        self.tiny_step = dmax <= 1e-13 * self.length;
        if dmax > 10.0 * self.length {
            return Err(AttemptError::Diverged(format!("Newton correction {dmax:.3e} m exceeds 10x the model size")));
        }
        Ok(false)
    }

    fn singular(&self) -> AttemptError {
        AttemptError::Diverged("the tangent is singular: is rigid-body motion left unconstrained?".into())
    }
}
