//! The public solver API: a `Simulation` owns a model, its assembly, the Newton driver with its
//! linear solver, the analysis (HHT or load stepping) and the state; it advances in time or
//! solves statically and reports the scene's named outputs. The CLI and the FMI layer are thin
//! users of this type.

use crate::analysis::hht::Hht;
use crate::analysis::newton::Newton;
use crate::analysis::statics::Statics;
use crate::analysis::Context;
pub use crate::analysis::{statics::StaticStep, SolveError, State, Stats};
use crate::assembly::Assembly;
use crate::linsolve::{LinearError, LinearSolver, Method};
use crate::memory::{AllocError, Estimate, Sizes, LU_PART};
use crate::model::settings::TangentKind;
use crate::model::{Analysis, DynamicSettings, Load, Model, ModelError};
use crate::problem::Problem;
use crate::scene::Scene;

/// The analysis a simulation runs.
enum Analyses {
    Dynamic(Box<Hht>),
    Static(Box<Statics>),
}

/// A running simulation.
pub struct Simulation {
    #[cfg(feature = "internals")]
    pub model: Model,
    #[cfg(not(feature = "internals"))]
    pub(crate) model: Model,
    pub(crate) asm: Assembly,
    newton: Newton,
    analysis: Analyses,
    /// The complete state: clone it to roll back, restore it with `clone_from`.
    pub state: State,
    /// Counters of the work done.
    pub stats: Stats,
    /// The memory estimate with the fill of the factorization (bytes by part).
    memory: Estimate,
}

impl Simulation {
    /// Builds a simulation from a scene (validated first): the model, the sparsity pattern, and
    /// the initial state. A model whose memory estimate exceeds the limit (the scene's
    /// `memory_limit`, or what the process may allocate) is refused: from the mesh size before
    /// the model is built, and with the fill once the symbolic factorization is known.
    pub fn new(scene: &Scene) -> Result<Simulation, ModelError> {
        let model = Model::new(scene)?;
        Simulation::build(model, Method::Auto)
    }

    /// A simulation whose linear systems are factorized by `method` (the project's benchmark
    /// tools compare them; the library itself always uses [`Method::Auto`]).
    #[cfg(feature = "internals")]
    #[doc(hidden)]
    pub fn with_linear_method(model: Model, method: Method) -> Result<Simulation, ModelError> {
        Simulation::build(model, method)
    }

    fn build(model: Model, method: Method) -> Result<Simulation, ModelError> {
        let asm = Assembly::new(&model)?;
        let mut lin = LinearSolver::with_method(asm.n, &asm.col_ptr, &asm.row_idx, method)?;
        lin.unsymmetric = model.unsymmetric;
        lin.set_threads(model.threads);
        crate::ordering::offer(&model, &mut lin);
        let memory = Simulation::check_memory(&model, &asm, &mut lin)?;
        let newton = Newton::new(lin, asm.n);
        let mut state = State::initial(&model)?;
        // the initial motion of prescribed sets
        for k in 0..model.constraints.len() {
            model.apply_motion(k, 0.0, &state.inputs, &mut state.x);
        }
        let analysis = match &model.analysis {
            Analysis::Dynamic(d) => Analyses::Dynamic(Box::new(Hht::new(d.clone(), &model, &state)?)),
            Analysis::Static(s) => Analyses::Static(Box::new(Statics::new(s.clone(), &model, &state)?)),
            // the pre-load's static solve (one increment when none is asked for: not used)
            Analysis::Modal(m) => {
                let s = m.preload.clone().unwrap_or(crate::model::StaticSettings::NO_PRELOAD);
                Analyses::Static(Box::new(Statics::new(s, &model, &state)?))
            }
        };
        Ok(Simulation { model, asm, newton, analysis, state, stats: Stats::default(), memory })
    }

