//! The public solver API: a `Simulation` owns a model, its assembly and linear-solver
//! workspaces and the state; it advances in time (HHT) or solves statically and reports the
//! scene's named outputs. The CLI and the FMI layer are thin users of this type.

use crate::assembly::{Assembly, AssemblyError};
use crate::linsolve::{LinearError, LinearSolver};
use crate::model::{Analysis, Dof, Model, ModelError};
use crate::scene::{DynamicSpec, InitialAcceleration, IntegratorSpec, Quantity, Scene, StaticSpec};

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
    /// Input values in effect at the current time `t`. Forces and moments take the new values
    /// for the whole next `advance` (zero-order hold); prescribed-motion inputs move linearly
    /// from these to `inputs` across it.
    pub inputs_prev: Vec<f64>,
    /// The internal step the controller will try next (s).
    pub h_next: f64,
    /// Successful steps since the last cut-back or step increase: after 4 of them a reduced
    /// step doubles back towards the scene's dt (kept across `advance` calls, so one step per
    /// output row or communication step regrows too).
    pub good_steps: usize,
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
    }
}

/// Counters of the work done.
#[derive(Debug, Default, PartialEq)]
pub struct Stats {
    pub steps: usize,
    pub newton_iterations: usize,
    pub factorizations: usize,
    pub cutbacks: usize,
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
        }
    }
}
impl std::error::Error for SolveError {}

/// A failure inside one Newton attempt (the caller cuts back and retries).
#[derive(Clone, Debug)]
pub(crate) enum AttemptError {
    Assembly(AssemblyError),
    Linear(LinearError),
    Diverged(String),
}

impl std::fmt::Display for AttemptError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AttemptError::Assembly(e) => write!(f, "{e}"),
            AttemptError::Linear(e) => write!(f, "{e}"),
            AttemptError::Diverged(s) => write!(f, "{s}"),
        }
    }
}

/// A running simulation.
pub struct Simulation {
    pub model: Model,
    pub(crate) asm: Assembly,
    pub(crate) lin: LinearSolver,
    pub state: State,
    pub stats: Stats,
    pub(crate) integrator: IntegratorSpec,
    pub(crate) dynamic: Option<DynamicSpec>,
    pub(crate) statics: Option<StaticSpec>,
    /// Whether the outputs need a force evaluation at the end of each step.
    pub(crate) needs_final_eval: bool,
    /// Start time and length of the current `advance` (for input interpolation).
    pub(crate) hold: (f64, f64),
    /// Step size the current factorization was built for (Jacobian reuse); None: stale.
    pub(crate) jac_h: Option<f64>,
    /// Rollback buffers of `advance` (kept to avoid allocating per step).
    pub(crate) saved: State,
    pub(crate) backup: State,
    pub(crate) held_inputs: Vec<f64>,
    // scratch (all-coordinate vectors unless noted)
    pub(crate) fi: Vec<f64>,
    pub(crate) fe: Vec<f64>,
    pub(crate) ma: Vec<f64>,
    pub(crate) x1: Vec<f64>,
    pub(crate) v1: Vec<f64>,
    pub(crate) a1: Vec<f64>,
    /// reduced (free) right-hand side
    pub(crate) rhs: Vec<f64>,
}

impl Simulation {
    /// Builds a simulation from a validated scene: the model, the sparsity pattern, and the
    /// initial state (with a consistent initial acceleration when the integrator asks for it).
    pub fn new(scene: &Scene) -> Result<Simulation, ModelError> {
        let model = Model::new(scene)?;
        Ok(Simulation::from_model(model))
    }

    pub fn from_model(model: Model) -> Simulation {
        let asm = Assembly::new(&model);
        let lin = LinearSolver::new(asm.n, &asm.col_ptr, &asm.row_idx);
        let ndof = model.ndof();
        let nel = model.elements.len();
        let nl = model.section.layers.len();
        let x = model.reference_state();
        let (integrator, dynamic, statics) = match &model.analysis {
            Analysis::Dynamic(d) => (d.integrator.clone(), Some(d.clone()), None),
            Analysis::Static(s) => (IntegratorSpec::default(), None, Some(s.clone())),
        };
        let needs_final_eval = integrator.alpha != 0.0
            || model.outputs.iter().any(|o| {
                matches!(o.quantity, Quantity::ReactionForce | Quantity::ReactionMoment | Quantity::StrainEnergy)
            });
        let h0 = dynamic.as_ref().map(|d| d.dt).unwrap_or(1.0);
        let state = State {
            t: 0.0,
            x: x.clone(),
            v: vec![0.0; ndof],
            a: vec![0.0; ndof],
            eas: vec![[0.0; 5]; nel * nl],
            prev_force: vec![0.0; ndof],
            reactions: vec![0.0; ndof],
            strain_energy: 0.0,
            inputs: vec![0.0; model.inputs.len()],
            inputs_prev: vec![0.0; model.inputs.len()],
            h_next: h0,
            good_steps: 0,
        };
        let n = asm.n;
        let mut sim = Simulation {
            model,
            asm,
            lin,
            saved: state.clone(),
            backup: state.clone(),
            state,
            stats: Stats::default(),
            integrator,
            dynamic,
            statics,
            needs_final_eval,
            hold: (0.0, 0.0),
            jac_h: None,
            held_inputs: Vec::new(),
            fi: vec![0.0; ndof],
            fe: vec![0.0; ndof],
            ma: vec![0.0; ndof],
            x1: x.clone(),
            v1: vec![0.0; ndof],
            a1: vec![0.0; ndof],
            rhs: vec![0.0; n],
        };
        // Initial motion of prescribed sets.
        for k in 0..sim.model.constraints.len() {
            sim.model.apply_motion(k, 0.0, &sim.state.inputs, &mut sim.state.x);
        }
        sim
    }

