//! The analyses over one [`Newton`](newton::Newton) driver: HHT-alpha time integration with
//! step cut-back and rollback ([`hht`]), and load-stepped nonlinear statics ([`statics`]).
//! Each analysis is a type that owns its buffers and works on a [`Context`]: the discrete
//! problem, the driver, the state and the work counters.

pub(crate) mod hht;
pub mod modal;
pub(crate) mod newton;
pub(crate) mod path;
pub(crate) mod statics;

use crate::assembly::{AssemblyError, LoadPoint};
use crate::linsolve::LinearError;
use crate::memory::{try_copy, try_vec, AllocError};
use crate::model::{Analysis, Dof, Model};
use crate::problem::Problem;
use newton::Newton;

/// Everything that defines where a simulation is: enough to roll back a failed step or to
/// save and restore the FMU state.
#[derive(Debug, Default, PartialEq)]
pub struct State {
    /// Time (s); in a static solve, the load factor.
    pub t: f64,
    /// Coordinates (positions m, gradients 1), velocities, accelerations: all `6 n` of them.
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    /// EAS parameters, element-major, 5 per layer.
    pub eas: Vec<[f64; 5]>,
    /// f_int - f_ext at the current state (HHT's alpha term), all coordinates.
    pub prev_force: Vec<f64>,
    /// Reactions (M a + f_int - f_ext) at the current state, all coordinates (zero on free ones).
    pub reactions: Vec<f64>,
    /// Elastic strain energy at the current state (J).
    pub strain_energy: f64,
    /// Values of the model's inputs (FMU inputs), in `Model::inputs` order: the values the
    /// next `advance` moves to.
    pub inputs: Vec<f64>,
    /// Input values in effect at the current time `t`. Every input moves linearly from these to
    /// `inputs` across the next `advance` (equal values hold it); after it they are equal.
    pub inputs_prev: Vec<f64>,
    /// The internal step the controller will try next (s).
    pub h_next: f64,
    /// Successful steps since the last cut-back or step increase: after 4 of them a reduced
    /// step doubles back towards the scene's dt (kept across `advance` calls, so one step per
    /// output row or communication step regrows too).
    pub good_steps: usize,
    /// With error control: the largest displacement from the reference configuration seen so
    /// far over the free position coordinates (m), the scale the error tolerance is relative
    /// to. Zero without error control.
    pub response_scale: f64,
    /// The accelerations of the two steps before the current one (a_{n-1}, a_{n-2}), all
    /// coordinates, for the HHT predictor: `past_steps` of them (0 to 2) were taken with the
    /// step `past_h` (s) that the current one was.
    pub past_a: [Vec<f64>; 2],
    pub past_steps: usize,
    pub past_h: f64,
    /// Whether the last step's accelerations were closer to the period-two extrapolation
    /// a_{n-1} + (a_n - a_{n-2}) of the ones before it than to a_n (the HHT predictor).
    pub period_two: bool,
}

impl Clone for State {
    fn clone(&self) -> Self {
        let mut s = State::default();
        s.clone_from(self);
        s
    }

    /// Copies into the existing buffers (no allocation once the sizes match): rollback copies
    /// are taken every step.
    fn clone_from(&mut self, o: &Self) {
        self.t = o.t;
        self.x.clone_from(&o.x);
        self.v.clone_from(&o.v);
        self.a.clone_from(&o.a);
        self.eas.clone_from(&o.eas);
        self.prev_force.clone_from(&o.prev_force);
        self.reactions.clone_from(&o.reactions);
        self.strain_energy = o.strain_energy;
        self.inputs.clone_from(&o.inputs);
        self.inputs_prev.clone_from(&o.inputs_prev);
        self.h_next = o.h_next;
        self.good_steps = o.good_steps;
        self.response_scale = o.response_scale;
        self.past_a[0].clone_from(&o.past_a[0]);
        self.past_a[1].clone_from(&o.past_a[1]);
        self.past_steps = o.past_steps;
        self.past_h = o.past_h;
        self.period_two = o.period_two;
    }
}

