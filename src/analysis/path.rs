//! Arc-length path following (Crisfield): the load factor is an unknown, and each increment
//! moves a fixed distance along the equilibrium path, |du|^2 + psi^2 dlambda^2 |f|^2 = dl^2
//! (psi = 0 cylindrical, 1 spherical), so the path is followed past limit points and through
//! snap-backs. Every Newton iteration solves the tangent for the residual and for the
//! reference load (two right-hand sides, one factorization of the one driver) and picks the
//! root of the constraint's quadratic nearest the previous direction. The predictor's sign
//! follows the previous increment (its work on the tangent response); the arc length adapts by
//! sqrt(desired / iterations) and halves on failure.

use super::newton::{NewtonSettings, NewtonSystem};
use super::{AttemptError, Context, Forces, SolveError, State};
use crate::assembly::{LoadPoint, TangentWeights};
use crate::memory::{try_vec, AllocError};
use crate::model::settings::ArcLengthSettings;
use crate::model::{Model, StaticSettings};
use crate::problem::Problem;

/// One converged arc-length increment: its load factor and Newton iterations.
pub(crate) struct ArcStep {
    pub load_factor: f64,
    pub iterations: usize,
}

/// The arc-length control and its buffers.
pub(crate) struct ArcLength {
    pub settings: ArcLengthSettings,
    /// The reference load f(lambda = 1) over all coordinates.
    fhat: Vec<f64>,
    /// The increment being solved and the last converged one (reduced coordinates).
    du: Vec<f64>,
    du_prev: Vec<f64>,
    dlam_prev: f64,
    /// The arc length (None before the first increment sets it) and the first one.
    arc: Option<f64>,
    arc0: f64,
    pub lambda: f64,
    pub increments: usize,
    /// Displacement control: the driven coordinate's displacement reached so far (m).
    done: f64,
}

impl ArcLength {
    pub fn new(settings: ArcLengthSettings, model: &Model) -> Result<ArcLength, AllocError> {
        let n = model.free.len();
        let what = "arc-length vectors";
        Ok(ArcLength {
            settings,
            fhat: try_vec(model.ndof(), 0.0, what)?,
            du: try_vec(n, 0.0, what)?,
            du_prev: try_vec(n, 0.0, what)?,
            dlam_prev: 0.0,
            arc: None,
            arc0: 0.0,
            lambda: 0.0,
            increments: 0,
            done: 0.0,
        })
    }

    /// Back to the start of the path.
    pub fn start(&mut self) {
        self.arc = None;
        self.lambda = 0.0;
        self.increments = 0;
        self.done = 0.0;
        self.dlam_prev = 0.0;
        self.du_prev.fill(0.0);
    }

    /// Whether a stop criterion of the settings (increments, load factor) is met.
    pub fn finished(&self) -> bool {
        if self.increments >= self.settings.max_increments {
            return true;
        }
        match self.settings.driven {
            Some((_, target)) => self.done.abs() >= target.abs() * (1.0 - 1e-12),
            None => self.lambda >= self.settings.max_load_factor,
        }
    }

    /// The next converged increment, cutting the arc length back on failure (the state is
    /// restored from `backup`).
    pub fn next(
        &mut self,
        cx: &mut Context,
        st: &StaticSettings,
        (forces, backup, zero_v, length): (&mut Forces, &mut State, &[f64], f64),
    ) -> Result<Option<ArcStep>, SolveError> {
        if self.finished() {
            return Ok(None);
        }
        loop {
            backup.clone_from(cx.state);
            let lambda0 = self.lambda;
            match self.attempt(cx, st, forces, zero_v, length) {
                Ok(iterations) => {
                    self.increments += 1;
                    cx.state.t = self.lambda;
                    cx.stats.steps += 1;
                    forces.record(&cx.problem, cx.state, false);
                    self.du_prev.copy_from_slice(&self.du);
                    self.dlam_prev = self.lambda - lambda0;
                    let (arc, arc0) = (self.arc.unwrap_or(0.0), self.arc0.abs());
                    let ratio = (self.settings.desired_iterations as f64 / iterations.max(1) as f64).sqrt();
                    let size =
                        (arc.abs() * ratio.min(2.0)).clamp(st.min_increment * arc0, self.settings.max_ratio * arc0);
                    let mut next = size.copysign(arc);
                    if let Some((c, target)) = self.settings.driven {
                        // the driven displacement stops at its target
                        self.done += self.du[c];
                        if (self.done + next).abs() > target.abs() {
                            next = target - self.done;
                        }
                    }
                    self.arc = Some(next);
                    return Ok(Some(ArcStep { load_factor: self.lambda, iterations }));
                }
                Err(e) => {
                    cx.state.clone_from(backup);
                    self.lambda = lambda0;
                    cx.stats.cutbacks += 1;
                    let Some(arc) = self.arc else {
                        return Err(SolveError::StaticFailed { load_factor: lambda0, reason: format!("{e}") });
                    };
                    self.arc = Some(0.5 * arc);
                    if 0.5 * arc.abs() < st.min_increment * self.arc0.abs() {
                        return Err(SolveError::StaticFailed {
                            load_factor: lambda0,
                            reason: format!("arc length cut below min_increment of the first: {e}"),
                        });
                    }
                }
            }
        }
    }

