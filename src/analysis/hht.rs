//! HHT-alpha: unknowns are the new accelerations; Newmark updates with
//! gamma = (1 - 2 alpha)/2, beta = (1 - alpha)^2/4; residual
//! `M a1 + (1 + alpha)(f_int(x1, v1) - f_ext(t1)) - alpha (f_int - f_ext)_n = 0`;
//! Newton matrix `M + (1 + alpha)(gamma h D + beta h^2 K)`.
//!
//! Convergence as in Chrono: |R|_2 < abstol, or WRMS of the acceleration correction with weights
//! 1/(reltol |a_n| + abstol) below 1. Chrono-compatible mode is alpha = 0, zero initial
//! acceleration and one Jacobian per step; the defaults are a Jacobian kept across steps and a
//! consistent initial acceleration. A failed step restores the whole state and is retried with
//! half the step.

use super::newton::{NewtonSettings, NewtonSystem};
use super::{wrms, AttemptError, Context, Forces, SolveError, State};
use crate::assembly::{LoadPoint, TangentWeights};
use crate::memory::{try_copy, try_vec, AllocError};
use crate::model::settings::{InitialAcceleration, JacobianPolicy, TangentKind};
use crate::model::{Dof, DynamicSettings, ErrorControl, HhtSettings, Quantity};
use crate::problem::Problem;

/// The HHT-alpha integrator and its buffers (allocated once: no allocation per step).
pub(crate) struct Hht {
    pub settings: DynamicSettings,
    /// Whether the outputs need a force evaluation at the end of each step (alpha != 0 needs
    /// the force term; reactions and the strain energy are outputs of the final state).
    needs_final_eval: bool,
    /// Start time and length of the current `advance` (for input interpolation).
    hold: (f64, f64),
    /// Rollback copies: the state at the start of `advance`, and before the current step.
    saved: State,
    backup: State,
    forces: Forces,
    /// The step's iterates: coordinates, velocities, accelerations (all coordinates).
    next: Iterate,
    /// Whether the last step tried started from the period-two extrapolation (see
    /// [`Hht::predict`]), and whether the next one must start from a_n instead.
    period_two_used: bool,
    constant_guess: bool,
}

/// The new coordinates, velocities and accelerations of a step.
struct Iterate {
    x1: Vec<f64>,
    v1: Vec<f64>,
    a1: Vec<f64>,
    /// The inputs at the step's end time (moving linearly across the `advance` interval).
    inputs1: Vec<f64>,
}

/// Newmark/HHT coefficients of one step.
#[derive(Clone, Copy)]
struct Coefficients {
    h: f64,
    alpha: f64,
    gamma: f64,
    beta: f64,
    t1: f64,
}

impl Coefficients {
    fn new(alpha: f64, t: f64, h: f64) -> Coefficients {
        Coefficients { h, alpha, gamma: 0.5 - alpha, beta: 0.25 * (1.0 - alpha) * (1.0 - alpha), t1: t + h }
    }

    /// Weights of K and D in the Newton matrix (`symmetric`: the symmetric tangent).
    fn tangent(&self, symmetric: bool) -> TangentWeights {
        let h = self.h;
        TangentWeights {
            ck: (1.0 + self.alpha) * self.beta * h * h,
            cd: (1.0 + self.alpha) * self.gamma * h,
            symmetric,
        }
    }

    /// Newmark position of coordinate `g` from the old state and the new acceleration.
    #[inline]
    fn position(&self, s: &State, a1: f64, g: usize) -> f64 {
        let h = self.h;
        s.x[g] + h * s.v[g] + h * h * ((0.5 - self.beta) * s.a[g] + self.beta * a1)
    }

    /// Newmark velocity of coordinate `g`.
    #[inline]
    fn velocity(&self, s: &State, a1: f64, g: usize) -> f64 {
        s.v[g] + self.h * ((1.0 - self.gamma) * s.a[g] + self.gamma * a1)
    }
}