impl State {
    /// The state at rest in the reference configuration, at t = 0 with zero inputs; the first
    /// internal step is the scene's dt.
    pub(crate) fn initial(model: &Model) -> Result<State, AllocError> {
        let ndof = model.ndof();
        let h0 = match &model.analysis {
            Analysis::Dynamic(d) => d.dt,
            Analysis::Static(_) | Analysis::Modal(_) => 1.0,
        };
        let what = "state vectors";
        Ok(State {
            t: 0.0,
            x: model.reference_state(),
            v: try_vec(ndof, 0.0, what)?,
            a: try_vec(ndof, 0.0, what)?,
            eas: try_vec(model.elements.len() * model.section.layers.len(), [0.0; 5], what)?,
            prev_force: try_vec(ndof, 0.0, what)?,
            reactions: try_vec(ndof, 0.0, what)?,
            strain_energy: 0.0,
            inputs: vec![0.0; model.inputs.len()],
            inputs_prev: vec![0.0; model.inputs.len()],
            h_next: h0,
            good_steps: 0,
            response_scale: 0.0,
            past_a: [try_vec(ndof, 0.0, what)?, try_vec(ndof, 0.0, what)?],
            past_steps: 0,
            past_h: 0.0,
            period_two: false,
        })
    }

    /// A copy whose large buffers are allocated fallibly (the rollback copies of an analysis).
    pub(crate) fn try_clone(&self) -> Result<State, AllocError> {
        let what = "rollback copies of the state";
        Ok(State {
            x: try_copy(&self.x, what)?,
            v: try_copy(&self.v, what)?,
            a: try_copy(&self.a, what)?,
            eas: try_copy(&self.eas, what)?,
            prev_force: try_copy(&self.prev_force, what)?,
            reactions: try_copy(&self.reactions, what)?,
            inputs: self.inputs.clone(),
            inputs_prev: self.inputs_prev.clone(),
            past_a: [try_copy(&self.past_a[0], what)?, try_copy(&self.past_a[1], what)?],
            ..*self
        })
    }
}

/// Counters of the work done.
#[derive(Debug, Default, PartialEq)]
pub struct Stats {
    pub steps: usize,
    pub newton_iterations: usize,
    pub factorizations: usize,
    pub cutbacks: usize,
    /// Steps refused by the error control (retried with a smaller step).
    pub rejected_steps: usize,
    pub element_evaluations: usize,
    /// Newton residual norms of the last solve (for logs and convergence checks).
    pub last_residuals: Vec<f64>,
    /// Wall time (s) in element/force evaluation and assembly, numeric factorization, solves.
    pub time_assembly: f64,
    pub time_factor: f64,
    pub time_solve: f64,
}

impl Clone for Stats {
    fn clone(&self) -> Self {
        let mut s = Stats::default();
        s.clone_from(self);
        s
    }

    /// Into the existing residual buffer (the FMU keeps a copy per step for rollback).
    fn clone_from(&mut self, o: &Self) {
        self.steps = o.steps;
        self.newton_iterations = o.newton_iterations;
        self.factorizations = o.factorizations;
        self.cutbacks = o.cutbacks;
        self.rejected_steps = o.rejected_steps;
        self.element_evaluations = o.element_evaluations;
        self.last_residuals.clone_from(&o.last_residuals);
        self.time_assembly = o.time_assembly;
        self.time_factor = o.time_factor;
        self.time_solve = o.time_solve;
    }
}

/// Why a solve failed.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveError {
    /// Newton did not converge and the step cannot be cut further.
    NoConvergence { t: f64, h: f64, reason: String },
    /// A static load increment could not be completed.
    StaticFailed { load_factor: f64, reason: String },
    /// The internal step is below the resolution of f64 at the current time (`t + h == t`):
    /// the time could not advance (a start time far from 0 with a small step size).
    TimeResolution { t: f64, h: f64 },
    /// The scene's analysis does not fit the call (e.g. `step` on a static scene).
    WrongAnalysis(&'static str),
    /// A modal analysis failed.
    Modal(modal::ModalError),
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveError::NoConvergence { t, h, reason } => {
                write!(f, "step from t = {t} s failed at the minimum step {h:.3e} s: {reason}")
            }
            SolveError::StaticFailed { load_factor, reason } => {
                write!(f, "static solve stopped at load factor {load_factor:.6}: {reason}")
            }
            SolveError::TimeResolution { t, h } => write!(
                f,
                "the time cannot advance: at t = {t} s a step of {h:e} s is below the resolution of a \
                 64-bit float (t + h == t); start nearer t = 0 or use a larger step"
            ),
            SolveError::WrongAnalysis(s) => write!(f, "{s}"),
            SolveError::Modal(e) => write!(f, "{e}"),
        }
    }
}
impl std::error::Error for SolveError {}