    /// Prepares the initial state: consistent initial acceleration (if asked for) and the
    /// force terms HHT needs. Called automatically by the first step; call it again after
    /// changing inputs or parameters at time 0.
    pub fn initialize(&mut self) -> Result<(), SolveError> {
        let t = self.state.t;
        let fail = |e: String| SolveError::NoConvergence { t, h: 0.0, reason: format!("initial state: {e}") };
        let mut eas = std::mem::take(&mut self.state.eas);
        let r = self.asm.internal(&self.model, &self.state.x, &self.state.v, 0.0, 0.0, false, &mut eas, &mut self.fi);
        self.state.eas = eas;
        self.state.strain_energy = r.map_err(|e| fail(format!("{e}")))?;
        self.stats.element_evaluations += 1;
        self.asm
            .external(&self.model, t, &self.state.x, &self.state.inputs, 1.0, 0.0, false, &mut self.fe)
            .map_err(|e| fail(format!("{e}")))?;
        if self.integrator.initial_acceleration == InitialAcceleration::Consistent && self.dynamic.is_some() {
            // M_ff a0 = (f_ext - f_int)_f (prescribed accelerations taken as zero at t0)
            for (i, &g) in self.model.free.iter().enumerate() {
                self.rhs[i] = self.fe[g] - self.fi[g];
            }
            self.lin.factorize(&self.asm.mass_vals, true).map_err(|e| fail(format!("{e}")))?;
            self.stats.factorizations += 1;
            if !self.lin.solve(&mut self.rhs) {
                return Err(fail("mass matrix singular".into()));
            }
            for (i, &g) in self.model.free.iter().enumerate() {
                self.state.a[g] = self.rhs[i];
            }
        }
        self.asm.mass_times(&self.model, &self.state.a, &mut self.ma);
        for g in 0..self.model.ndof() {
            self.state.prev_force[g] = self.fi[g] - self.fe[g];
            self.state.reactions[g] =
                if matches!(self.model.dofs[g], Dof::Free(_)) { 0.0 } else { self.ma[g] + self.fi[g] - self.fe[g] };
        }
        Ok(())
    }

    /// Output names in the scene's order.
    pub fn output_names(&self) -> Vec<String> {
        self.model.outputs.iter().map(|o| o.name.clone()).collect()
    }

    /// Current time (s) or load factor (static).
    pub fn time(&self) -> f64 {
        self.state.t
    }

    /// Sets input `i` (see `Model::inputs`) to `value` for the next `advance`. Before the first
    /// step (or after `reset_inputs_hold`) the value also holds at the current time.
    pub fn set_input(&mut self, i: usize, value: f64) {
        self.state.inputs[i] = value;
        if self.stats.steps == 0 {
            self.state.inputs_prev[i] = value;
            self.apply_all_motions_now();
        }
    }

    /// Re-applies the prescribed motions at the current time with the current inputs (used
    /// before the first step, when start values of motion inputs change the initial shape).
    fn apply_all_motions_now(&mut self) {
        for k in 0..self.model.constraints.len() {
            self.model.apply_motion(k, self.state.t, &self.state.inputs_prev, &mut self.state.x);
        }
    }

    /// The dynamic settings (None for static scenes).
    pub fn dynamic_spec(&self) -> Option<&DynamicSpec> {
        self.dynamic.as_ref()
    }

    /// The static settings (None for dynamic scenes).
    pub fn static_spec(&self) -> Option<&StaticSpec> {
        self.statics.as_ref()
    }

    /// Drops the kept Newton matrix (Jacobian reuse): the next step factorizes afresh. Used
    /// when a state is saved or restored, so that continuations are bit-identical.
    pub fn forget_factorization(&mut self) {
        self.jac_h = None;
    }

    /// Linear-solver counters (Cholesky vs LU).
    pub fn linear_stats(&self) -> crate::linsolve::LinearStats {
        self.lin.stats
    }
}