    /// The estimate with the fill of the symbolic factorization, checked against the model's
    /// limit; what the limit leaves besides the estimate's other parts is the allowance of an
    /// LU factorization (the one counted, or the fallback for indefinite tangents). A symbolic factorization that fails for another reason than
    /// memory is reported by the first numeric one, as without the check.
    fn check_memory(model: &Model, asm: &Assembly, lin: &mut LinearSolver) -> Result<Estimate, ModelError> {
        let factor = match lin.analyze() {
            Ok(f) => f,
            Err(LinearError::Memory { what, bytes, .. }) => return Err(AllocError { what, bytes }.into()),
            Err(_) => return Ok(model.memory_estimate()),
        };
        let unsymmetric = tangent_unsymmetric(model);
        let krylov = unsymmetric && lin.uses_krylov();
        let (n, nnz) = (asm.n as u64, asm.row_idx.len() as u64);
        let sizes = Sizes {
            unknowns: n,
            nonzeros: nnz,
            factor,
            lu: unsymmetric && !krylov,
            krylov: if krylov { crate::linsolve::krylov_bytes(n, nnz) } else { 0 },
        };
        let estimate = Estimate::after_analysis(&model.counts, &sizes).check(&model.memory_limit)?;
        let without_lu = estimate.total() - estimate.part(LU_PART);
        lin.lu_allowance = Some(model.memory_limit.bytes.saturating_sub(without_lu));
        Ok(estimate)
    }

    /// What the linear solver did: Cholesky and LU factorizations, GMRES solves and their
    /// iterations.
    pub fn linear_stats(&self) -> crate::linsolve::LinearStats {
        self.newton.lin.stats
    }

    /// The memory estimate of this simulation (bytes by part), with the fill of its
    /// factorization.
    pub fn memory_estimate(&self) -> &Estimate {
        &self.memory
    }

    /// The analysis and what it works on.
    fn split(&mut self) -> (&mut Analyses, Context<'_>) {
        let cx = Context {
            problem: Problem { model: &self.model, asm: &mut self.asm },
            newton: &mut self.newton,
            state: &mut self.state,
            stats: &mut self.stats,
        };
        (&mut self.analysis, cx)
    }

    /// Prepares the initial state: consistent initial acceleration (if asked for) and the
    /// force terms HHT needs. Called automatically by the first step; call it again after
    /// changing inputs or parameters at time 0.
    pub fn initialize(&mut self) -> Result<(), SolveError> {
        let (analysis, mut cx) = self.split();
        match analysis {
            Analyses::Dynamic(hht) => hht.initialize(&mut cx),
            Analyses::Static(st) => st.initialize(&mut cx),
        }
    }

    /// Advances the time by `dt` (s), covering it by internal steps of at most the scene's step
    /// size, cutting back on failure. On error the state is left exactly as it was.
    pub fn advance(&mut self, dt: f64) -> Result<(), SolveError> {
        if !matches!(self.analysis, Analyses::Dynamic(_)) {
            return Err(SolveError::WrongAnalysis("advance() needs a dynamic analysis"));
        }
        if self.stats.steps == 0 && self.state.t == 0.0 && self.stats.element_evaluations == 0 {
            self.initialize()?;
        }
        let (Analyses::Dynamic(hht), mut cx) = self.split() else { unreachable!("checked above") };
        hht.advance(&mut cx, dt)
    }

    /// Solves the static problem from the current state to the full load, calling `on_step`
    /// after each converged increment.
    pub fn solve_static(
        &mut self,
        mut on_step: impl FnMut(&Simulation, &StaticStep),
    ) -> Result<Vec<StaticStep>, SolveError> {
        let Analyses::Static(st) = &mut self.analysis else {
            return Err(SolveError::WrongAnalysis("solve_static() needs a static analysis"));
        };
        st.start(&mut self.state);
        let stop = st.stop_output();
        let mut steps = Vec::new();
        loop {
            let (Analyses::Static(st), mut cx) = self.split() else { unreachable!("checked above") };
            let Some(step) = st.next_increment(&mut cx)? else { break };
            on_step(self, &step);
            steps.push(step);
            // an arc-length path stops where a named output reaches its target
            if stop.is_some_and(|(i, v)| self.output(i).abs() >= v) {
                break;
            }
        }
        Ok(steps)
    }