    fn attempt(
        &mut self,
        cx: &mut Context,
        st: &StaticSettings,
        forces: &mut Forces,
        zero_v: &[f64],
        length: f64,
    ) -> Result<usize, AttemptError> {
        self.du.fill(0.0);
        cx.state.v.fill(0.0);
        let settings = NewtonSettings {
            max_iterations: st.max_iterations,
            every_iteration: true,
            matrix_key: 0.0,
            reuse_kept: false,
        };
        let first = 1.0 / st.load_steps as f64;
        let mut sys = PathSystem {
            problem: &mut cx.problem,
            state: cx.state,
            forces,
            zero_v,
            path: self,
            dlam: 0.0,
            fn2: 0.0,
            first,
            iterations: 0,
            tolerance: st.tolerance,
            length,
            force_scale: 0.0,
            tiny_step: false,
        };
        cx.newton.solve(&mut sys, &settings, cx.stats)
    }
}

/// Equilibrium and the arc-length constraint of one increment.
struct PathSystem<'s, 'p> {
    problem: &'s mut Problem<'p>,
    state: &'s mut State,
    forces: &'s mut Forces,
    zero_v: &'s [f64],
    path: &'s mut ArcLength,
    /// The load-factor increment so far.
    dlam: f64,
    /// |f|^2 of the reduced reference load.
    fn2: f64,
    /// The first increment's load factor (sets the first arc length).
    first: f64,
    iterations: usize,
    tolerance: f64,
    length: f64,
    force_scale: f64,
    tiny_step: bool,
}

impl PathSystem<'_, '_> {
    /// The load-factor correction of a predictor (`iterations == 0`) or corrector.
    fn load_correction(&mut self, dur: &[f64], dut: &[f64]) -> Result<f64, AttemptError> {
        let psi2 = self.path.settings.psi * self.path.settings.psi;
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        if let Some((c, target)) = self.path.settings.driven {
            return self.driven_correction(c, target, dur, dut);
        }
        let (du, fn2) = (&self.path.du, self.fn2);
        if self.iterations == 0 {
            let denom = (dot(dut, dut) + psi2 * fn2).sqrt().max(1e-300);
            let arc = match self.path.arc {
                Some(a) => a,
                None => {
                    self.path.arc0 = self.first * denom;
                    self.path.arc = Some(self.path.arc0);
                    self.path.arc0
                }
            };
            // the predictor keeps the direction of the previous increment
            let work = dot(&self.path.du_prev, dut) + psi2 * self.path.dlam_prev * fn2;
            let sign = if self.path.increments == 0 || work >= 0.0 { 1.0 } else { -1.0 };
            return Ok(sign * arc / denom);
        }
        let arc = self.path.arc.unwrap_or(0.0);
        let w: f64 = du.iter().zip(dur).map(|(a, b)| (a + b) * (a + b)).sum();
        let a = dot(dut, dut) + psi2 * fn2;
        let b =
            2.0 * (du.iter().zip(dur).zip(dut).map(|((d, r), t)| (d + r) * t).sum::<f64>() + psi2 * self.dlam * fn2);
        let c = w + psi2 * self.dlam * self.dlam * fn2 - arc * arc;
        let disc = b * b - 4.0 * a * c;
        if disc.is_nan() || disc < 0.0 || a <= 0.0 {
            return Err(AttemptError::Diverged("the arc-length constraint has no real root".into()));
        }
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        let roots = [q / a, if q != 0.0 { c / q } else { q / a }];
        // the root whose new increment points most along the current one
        let along = |x: f64| {
            du.iter().zip(dur).zip(dut).map(|((d, r), t)| (d + r + x * t) * d).sum::<f64>()
                + psi2 * (self.dlam + x) * self.dlam * fn2
        };
        Ok(if along(roots[0]) >= along(roots[1]) { roots[0] } else { roots[1] })
    }
}