impl Hht {
    pub fn new(settings: DynamicSettings, model: &crate::model::Model, template: &State) -> Result<Hht, AllocError> {
        let ndof = model.ndof();
        let needs_final_eval = settings.integrator.alpha != 0.0
            || model.reactions_wanted
            || model.outputs.iter().any(|o| {
                matches!(o.quantity, Quantity::ReactionForce | Quantity::ReactionMoment | Quantity::StrainEnergy)
            });
        let what = "integrator vectors";
        Ok(Hht {
            settings,
            needs_final_eval,
            hold: (0.0, 0.0),
            saved: template.try_clone()?,
            backup: template.try_clone()?,
            forces: Forces::new(ndof)?,
            next: Iterate {
                x1: try_copy(&template.x, what)?,
                v1: try_vec(ndof, 0.0, what)?,
                a1: try_vec(ndof, 0.0, what)?,
                inputs1: try_copy(&template.inputs, what)?,
            },
            period_two_used: false,
            constant_guess: false,
        })
    }

    fn integrator(&self) -> &HhtSettings {
        &self.settings.integrator
    }

    /// The initial state: forces at t0, a consistent initial acceleration when asked for
    /// (M_ff a0 = (f_ext - f_int)_f, prescribed accelerations taken as zero), and the force
    /// terms HHT needs.
    pub fn initialize(&mut self, cx: &mut Context) -> Result<(), SolveError> {
        let t = cx.state.t;
        let fail = |e: String| SolveError::NoConvergence { t, h: 0.0, reason: format!("initial state: {e}") };
        self.forces.evaluate_at(cx).map_err(|e| fail(format!("{e}")))?;
        if self.integrator().initial_acceleration == InitialAcceleration::Consistent {
            let (fi, fe, free) = (&self.forces.fi, &self.forces.fe, cx.problem.free());
            let fill = |rhs: &mut [f64]| {
                for (i, &g) in free.iter().enumerate() {
                    rhs[i] = fe[g] - fi[g];
                }
            };
            let a0 = cx
                .newton
                .solve_linear((cx.problem.mass_matrix(), true), fill, cx.stats)
                .map_err(|e| fail(format!("mass matrix: {e}")))?;
            for (i, &g) in cx.problem.free().iter().enumerate() {
                cx.state.a[g] = a0[i];
            }
        }
        self.forces.record(&cx.problem, cx.state, true);
        Ok(())
    }

    /// Advances the time by `dt` (s), covering it by internal steps of at most the scene's step
    /// size, cutting back on failure. On error the state is left exactly as it was.
    pub fn advance(&mut self, cx: &mut Context, dt: f64) -> Result<(), SolveError> {
        self.saved.clone_from(cx.state);
        let t_end = cx.state.t + dt;
        self.hold = (cx.state.t, dt);
        let h_nominal = self.settings.dt;
        while cx.state.t < t_end - 1e-12 * h_nominal.max(t_end.abs() * 1e-3) {
            let h = self.step_to_take(cx.state.h_next, t_end - cx.state.t);
            // the time must advance: at a large t a small step vanishes in rounding
            if cx.state.t + h <= cx.state.t {
                let t = cx.state.t;
                cx.state.clone_from(&self.saved);
                return Err(SolveError::TimeResolution { t, h });
            }
            if let Err(e) = self.step_with_cutback(cx, h) {
                cx.state.clone_from(&self.saved);
                return Err(e);
            }
        }
        cx.state.t = t_end.max(cx.state.t);
        cx.state.inputs_prev.clone_from(&cx.state.inputs);
        Ok(())
    }

    /// The next internal step (s) from the proposal `h_next` and the time left to the end of
    /// the `advance`: at most the scene's dt, clipped to land on the end. With error control a
    /// remainder shorter than two steps is split in two equal steps (no sliver step at the end);
    /// the proposal itself is kept for the next interval.
    fn step_to_take(&self, h_next: f64, remaining: f64) -> f64 {
        let h = h_next.min(self.settings.dt);
        if remaining < h * (1.0 + 1e-9) {
            remaining
        } else if self.integrator().error_control.is_some() && remaining < 2.0 * h {
            0.5 * remaining
        } else {
            h
        }
    }