    /// Solves the static problem again from the current equilibrium to the current loads,
    /// inputs and motions (a continuation: the load path starts at the loads the current state
    /// balances), with the increments and cut-back of `solve_static`. On error the state is that
    /// of the last converged increment of the continuation.
    pub fn resolve_static(
        &mut self,
        mut on_step: impl FnMut(&Simulation, &StaticStep),
    ) -> Result<Vec<StaticStep>, SolveError> {
        let (Analyses::Static(st), mut cx) = self.split() else {
            return Err(SolveError::WrongAnalysis("resolve_static() needs a static analysis"));
        };
        st.start_from_current(&mut cx)?;
        let mut steps = Vec::new();
        loop {
            let (Analyses::Static(st), mut cx) = self.split() else { unreachable!("checked above") };
            let Some(step) = st.next_increment(&mut cx)? else { break };
            on_step(self, &step);
            steps.push(step);
        }
        Ok(steps)
    }

    /// Whether the static analysis follows its path by arc length (the load factor is then
    /// an unknown that may fall as well as rise).
    pub fn is_path_following(&self) -> bool {
        matches!(&self.analysis, Analyses::Static(st) if st.settings.arc_length.is_some())
    }

    /// Output names in the scene's order.
    pub fn output_names(&self) -> Vec<String> {
        self.model.outputs.iter().map(|o| o.name.clone()).collect()
    }

    /// Current time (s) or load factor (static).
    pub fn time(&self) -> f64 {
        self.state.t
    }

    /// Sets input `i` (see `Model::inputs`) to `value` at the end of the next `advance`: the
    /// input moves linearly to it from its value at the current time. Before the first step the
    /// value also holds at the current time (the initial shape follows a motion input; call
    /// [`Simulation::initialize`] again for consistent initial accelerations).
    pub fn set_input(&mut self, i: usize, value: f64) {
        self.state.inputs[i] = value;
        if self.stats.steps == 0 {
            self.state.inputs_prev[i] = value;
            self.apply_all_motions_now();
        }
    }

    /// Sets the path of input `i` over the next `advance`: linear from `start` at the current
    /// time to `end` at its end (`start == end` holds the value). A `start` other than the
    /// input's current value is a jump at the current time, which the prescribed coordinates of
    /// a motion input take without a transition.
    pub fn set_input_span(&mut self, i: usize, start: f64, end: f64) {
        self.state.inputs_prev[i] = start;
        self.state.inputs[i] = end;
    }

    /// The value of input `i` at the current time (where its path over the next `advance`
    /// starts).
    pub fn input_now(&self, i: usize) -> f64 {
        self.state.inputs_prev[i]
    }

    /// Re-applies the prescribed motions at the current time with the current inputs (used
    /// before the first step, when start values of motion inputs change the initial shape).
    fn apply_all_motions_now(&mut self) {
        for k in 0..self.model.constraints.len() {
            self.model.apply_motion(k, self.state.t, &self.state.inputs_prev, &mut self.state.x);
        }
    }

    /// The dynamic settings (None for static scenes).
    pub fn dynamic_spec(&self) -> Option<&DynamicSettings> {
        match &self.analysis {
            Analyses::Dynamic(h) => Some(&h.settings),
            Analyses::Static(_) => None,
        }
    }

    /// Drops the kept Newton matrix (Jacobian reuse): the next step factorizes afresh. Used
    /// when a state is saved or restored, so that continuations are bit-identical.
    pub fn forget_factorization(&mut self) {
        self.newton.forget();
    }

    /// Number of nodes, elements and unknowns (free coordinates) of the model.
    pub fn size(&self) -> (usize, usize, usize) {
        (self.model.mesh.num_nodes(), self.model.elements.len(), self.model.free.len())
    }

    /// The model's input names (FMU inputs), in the order of [`Simulation::set_input`].
    pub fn input_names(&self) -> &[String] {
        &self.model.inputs
    }
}

/// Whether the Newton matrix is unsymmetric by construction, so that the LU factorization
/// will be used: Kelvin-Voigt damping or follower loads (moments, pressure), unless a dynamic
/// analysis asks for the symmetric tangent.
fn tangent_unsymmetric(model: &Model) -> bool {
    let follower = model.loads.iter().any(|l| matches!(l, Load::NodalMoment { .. } | Load::Pressure { .. }));
    let unsymmetric = model.section.damping != 0.0 || follower;
    match &model.analysis {
        Analysis::Dynamic(d) => unsymmetric && d.integrator.tangent == TangentKind::Exact,
        Analysis::Static(_) | Analysis::Modal(_) => unsymmetric,
    }
}