impl PathSystem<'_, '_> {
    /// Displacement control: the load-factor correction that makes the increment of the
    /// driven coordinate `c` equal the step (the first is `target` / `load_steps`).
    fn driven_correction(&mut self, c: usize, target: f64, dur: &[f64], dut: &[f64]) -> Result<f64, AttemptError> {
        let step = match self.path.arc {
            Some(a) => a,
            None => {
                self.path.arc0 = self.first * target;
                self.path.arc = Some(self.path.arc0);
                self.path.arc0
            }
        };
        if dut[c].abs() <= 1e-300 {
            return Err(AttemptError::Diverged("the load does not move the driven coordinate".into()));
        }
        let so_far = if self.iterations == 0 { 0.0 } else { self.path.du[c] };
        Ok((step - so_far - dur[c]) / dut[c])
    }
}

impl NewtonSystem for PathSystem<'_, '_> {
    const RESIDUAL_TEST: bool = true;
    const SECOND_RHS: bool = true;

    fn residual(&mut self, matrix: bool, rhs: &mut [f64]) -> Result<f64, AttemptError> {
        let s = &mut *self.state;
        let f = &mut *self.forces;
        let tangent = matrix.then_some(TangentWeights::STIFFNESS);
        s.strain_energy = self.problem.internal((&s.x, self.zero_v), tangent, &mut s.eas, &mut f.fi)?;
        let lambda = self.path.lambda;
        let at = LoadPoint { t: 0.0, x: &s.x, inputs: &s.inputs, load_factor: lambda };
        self.problem.external(&at, tangent, &mut f.fe)?;
        let unit = LoadPoint { load_factor: 1.0, ..at };
        self.problem.external(&unit, None, &mut self.path.fhat)?;
        for (i, &g) in self.problem.free().iter().enumerate() {
            rhs[i] = -(f.fi[g] - f.fe[g]);
        }
        self.problem.model.reduce_links(|g| -(f.fi[g] - f.fe[g]), rhs);
        self.force_scale = f.fe.iter().chain(f.fi.iter()).map(|v| v * v).sum::<f64>().sqrt();
        Ok(rhs.iter().map(|r| r * r).sum::<f64>().sqrt())
    }

    fn matrix(&self) -> (&[f64], bool) {
        self.problem.matrix()
    }

    fn second_rhs(&mut self, rhs2: &mut [f64]) {
        let fhat = &self.path.fhat;
        for (i, &g) in self.problem.free().iter().enumerate() {
            rhs2[i] = fhat[g];
        }
        self.problem.model.reduce_links(|g| fhat[g], rhs2);
        self.fn2 = rhs2.iter().map(|v| v * v).sum();
    }

    fn residual_converged(&mut self, norm: f64) -> bool {
        self.iterations > 0 && (norm <= self.tolerance * self.force_scale.max(1e-300) || self.tiny_step)
    }

    fn correct(&mut self, _du: &[f64], _residual: f64) -> Result<bool, AttemptError> {
        Err(AttemptError::Diverged("arc length needs the reference-load solution".into()))
    }

    fn correct_two(&mut self, dur: &[f64], dut: &[f64], _residual: f64) -> Result<bool, AttemptError> {
        let dl = self.load_correction(dur, dut)?;
        let mut dmax = 0.0f64;
        for (i, &g) in self.problem.free().iter().enumerate() {
            let d = dur[i] + dl * dut[i];
            self.state.x[g] += d;
            self.path.du[i] += d;
            dmax = dmax.max(d.abs());
        }
        self.problem.model.update_links(&mut self.state.x);
        self.path.lambda += dl;
        self.dlam += dl;
        self.iterations += 1;
        self.tiny_step = dmax <= 1e-13 * self.length;
        if dmax > 10.0 * self.length {
            return Err(AttemptError::Diverged(format!("Newton correction {dmax:.3e} m exceeds 10x the model size")));
        }
        Ok(false)
    }

    fn singular(&self) -> AttemptError {
        AttemptError::Diverged("the tangent is singular (a bifurcation point, or rigid-body motion)".into())
    }
}