    /// One internal step of at most `h`, halved on failure down to the minimum step; regrows
    /// a cut-back step after successes. With error control the step is also refused and
    /// retried smaller while its error estimate exceeds 1, and the controller sets the next
    /// step.
    fn step_with_cutback(&mut self, cx: &mut Context, mut h: f64) -> Result<(), SolveError> {
        let h_nominal = self.settings.dt;
        let reuse = self.integrator().jacobian == JacobianPolicy::Reuse;
        let proposed = cx.state.h_next.min(h_nominal);
        let mut refused = false;
        loop {
            self.backup.clone_from(cx.state);
            let mut result = self.try_step(cx, h);
            if result.is_err() && self.period_two_used {
                // the period-two guess may have led Newton astray: retry once from a_n
                cx.state.clone_from(&self.backup);
                self.constant_guess = true;
                result = self.try_step(cx, h);
                self.constant_guess = false;
            }
            if result.is_err() && reuse && cx.newton.has_kept() {
                // the kept matrix may be too old: retry once with a fresh one
                cx.state.clone_from(&self.backup);
                cx.newton.forget();
                result = self.try_step(cx, h);
            }
            match (result, self.integrator().error_control) {
                (Ok(()), Some(ec)) => {
                    let err = self.error_estimate(cx, h, &ec);
                    if err <= 1.0 {
                        cx.stats.steps += 1;
                        let step = Taken { h, proposed, refused };
                        cx.state.h_next = self.controller().next_step(&step, err);
                        return Ok(());
                    }
                    cx.state.clone_from(&self.backup);
                    cx.stats.rejected_steps += 1;
                    refused = true;
                    h *= self.controller().retry_factor(err);
                    if h < self.integrator().min_step {
                        let reason = format!("the error estimate {err:.3e} stays above 1");
                        return Err(SolveError::NoConvergence { t: cx.state.t, h, reason });
                    }
                }
                (Ok(()), None) => {
                    cx.stats.steps += 1;
                    cx.state.good_steps += 1;
                    // regrow a cut-back step (from h_next: a short final step of an interval
                    // must not shrink it)
                    if cx.state.h_next < h_nominal && cx.state.good_steps >= 4 {
                        cx.state.h_next = (2.0 * cx.state.h_next).min(h_nominal);
                        cx.state.good_steps = 0;
                    }
                    return Ok(());
                }
                (Err(e), _) => {
                    cx.state.clone_from(&self.backup);
                    cx.newton.forget();
                    cx.stats.cutbacks += 1;
                    cx.state.good_steps = 0;
                    refused = true;
                    h *= 0.5;
                    if h < self.integrator().min_step {
                        return Err(SolveError::NoConvergence { t: cx.state.t, h: 2.0 * h, reason: format!("{e}") });
                    }
                    cx.state.h_next = h;
                }
            }
        }
    }

    /// The step-size controller of error-controlled stepping.
    fn controller(&self) -> Controller {
        Controller { h_max: self.settings.dt, h_min: self.integrator().min_step }
    }

    /// The local error estimate of the step of size `h` just taken (the state holds its end,
    /// `next.a1` the accelerations at its start), in the norm of the error control: up to 1
    /// accepts the step. Updates the state's response scale with the new displacements.
    ///
    /// With j = da/dt (m/s^3), HHT's accelerations satisfy the equation of motion at
    /// t_{n+1} + alpha h, so a_n = a(t_n) + alpha h j + O(h^2), and the local error of the
    /// Newmark position update is e = (beta - 1/6 + alpha/2) h^3 j = (1/12 + alpha^2/4) h^2
    /// (a_{n+1} - a_n) + O(h^4) (beta = (1 - alpha)^2/4; 1/12 at alpha = 0). It is filtered
    /// through the step's Newton matrix S = M + (1 + alpha)(gamma h D + beta h^2 K):
    /// e_f = S^-1 M e keeps the error of the modes the step resolves (omega h << 1) and damps
    /// that of the stiff modes it does not follow, whose actual error is bounded by their small
    /// amplitude (the raw estimate overstates it by (omega h)^2). The estimate is the RMS over
    /// the free position coordinates of e_f / (`tolerance` (h / horizon) scale), with the
    /// scale the largest displacement seen so far and at least the floor: the local errors of
    /// a whole run then add up to about `tolerance` times the response's scale. Gradient
    /// coordinates are left out: their error follows from the positions', and the sudden
    /// local bending at a point load would otherwise hold the step small for long.
    fn error_estimate(&mut self, cx: &mut Context, h: f64, ec: &ErrorControl) -> f64 {
        let allowed = ec.tolerance * (h / ec.horizon).min(1.0) * self.update_scale(cx).max(ec.floor);
        let alpha = self.integrator().alpha;
        let c = (1.0 / 12.0 + 0.25 * alpha * alpha) * h * h;
        // e into next.x1 and M e into next.v1 (both scratch once the step is taken)
        let n = &mut self.next;
        n.x1.fill(0.0);
        for &g in cx.problem.free() {
            n.x1[g] = c * (cx.state.a[g] - n.a1[g]);
        }
        cx.problem.mass_times(&n.x1, &mut n.v1);
        let free = cx.problem.free();
        let me = &n.v1;
        let fill = |rhs: &mut [f64]| {
            for (i, &g) in free.iter().enumerate() {
                rhs[i] = me[g];
            }
        };
        let Ok(filtered) = cx.newton.solve_factorized(fill, cx.stats) else { return f64::INFINITY };
        let (mut sum, mut count) = (0.0, 0usize);
        for (i, &g) in free.iter().enumerate() {
            if g % 6 < 3 {
                sum += (filtered[i] / allowed).powi(2);
                count += 1;
            }
        }
        if count == 0 {
            return 0.0;
        }
        (sum / count as f64).sqrt()
    }