/// A failure inside one Newton attempt (the caller cuts back and retries).
#[derive(Clone, Debug)]
pub(crate) enum AttemptError {
    Assembly(AssemblyError),
    Linear(LinearError),
    /// Newton used up its iterations; the residual norms of the attempt.
    Iterations {
        max: usize,
        residuals: Vec<f64>,
    },
    Diverged(String),
}

impl From<AssemblyError> for AttemptError {
    fn from(e: AssemblyError) -> Self {
        AttemptError::Assembly(e)
    }
}

impl std::fmt::Display for AttemptError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AttemptError::Assembly(e) => write!(f, "{e}"),
            AttemptError::Linear(e) => write!(f, "{e}"),
            AttemptError::Iterations { max, residuals } => write!(
                f,
                "Newton did not converge in {max} iterations (residuals {:?})",
                residuals.iter().map(|r| format!("{r:.2e}")).collect::<Vec<_>>()
            ),
            AttemptError::Diverged(s) => write!(f, "{s}"),
        }
    }
}

/// What an analysis works on.
pub(crate) struct Context<'a> {
    pub problem: Problem<'a>,
    pub newton: &'a mut Newton,
    pub state: &'a mut State,
    pub stats: &'a mut Stats,
}

/// Force buffers over all coordinates: internal, external, inertial (`M a`).
pub(crate) struct Forces {
    pub fi: Vec<f64>,
    pub fe: Vec<f64>,
    pub ma: Vec<f64>,
}

impl Forces {
    pub fn new(ndof: usize) -> Result<Forces, AllocError> {
        let what = "force vectors";
        Ok(Forces { fi: try_vec(ndof, 0.0, what)?, fe: try_vec(ndof, 0.0, what)?, ma: try_vec(ndof, 0.0, what)? })
    }

    /// Internal forces (and the strain energy, the EAS parameters) and the full external loads
    /// at the state's time, coordinates and velocities, without tangents.
    pub fn evaluate_at(&mut self, cx: &mut Context) -> Result<(), AssemblyError> {
        let s = &mut *cx.state;
        s.strain_energy = cx.problem.internal((&s.x, &s.v), None, &mut s.eas, &mut self.fi)?;
        cx.stats.element_evaluations += 1;
        let at = LoadPoint { t: s.t, x: &s.x, inputs: &s.inputs, load_factor: 1.0 };
        cx.problem.external(&at, None, &mut self.fe)
    }

    /// Books the evaluated forces in the state: with `inertia`, `M a` of the state's
    /// accelerations, the HHT force term `f_int - f_ext` and reactions `M a + f_int - f_ext`;
    /// without (statics), reactions `f_int - f_ext`. Reactions are zero on free coordinates.
    pub fn record(&mut self, problem: &Problem, state: &mut State, inertia: bool) {
        if inertia {
            problem.mass_times(&state.a, &mut self.ma);
        }
        for (g, dof) in problem.dofs().iter().enumerate() {
            if inertia {
                state.prev_force[g] = self.fi[g] - self.fe[g];
            }
            state.reactions[g] = match (dof, inertia) {
                (Dof::Free(_), _) => 0.0,
                (_, true) => self.ma[g] + self.fi[g] - self.fe[g],
                (_, false) => self.fi[g] - self.fe[g],
            };
        }
        // the masters of linked coordinates carry a share of the plane's reaction
        for l in &problem.model.links {
            for &(m, _) in l.masters() {
                state.reactions[m] = self.fi[m] - self.fe[m];
            }
        }
    }
}

/// Weighted RMS norm of `dx` with weights 1 / (reltol |x| + abstol) over the free coordinates.
pub(crate) fn wrms(dx: &[f64], x: &[f64], free: &[usize], reltol: f64, abstol: f64) -> f64 {
    if free.is_empty() {
        return 0.0;
    }
    let mut s = 0.0;
    for (i, &g) in free.iter().enumerate() {
        let w = 1.0 / (reltol * x[g].abs() + abstol);
        s += (dx[i] * w).powi(2);
    }
    (s / free.len() as f64).sqrt()
}