    /// Raises the state's response scale to the largest displacement from the reference
    /// configuration of a free position coordinate at the step's end (m); returns it.
    fn update_scale(&self, cx: &mut Context) -> f64 {
        let mesh = &cx.problem.model.mesh;
        let s = &mut *cx.state;
        for &g in cx.problem.free() {
            let (node, k) = (g / 6, g % 6);
            if k < 3 {
                s.response_scale = s.response_scale.max((s.x[g] - mesh.positions[node][k]).abs());
            }
        }
        s.response_scale
    }

    /// The predictor: a1 = a, or the period-two extrapolation a_{n-1} + (a - a_{n-2}) when it
    /// predicted the last step better (see [`Hht::remember`]; a step that fails from it is
    /// retried from a1 = a before it is cut back); the inputs at the step's end
    /// (every input moves linearly from `inputs_prev` to `inputs` across the `advance`
    /// interval), prescribed coordinates from their motion and the accelerations that reach them.
    fn predict(&mut self, problem: &Problem, s: &State, c: &Coefficients) {
        let n = &mut self.next;
        n.a1.copy_from_slice(&s.a);
        // not with error control, whose steps change and whose measured errors it moved
        self.period_two_used = !self.constant_guess
            && self.settings.integrator.error_control.is_none()
            && s.period_two
            && s.past_steps == 2
            && same_step(s.past_h, c.h);
        if self.period_two_used {
            let [p1, p2] = &s.past_a;
            for &g in problem.free() {
                n.a1[g] = p1[g] + (s.a[g] - p2[g]);
            }
        }
        n.x1.copy_from_slice(&s.x);
        let (ta, span) = self.hold;
        let f = if span > 0.0 { ((c.t1 - ta) / span).clamp(0.0, 1.0) } else { 1.0 };
        for ((u1, a), b) in n.inputs1.iter_mut().zip(&s.inputs_prev).zip(&s.inputs) {
            // exactly the end value at the end (no rounding of a + 1 (b - a))
            *u1 = if f == 1.0 { *b } else { a + f * (b - a) };
        }
        if problem.has_motions() {
            problem.apply_motions(c.t1, &n.inputs1, &mut n.x1);
        }
        let (h, beta) = (c.h, c.beta);
        for (g, dof) in problem.dofs().iter().enumerate() {
            match dof {
                // linked coordinates (oblique symmetry planes) are refused in dynamics
                Dof::Fixed | Dof::Linked(_) => n.a1[g] = 0.0,
                Dof::Prescribed(_) => {
                    n.a1[g] = (n.x1[g] - s.x[g] - h * s.v[g] - h * h * (0.5 - beta) * s.a[g]) / (beta * h * h);
                }
                Dof::Free(_) => {}
            }
        }
    }

    /// One HHT step of size `h`; on error the caller restores the state.
    fn try_step(&mut self, cx: &mut Context, h: f64) -> Result<(), AttemptError> {
        let c = Coefficients::new(self.integrator().alpha, cx.state.t, h);
        self.predict(&cx.problem, cx.state, &c);
        let hs = &self.settings.integrator;
        let newton = NewtonSettings {
            max_iterations: hs.max_iterations,
            every_iteration: hs.jacobian == JacobianPolicy::EveryIteration,
            matrix_key: h,
            reuse_kept: hs.jacobian == JacobianPolicy::Reuse,
        };
        let mut sys = StepSystem {
            problem: &mut cx.problem,
            state: cx.state,
            next: &mut self.next,
            forces: &mut self.forces,
            c,
            settings: hs,
        };
        let solved = cx.newton.solve(&mut sys, &newton, cx.stats);
        // a slow solve (converged or out of iterations) refreshes the kept matrix next time
        let finished = matches!(solved, Ok(_) | Err(AttemptError::Iterations { .. }));
        if newton.reuse_kept && finished && cx.stats.last_residuals.len() > hs.reuse_iterations {
            cx.newton.forget();
        }
        solved?;
        self.finish_step(cx, &c)
    }

    /// The new state from the converged accelerations, and its forces when the outputs or the
    /// next step need them.
    fn finish_step(&mut self, cx: &mut Context, c: &Coefficients) -> Result<(), AttemptError> {
        Self::remember(cx.state, &self.next.a1, cx.problem.free(), c.h);
        let n = &mut self.next;
        for (g, dof) in cx.problem.dofs().iter().enumerate() {
            if matches!(dof, Dof::Free(_)) {
                n.x1[g] = c.position(cx.state, n.a1[g], g);
            }
            if !matches!(dof, Dof::Fixed) {
                n.v1[g] = c.velocity(cx.state, n.a1[g], g);
            }
        }
        std::mem::swap(&mut cx.state.x, &mut n.x1);
        std::mem::swap(&mut cx.state.v, &mut n.v1);
        std::mem::swap(&mut cx.state.a, &mut n.a1);
        cx.state.t = c.t1;
        if self.needs_final_eval {
            self.forces.evaluate_at(cx)?;
            self.forces.record(&cx.problem, cx.state, true);
        }
        Ok(())
    }
}

impl Hht {
    /// Keeps the accelerations a_n of the state `s` that the step of size `h` to `a1` leaves,
    /// and whether `a1` was closer (over the free coordinates `free`) to the period-two
    /// extrapolation a_{n-1} + (a_n - a_{n-2}) than to a_n. With alpha = 0 the trapezoidal rule
    /// does not damp the highest modes, which a sudden load or a zero initial acceleration
    /// excites: the accelerations then flip sign from step to step (on the Chrono-compatible
    /// Iso plate by about 130 m/s^2 at every step), and a_n is a poor first guess. A step of
    /// another size starts the history anew. Allocates nothing.
    fn remember(s: &mut State, a1: &[f64], free: &[usize], h: f64) {
        if !same_step(s.past_h, h) {
            s.past_steps = 0;
            s.past_h = h;
        }
        if s.past_steps == 2 {
            let [p1, p2] = &s.past_a;
            let (mut constant, mut period_two) = (0.0, 0.0);
            for &g in free {
                constant += (a1[g] - s.a[g]).powi(2);
                period_two += (a1[g] - (p1[g] + (s.a[g] - p2[g]))).powi(2);
            }
            s.period_two = period_two < constant;
        } else {
            s.period_two = false;
        }
        s.past_a.swap(0, 1);
        s.past_a[0].copy_from_slice(&s.a);
        s.past_steps = (s.past_steps + 1).min(2);
    }
}

/// Whether two step sizes (s) are the same step (up to the rounding of the step's end time).
fn same_step(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs()
}

/// One step's nonlinear system in the new accelerations.
struct StepSystem<'s, 'p> {
    problem: &'s mut Problem<'p>,
    state: &'s mut State,
    next: &'s mut Iterate,
    forces: &'s mut Forces,
    c: Coefficients,
    settings: &'s HhtSettings,
}

impl NewtonSystem for StepSystem<'_, '_> {
    const RESIDUAL_TEST: bool = false;

    fn residual(&mut self, matrix: bool, rhs: &mut [f64]) -> Result<f64, AttemptError> {
        let (s, n, c) = (&mut *self.state, &mut *self.next, self.c);
        for (g, dof) in self.problem.dofs().iter().enumerate() {
            if matches!(dof, Dof::Fixed) {
                n.v1[g] = 0.0;
                continue;
            }
            if matches!(dof, Dof::Free(_)) {
                n.x1[g] = c.position(s, n.a1[g], g);
            }
            n.v1[g] = c.velocity(s, n.a1[g], g);
        }
        let tangent = matrix.then(|| c.tangent(self.settings.tangent == TangentKind::Symmetric));
        let f = &mut *self.forces;
        s.strain_energy = self.problem.internal((&n.x1, &n.v1), tangent, &mut s.eas, &mut f.fi)?;
        let at = LoadPoint { t: c.t1, x: &n.x1, inputs: &n.inputs1, load_factor: 1.0 };
        self.problem.external(&at, tangent, &mut f.fe)?;
        self.problem.mass_times(&n.a1, &mut f.ma);
        let mut rn = 0.0f64;
        for (i, &g) in self.problem.free().iter().enumerate() {
            let r = f.ma[g] + (1.0 + c.alpha) * (f.fi[g] - f.fe[g]) - c.alpha * s.prev_force[g];
            rhs[i] = -r;
            rn += r * r;
        }
        if matrix {
            self.problem.add_mass(self.settings.tangent == TangentKind::Symmetric);
        }
        Ok(rn.sqrt())
    }

    fn matrix(&self) -> (&[f64], bool) {
        self.problem.matrix()
    }

    fn correct(&mut self, da: &[f64], residual: f64) -> Result<bool, AttemptError> {
        for (i, &g) in self.problem.free().iter().enumerate() {
            self.next.a1[g] += da[i];
        }
        // Chrono's test: |R|_2 < abstol, or the WRMS norm of the acceleration correction with
        // weights 1/(reltol |a_n| + abstol) below 1.
        let s = self.settings;
        let err = wrms(da, &self.state.a, self.problem.free(), s.reltol, s.abstol);
        if !err.is_finite() {
            return Err(AttemptError::Diverged("non-finite correction".into()));
        }
        Ok(residual < s.abstol || err <= 1.0)
    }

    fn singular(&self) -> AttemptError {
        AttemptError::Diverged("linear solve gave non-finite values".into())
    }
}

/// A step the error control accepted.
struct Taken {
    /// Its size (s).
    h: f64,
    /// The step the controller had proposed for it (s): larger when the step was shortened to
    /// land on the end of the `advance`.
    proposed: f64,
    /// Whether a larger try of it was refused (by the error estimate or by Newton).
    refused: bool,
}

/// The step-size controller: the error estimate of a step of size h goes as h^2 (a local
/// error of order h^3 per unit step h), so the step that gives an estimate of 1 is
/// h err^(-1/2), taken with a safety factor and limited in its change per step.
struct Controller {
    /// The largest step, the scene's dt (s).
    h_max: f64,
    /// The smallest step (s).
    h_min: f64,
}

impl Controller {
    const SAFETY: f64 = 0.9;
    /// Most growth of the step per step.
    const GROW_MAX: f64 = 2.0;
    /// Most reduction of the step per step or retry.
    const SHRINK_MIN: f64 = 0.2;
    /// A growth below this is not taken (a kept Newton matrix stays valid).
    const DEADBAND: f64 = 1.2;

    /// The controller's ideal factor for the step size.
    fn ideal(err: f64) -> f64 {
        if err > 0.0 {
            Self::SAFETY / err.sqrt()
        } else {
            Self::GROW_MAX
        }
    }

    /// The factor for the retry of a step refused with estimate `err` (> 1 or not finite).
    fn retry_factor(&self, err: f64) -> f64 {
        if err.is_finite() {
            Self::ideal(err).clamp(Self::SHRINK_MIN, Self::SAFETY)
        } else {
            Self::SHRINK_MIN
        }
    }

    /// The step (s) to try after the accepted step `step` with estimate `err` (<= 1). After a
    /// refusal the step does not grow; after a step shortened to land on the end of the
    /// `advance` the proposal is kept unless the estimate asks for less.
    fn next_step(&self, step: &Taken, err: f64) -> f64 {
        let f = Self::ideal(err);
        let h = if step.refused {
            step.h * f.clamp(Self::SHRINK_MIN, 1.0)
        } else if step.h < step.proposed {
            step.proposed.min(step.h * f.max(Self::SHRINK_MIN))
        } else if f < 1.0 {
            step.h * f.max(Self::SHRINK_MIN)
        } else if f < Self::DEADBAND {
            step.h
        } else {
            step.h * f.min(Self::GROW_MAX)
        };
        h.clamp(self.h_min, self.h_max)
    }
}
