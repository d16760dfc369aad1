//! The model side of an FMU instance: the scene and its variable table, parameter values ->
//! scene -> `Simulation`, inputs, outputs, communication steps with rollback, and the glue
//! between a live simulation and an FMU state (`Snapshot`). It knows nothing of the state
//! machine but the current mode it is told; `instance.rs` checks the table, logs refusals and
//! moves the machine.
//!
//! Semantics (see docs/fmi.md):
//! - Parameters are applied when initialization ends (the scene is rebuilt with them); only
//!   `load_scale` is tunable between steps.
//! - Dynamic scenes: `fmi2DoStep(tc, h)` is one `Simulation::advance(tc + h - t)` (internal
//!   steps of the scene's `dt`, cut-back on Newton failure, rollback on error). When a step
//!   cannot be completed the state stays at `tc`, the call returns `fmi2Discard`, and
//!   `fmi2Terminated` is true with `fmi2LastSuccessfulTime = tc`.
//! - Inputs: the value set before `fmi2DoStep(tc, h)` is the value at `tc`. Loads hold it over
//!   the step, or follow `u + u' (t - tc)` with a derivative from `fmi2SetRealInputDerivatives`;
//!   motions move continuously from where they are at `tc` to `u + u' h`, with the derivative
//!   given or else the slope from the previous communication point (see `step_inputs`).
//! - Static scenes: solved at `fmi2ExitInitializationMode`; a `fmi2DoStep` after a change of an
//!   input or of `load_scale` solves again from the last equilibrium (quasi-static), else it
//!   only advances the time.

use super::logger::{Cat, Logger};
use super::machine::Mode;
use super::types::{fmi2OK, fmi2Warning};
use super::vars::{ParamTarget, Role, Table, VarType, Variability};
use crate::model::{InputKind, Load, ModelError};
use crate::results::ResultsWriter;
use crate::scene::Scene;
use crate::simulation::{Simulation, State, Stats};
use std::path::{Path, PathBuf};

/// Everything of a run except the mode and the simulation itself (what `fmi2Reset` restores
/// and what an FMU state stores).
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub setup_done: bool,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    /// Current parameter values (`Table::params` order).
    pub params: Vec<f64>,
    /// Current input values (model input order).
    pub inputs: Vec<f64>,
    /// The time of a static scene (a dynamic scene's time is the simulation's).
    pub static_time: f64,
    pub last_successful_time: f64,
    pub terminated: bool,
    /// First time derivatives of the inputs for the coming step (input unit per s), from
    /// `fmi2SetRealInputDerivatives`; every completed step clears them.
    pub input_derivatives: Vec<Option<f64>>,
    /// The communication point and the input values of the last completed step (the slope of
    /// a motion input without a derivative is taken from them).
    pub last_inputs: Option<(f64, Vec<f64>)>,
    /// (parameters, inputs) the simulation was prepared with (built and initialized, or
    /// statically solved); None when there is no simulation.
    pub prepared: Option<(Vec<f64>, Vec<f64>)>,
}

impl Run {
    /// The run after `fmi2Instantiate` and `fmi2Reset`: start values, no simulation.
    fn fresh(t: &Table) -> Run {
        Run {
            setup_done: false,
            start_time: 0.0,
            stop_time: None,
            params: t.params.iter().map(|p| p.start).collect(),
            inputs: vec![0.0; t.inputs.len()],
            static_time: 0.0,
            last_successful_time: 0.0,
            terminated: false,
            input_derivatives: vec![None; t.inputs.len()],
            last_inputs: None,
            prepared: None,
        }
    }
}

/// The simulation part of an FMU state.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SimSnapshot {
    pub(crate) state: State,
    /// steps, newton_iterations, factorizations, cutbacks, element_evaluations, rejected_steps
    pub(crate) counters: [u64; 6],
}

/// A complete FMU state: the mode, the run and the simulation (`fmi2GetFMUstate`; bytes by
/// `state.rs`).
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub(crate) mode: Mode,
    pub(crate) run: Run,
    pub(crate) sim: Option<SimSnapshot>,
}

fn counters(s: &Stats) -> [u64; 6] {
    [
        s.steps as u64,
        s.newton_iterations as u64,
        s.factorizations as u64,
        s.cutbacks as u64,
        s.element_evaluations as u64,
        s.rejected_steps as u64,
    ]
}

fn stats(c: [u64; 6]) -> Stats {
    Stats {
        steps: c[0] as usize,
        newton_iterations: c[1] as usize,
        factorizations: c[2] as usize,
        cutbacks: c[3] as usize,
        element_evaluations: c[4] as usize,
        rejected_steps: c[5] as usize,
        ..Default::default()
    }
}

/// Why a call did not succeed: `fmi2Error` (the instance enters the error state) or
/// `fmi2Discard` (a rejected value or an incomplete step; the state is unchanged), with the
/// message to log.
#[derive(Debug)]
pub(crate) enum Fault {
    Error(String),
    Discard(String),
}

use Fault::{Discard, Error};

/// Reads the scene of an unpacked FMU: the only `*.json` in `resources`, or
/// `<model_identifier>.json` if there are several.
pub(crate) fn read_scene(resources: &Path, model_identifier: Option<&str>) -> Result<(String, PathBuf), String> {
    let rd = std::fs::read_dir(resources)
        .map_err(|e| format!("cannot read the resources directory {}: {e}", resources.display()))?;
    let mut found: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json") && p.is_file())
        .collect();
    found.sort();
    let path = match found.len() {
        0 => return Err(format!("no scene (*.json) in the resources directory {}", resources.display())),
        1 => found.remove(0),
        _ => {
            let want = model_identifier.map(|m| format!("{m}.json"));
            match found.iter().find(|p| want.as_deref().is_some_and(|w| p.file_name().is_some_and(|f| f == w))) {
                Some(p) => p.clone(),
                None => {
                    return Err(format!(
                        "several *.json in {} and none named <modelIdentifier>.json",
                        resources.display()
                    ))
                }
            }
        }
    };
    let text = std::fs::read_to_string(&path).map_err(|e| format!("cannot read the scene {}: {e}", path.display()))?;
    Ok((text, path))
}

/// Scene, expanded JSON, table and GUID of a scene text, with the model built to check it
/// (what the binary derives at `fmi2Instantiate`; a model over the memory limit is refused). A
/// mesh file the scene names is read relative to `base` (the directory of the scene file) and
/// is part of the GUID.
pub fn describe(text: &str, base: &Path) -> Result<(Scene, serde_json::Value, Table, String), String> {
    let described = describe_unbuilt(text, base)?;
    crate::model::Model::new(&described.0).map_err(|e| format!("{e}"))?;
    Ok(described)
}

/// Scene, expanded JSON, table and GUID of a validated scene text without building its model
/// (the packager checks the model itself and may package one too large for its own machine).
pub fn describe_unbuilt(text: &str, base: &Path) -> Result<(Scene, serde_json::Value, Table, String), String> {
    let mut raw = Scene::json_value(text).map_err(|e| format!("{e}"))?;
    crate::scene::mesh_file::resolve(&mut raw, base).map_err(|e| format!("{e}"))?;
    let guid = super::xml::guid(&raw);
    let scene = Scene::from_value(raw).map_err(|e| format!("{e}"))?;
    let interface = crate::model::Interface::of(&scene).map_err(|e| format!("{e}"))?;
    let table = Table::new(&scene, &interface).map_err(|e| format!("{e}"))?;
    let expanded = serde_json::to_value(&scene).map_err(|e| format!("scene: {e}"))?;
    Ok((scene, expanded, table, guid))
}

fn scaled_loads(base: &[Load], s: f64) -> Vec<Load> {
    let mut v = base.to_vec();
    if s == 1.0 {
        return v;
    }
    for l in &mut v {
        match l {
            Load::NodalForce { force, .. } => force.iter_mut().for_each(|f| *f *= s),
            Load::NodalMoment { moment, .. } => moment.iter_mut().for_each(|f| *f *= s),
            Load::Nodal { forces, .. } => forces.iter_mut().for_each(|(_, f)| f.iter_mut().for_each(|x| *x *= s)),
            Load::Pressure { pressure, .. } => *pressure *= s,
        }
    }
    v
}

/// Force and moment inputs are loads (held over a step); the others drive prescribed motions.
fn is_load(kinds: &[InputKind], i: usize) -> bool {
    matches!(kinds[i], InputKind::Force | InputKind::Moment)
}

/// The model side of one instance.
pub(crate) struct Adapter {
    /// The scene as read from the resources.
    scene: Scene,
    /// The scene fully expanded (every default explicit), for parameter pointers.
    scene_json: serde_json::Value,
    table: Table,
    run: Run,
    sim: Option<Simulation>,
    /// The simulation's loads before `load_scale`.
    base_loads: Vec<Load>,
    /// The state and counters before the step in progress (buffers reused by every
    /// `fmi2DoStep`, so that a step allocates nothing once they have their sizes).
    step_backup: Option<(State, Stats)>,
    /// The scene's VTK results (a failure to write is logged, never fatal to a step).
    results: Option<ResultsWriter>,
}

impl Adapter {
    pub(crate) fn new(scene: Scene, scene_json: serde_json::Value, table: Table) -> Adapter {
        let run = Run::fresh(&table);
        Adapter { scene, scene_json, table, run, sim: None, base_loads: Vec::new(), step_backup: None, results: None }
    }

    pub(crate) fn table(&self) -> &Table {
        &self.table
    }

    pub(crate) fn run(&self) -> &Run {
        &self.run
    }

    /// The simulation (after initialization).
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub(crate) fn simulation(&self) -> Option<&Simulation> {
        self.sim.as_ref()
    }

    /// Current FMU time.
    pub(crate) fn time(&self) -> f64 {
        match (&self.sim, self.table.is_static) {
            (Some(s), false) => s.time(),
            (_, true) if self.run.prepared.is_some() => self.run.static_time,
            _ => self.run.start_time,
        }
    }

    /// Back to exactly the state after `fmi2Instantiate`.
    pub(crate) fn reset(&mut self) {
        self.sim = None;
        self.base_loads.clear();
        self.run = Run::fresh(&self.table);
    }

    // ---------------------------------------------------------------- building

    /// Builds a simulation for parameter values `params` (rebuilding the scene if any
    /// non-tunable parameter differs from its start value).
    fn build(&self, params: &[f64]) -> Result<(Simulation, Vec<Load>), String> {
        let scene = self.scene_with(params)?;
        let sim = Simulation::new(&scene).map_err(|e| match e {
            ModelError::Memory(e) => format!("{e}"),
            e => format!("the parameters give an invalid model: {e}"),
        })?;
        let base = sim.model.loads.clone();
        Ok((sim, base))
    }

    /// The scene with the parameter values `params` (the scene itself when they are the start
    /// values).
    fn scene_with(&self, params: &[f64]) -> Result<Scene, String> {
        let mut changed = Vec::new();
        for (k, p) in self.table.params.iter().enumerate() {
            if let ParamTarget::Json(ptr) | ParamTarget::JsonOrNull(ptr) = &p.target {
                if params[k].to_bits() != p.start.to_bits() {
                    changed.push((k, ptr.clone()));
                }
            }
        }
        if changed.is_empty() {
            return Ok(self.scene.clone());
        }
        let mut v = self.scene_json.clone();
        for (k, ptr) in changed {
            let var = &self.table.vars[self.table.params[k].var];
            let val = params[k];
            let none = val == 0.0 && matches!(self.table.params[k].target, ParamTarget::JsonOrNull(_));
            let num = match var.ty {
                _ if none => serde_json::Value::Null,
                VarType::Integer => serde_json::Value::from(val as i64),
                VarType::Real => match serde_json::Number::from_f64(val) {
                    Some(n) => serde_json::Value::Number(n),
                    None => return Err(format!("parameter {} = {val} is not finite", var.name)),
                },
            };
            match v.pointer_mut(&ptr) {
                Some(slot) => *slot = num,
                None => return Err(format!("internal: parameter {} has no place {ptr} in the scene", var.name)),
            }
        }
        Scene::from_value(v).map_err(|e| format!("the parameters give an invalid scene: {e}"))
    }

    fn load_scale(&self, params: &[f64]) -> f64 {
        self.table
            .params
            .iter()
            .zip(params)
            .find(|(p, _)| p.target == ParamTarget::LoadScale)
            .map(|(_, v)| *v)
            .unwrap_or(1.0)
    }

    /// Builds, initializes (dynamic) or solves (static) the simulation for the current
    /// parameters and inputs, unless that is already done.
    fn prepare(&mut self, log: &Logger) -> Result<(), String> {
        let key = (self.run.params.clone(), self.run.inputs.clone());
        if self.sim.is_some() && self.run.prepared.as_ref() == Some(&key) {
            return Ok(());
        }
        self.sim = None;
        self.run.prepared = None;
        let (mut sim, base) = self.build(&self.run.params)?;
        sim.model.loads = scaled_loads(&base, self.load_scale(&self.run.params));
        let t0 = self.run.start_time;
        if !self.table.is_static && t0 != 0.0 {
            sim.state.t = t0;
            for k in 0..sim.model.constraints.len() {
                sim.model.apply_motion(k, t0, &sim.state.inputs_prev, &mut sim.state.x);
            }
        }
        for (i, &v) in self.run.inputs.iter().enumerate() {
            sim.set_input(i, v);
        }
        if self.table.is_static {
            let steps = sim.solve_static(|_, _| {}).map_err(|e| format!("static solve failed: {e}"))?;
            log.log(fmi2OK, Cat::Solver, &format!("static solution in {} load increments", steps.len()));
            self.run.static_time = t0;
        } else {
            sim.initialize().map_err(|e| format!("initial state: {e}"))?;
        }
        if let Some(bad) = sim.outputs().iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "output {} is not finite after initialization",
                self.table.vars[self.table.outputs[bad]].name
            ));
        }
        // the state at the start time (a static scene: its equilibrium; every new one of a
        // quasi-static step follows at the step's end)
        self.results = ResultsWriter::logged(self.scene.results.as_ref(), self.scene.name.as_deref(), &sim, t0, |e| {
            log.log(fmi2Warning, Cat::Warning, e)
        });
        self.sim = Some(sim);
        self.base_loads = base;
        self.run.prepared = Some(key);
        Ok(())
    }

    // ---------------------------------------------------------------- life cycle

    /// `fmi2SetupExperiment` (in Instantiated).
    pub(crate) fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
        log: &Logger,
    ) -> Result<(), String> {
        if !start.is_finite() {
            return Err(format!("fmi2SetupExperiment: startTime {start} is not finite"));
        }
        if let Some(t) = stop {
            if !t.is_finite() || t < start {
                return Err(format!("fmi2SetupExperiment: stopTime {t} is not finite or before startTime {start}"));
            }
        }
        if let Some(tol) = tolerance {
            // The scene's Newton tolerances rule; the master's tolerance is only reported.
            log.log(
                fmi2OK,
                Cat::Events,
                &format!("tolerance {tol} noted; the scene's solver tolerances are used (parameters analysis.*)"),
            );
        }
        self.run.start_time = start;
        self.run.stop_time = stop;
        self.run.setup_done = true;
        Ok(())
    }

    /// The end of initialization: the simulation for the parameters and inputs set so far.
    pub(crate) fn initialize(&mut self, log: &Logger) -> Result<(), String> {
        self.prepare(log).map_err(|e| format!("fmi2ExitInitializationMode: {e}"))?;
        self.run.last_successful_time = self.time();
        Ok(())
    }

    // ---------------------------------------------------------------- get / set

    /// The variable index of `vr`, which must be of type `ty`.
    pub(crate) fn var_of(&self, func: &str, vr: u32, ty: VarType) -> Result<usize, String> {
        match self.table.by_vr(vr) {
            Some(v) if v.ty == ty => Ok(vr as usize),
            Some(v) => Err(format!("{func}: value reference {vr} ({}) is a {:?} variable, not {:?}", v.name, v.ty, ty)),
            None => {
                Err(format!("{func}: unknown value reference {vr} (this FMU has 0..={})", self.table.vars.len() - 1))
            }
        }
    }

    /// The value of variable `idx`; in Initialization Mode an output prepares the initial state
    /// with the current values.
    pub(crate) fn get_value(&mut self, func: &str, idx: usize, mode: Mode, log: &Logger) -> Result<f64, String> {
        match self.table.vars[idx].role {
            Role::Time => Ok(self.time()),
            Role::Param(k) => Ok(self.run.params[k]),
            Role::Input(k) => Ok(self.run.inputs[k]),
            Role::Output(k) => {
                if mode == Mode::InitializationMode {
                    self.prepare(log).map_err(|e| format!("{func}: cannot compute the initial outputs: {e}"))?;
                }
                match &self.sim {
                    Some(s) => Ok(s.output(k)),
                    None => Err(format!("{func}: output {} has no value yet", self.table.vars[idx].name)),
                }
            }
        }
    }

    /// Checks and stores one value (in a mode where the table accepts setters). A rejected value
    /// is a Discard and leaves everything unchanged.
    pub(crate) fn set_value(&mut self, func: &str, idx: usize, v: f64, mode: Mode) -> Result<(), Fault> {
        let var = &self.table.vars[idx];
        if !v.is_finite() {
            return Err(Discard(format!(
                "{func}: value {v} for {} (vr {}) rejected: it must be finite",
                var.name, var.vr
            )));
        }
        match var.role {
            Role::Time => Err(Error(format!("{func}: time (vr 0) cannot be set"))),
            Role::Output(_) => {
                Err(Error(format!("{func}: {} (vr {}) is an output and cannot be set", var.name, var.vr)))
            }
            Role::Input(k) => {
                self.run.inputs[k] = v;
                Ok(())
            }
            Role::Param(k) => {
                let tunable = var.variability == Variability::Tunable;
                let running = mode == Mode::StepComplete;
                if !(matches!(mode, Mode::Instantiated | Mode::InitializationMode) || (running && tunable)) {
                    return Err(Error(format!(
                        "{func}: parameter {} (vr {}) is fixed: it can only be set before fmi2ExitInitializationMode",
                        var.name, var.vr
                    )));
                }
                if let Some(max) = var.max.filter(|_| var.ty == VarType::Integer) {
                    if !(1.0..=f64::from(max)).contains(&v) {
                        return Err(Discard(format!(
                            "{func}: value {v} for {} (vr {}) rejected: it must be 1 to {max}",
                            var.name, var.vr
                        )));
                    }
                }
                if var.ty == VarType::Integer && v < 1.0 {
                    return Err(Discard(format!("{func}: value {v} for {} rejected: it must be >= 1", var.name)));
                }
                self.run.params[k] = v;
                if running && self.table.params[k].target == ParamTarget::LoadScale {
                    if let Some(sim) = self.sim.as_mut() {
                        sim.model.loads = scaled_loads(&self.base_loads, v);
                    }
                    // a dynamic simulation now belongs to these values; a static one is solved
                    // again for them at the next step
                    if !self.table.is_static {
                        if let Some(p) = self.run.prepared.as_mut() {
                            p.0[k] = v;
                        }
                    }
                }
                Ok(())
            }
        }
    }

    /// Stores the derivative of `order` of input variable `idx` for the coming step: order 1
    /// is used, higher orders are accepted and ignored (Ok with the warning to log).
    pub(crate) fn set_input_derivative(
        &mut self,
        func: &str,
        idx: usize,
        order: i32,
        v: f64,
    ) -> Result<Option<String>, Fault> {
        let var = &self.table.vars[idx];
        let Role::Input(k) = var.role else {
            return Err(Error(format!("{func}: {} (vr {}) is not an input", var.name, var.vr)));
        };
        if order < 1 {
            return Err(Error(format!("{func}: order {order} for {} must be >= 1", var.name)));
        }
        if !v.is_finite() {
            return Err(Discard(format!("{func}: derivative {v} for {} rejected: it must be finite", var.name)));
        }
        if order > 1 {
            return Ok(Some(format!(
                "{func}: the derivative of order {order} of {} is ignored (inputs are interpolated to first order)",
                var.name
            )));
        }
        self.run.input_derivatives[k] = Some(v);
        Ok(None)
    }

    // ---------------------------------------------------------------- stepping

    /// `fmi2DoStep(tc, h)`: Error for a step that cannot be taken, Discard (state rolled back to
    /// `tc`, `fmi2Terminated` true) for one that could not be completed.
    pub(crate) fn do_step(&mut self, tc: f64, h: f64, log: &Logger) -> Result<(), Fault> {
        let target = self.step_target(tc, h).map_err(Error)?;
        if self.table.is_static {
            self.quasi_static_step(tc, target, log)?;
            self.run.static_time = target;
            self.run.last_successful_time = target;
            self.step_completed(tc);
            return Ok(());
        }
        self.apply_step_inputs(tc, h).map_err(Error)?;
        let Some(sim) = self.sim.as_mut() else { unreachable!("apply_step_inputs checked the simulation") };
        let (before, stats_before) = self.step_backup.get_or_insert_with(Default::default);
        before.clone_from(&sim.state);
        stats_before.clone_from(&sim.stats);
        let dt = target - sim.time();
        let outcome = match sim.advance(dt) {
            Ok(()) => {
                sim.state.t = target;
                match sim.nonfinite_output() {
                    None => Ok(()),
                    Some(k) => Err(format!("output {} became non-finite", self.table.vars[self.table.outputs[k]].name)),
                }
            }
            Err(e) => Err(format!("{e}")),
        };
        match outcome {
            Ok(()) => {
                if log.enabled(Cat::Solver) {
                    let s = &sim.stats;
                    let msg = format!(
                        "step to t = {target}: {} internal steps, {} Newton iterations, {} cut-backs",
                        s.steps - stats_before.steps,
                        s.newton_iterations - stats_before.newton_iterations,
                        s.cutbacks - stats_before.cutbacks
                    );
                    log.log(fmi2OK, Cat::Solver, &msg);
                }
                if let Some(Err(e)) = self.results.as_mut().map(|w| w.row(sim)) {
                    log.log(fmi2Warning, Cat::Warning, &e.to_string());
                }
                self.run.last_successful_time = target;
                self.step_completed(tc);
                Ok(())
            }
            Err(why) => {
                // Everything the step changed goes back: state (positions, velocities,
                // accelerations, EAS parameters, time, step-size memory) and counters; the
                // factorization of the failed iterate is dropped, so a retry computes exactly
                // what a fresh instance restored to this state would.
                sim.state.clone_from(before);
                sim.stats.clone_from(stats_before);
                sim.forget_factorization();
                self.run.last_successful_time = tc;
                self.run.terminated = true;
                Err(Discard(format!(
                    "fmi2DoStep: the step from {tc} to {target} could not be completed: {why}; the state stays at t = {tc} (fmi2LastSuccessfulTime), fmi2Terminated = true"
                )))
            }
        }
    }

    /// The end time `tc + h` of a step, if `h`, `tc` and the stop time allow it.
    fn step_target(&self, tc: f64, h: f64) -> Result<f64, String> {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("fmi2DoStep: communicationStepSize {h} must be finite and > 0"));
        }
        let t = self.time();
        let tol = 1e-12 + 1e-9 * t.abs().max(h);
        if !tc.is_finite() || (tc - t).abs() > tol {
            return Err(format!("fmi2DoStep: currentCommunicationPoint {tc} is not the FMU's time {t}"));
        }
        let target = tc + h;
        if let Some(stop) = self.run.stop_time {
            if target > stop + 1e-12 + 1e-9 * stop.abs().max(h) {
                return Err(format!("fmi2DoStep: the step to {target} goes past stopTime {stop}"));
            }
        }
        Ok(target)
    }

    /// Hands the inputs to the simulation for the step from `tc` to `tc + h`. The value set is
    /// the input's value at `tc`; `s` is its slope, the derivative set for this step or, for a
    /// motion without one, the slope from the previous communication point (0 before the second
    /// step). Loads follow `u + s (t - tc)` (without a derivative they hold `u`). Motions move
    /// linearly from where they are at `tc` to `u + s h`, so a prescribed coordinate never jumps
    /// and follows a ramp exactly (from the second step on, or from the first with a derivative);
    /// a smooth input is followed to O(h^2). Inputs set between initialization and the first
    /// step also hold at the start time (the initial state is recomputed with them).
    fn apply_step_inputs(&mut self, tc: f64, h: f64) -> Result<(), String> {
        let Some(sim) = self.sim.as_mut() else {
            return Err("fmi2DoStep: no simulation (internal)".into());
        };
        let run = &mut self.run;
        let first = sim.stats.steps == 0;
        if first && run.prepared.as_ref().is_some_and(|p| p.1 != run.inputs) {
            for (i, &v) in run.inputs.iter().enumerate() {
                sim.set_input(i, v);
            }
            sim.initialize().map_err(|e| format!("fmi2DoStep: the initial state with the new inputs failed: {e}"))?;
            if let Some(p) = run.prepared.as_mut() {
                p.1.clone_from(&run.inputs);
            }
        }
        for (i, &u) in run.inputs.iter().enumerate() {
            let load = is_load(&sim.model.input_kinds, i);
            let extrapolated = || match &run.last_inputs {
                Some((tp, up)) if tc > *tp => (u - up[i]) / (tc - tp),
                _ => 0.0,
            };
            let slope = match run.input_derivatives[i] {
                Some(d) => d,
                None if load => 0.0,
                None => extrapolated(),
            };
            let start = if load { u } else { sim.input_now(i) };
            sim.set_input_span(i, start, u + slope * h);
        }
        Ok(())
    }

    /// The bookkeeping of a completed step from `tc`: its inputs are the previous communication
    /// point's, and the derivatives are used up.
    fn step_completed(&mut self, tc: f64) {
        let run = &mut self.run;
        match &mut run.last_inputs {
            Some((t, v)) => {
                *t = tc;
                v.clone_from(&run.inputs);
            }
            None => run.last_inputs = Some((tc, run.inputs.clone())),
        }
        run.input_derivatives.iter_mut().for_each(|d| *d = None);
    }

    /// A static scene's step: when an input or `load_scale` changed since the last solve, the
    /// equilibrium is solved again from the last one (a continuation, with the scene's load
    /// increments and cut-back). A failed solve leaves everything as it was and is a Discard.
    fn quasi_static_step(&mut self, tc: f64, target: f64, log: &Logger) -> Result<(), Fault> {
        let Some(sim) = self.sim.as_mut() else {
            return Err(Error("fmi2DoStep: no simulation (internal)".into()));
        };
        let unchanged = self.run.prepared.as_ref().is_some_and(|(p, i)| *p == self.run.params && *i == self.run.inputs);
        if unchanged {
            return Ok(());
        }
        let (before, stats_before) = self.step_backup.get_or_insert_with(Default::default);
        before.clone_from(&sim.state);
        stats_before.clone_from(&sim.stats);
        for (i, &u) in self.run.inputs.iter().enumerate() {
            sim.set_input_span(i, u, u);
        }
        let solved =
            sim.resolve_static(|_, _| {}).map_err(|e| format!("{e}")).and_then(|steps| match sim.nonfinite_output() {
                None => Ok(steps.len()),
                Some(k) => Err(format!("output {} became non-finite", self.table.vars[self.table.outputs[k]].name)),
            });
        match solved {
            Ok(n) => {
                log.log(fmi2OK, Cat::Solver, &format!("static solution for the new inputs in {n} load increments"));
                if let Some(Err(e)) = self.results.as_mut().map(|w| w.write_at(sim, target)) {
                    log.log(fmi2Warning, Cat::Warning, &e.to_string());
                }
                self.run.prepared = Some((self.run.params.clone(), self.run.inputs.clone()));
                Ok(())
            }
            Err(why) => {
                sim.state.clone_from(before);
                sim.stats.clone_from(stats_before);
                sim.forget_factorization();
                self.run.last_successful_time = tc;
                self.run.terminated = true;
                Err(Discard(format!(
                    "fmi2DoStep: the static solution for the new inputs or load_scale at t = {target} failed: {why}; the state stays that of t = {tc} (fmi2LastSuccessfulTime), fmi2Terminated = true"
                )))
            }
        }
    }

    // ---------------------------------------------------------------- FMU state glue

    /// Captures the FMU state (with the machine's `mode`). The kept Newton matrix (Jacobian
    /// reuse) is forgotten here and on restore, so the run that continues and a run restored
    /// from this state both start the next step with a fresh factorization: continuations are
    /// bit-identical.
    pub(crate) fn snapshot(&mut self, mode: Mode) -> Snapshot {
        if let Some(sim) = self.sim.as_mut() {
            sim.forget_factorization();
        }
        Snapshot {
            mode,
            run: self.run.clone(),
            sim: self.sim.as_ref().map(|s| SimSnapshot { state: s.state.clone(), counters: counters(&s.stats) }),
        }
    }

    /// Whether a state has this model's numbers of parameters and inputs.
    pub(crate) fn fits(&self, snap: &Snapshot) -> bool {
        snap.run.params.len() == self.table.params.len() && snap.run.inputs.len() == self.table.inputs.len()
    }

    /// Restores a snapshot (from this instance or deserialized); the caller sets the mode.
    pub(crate) fn restore(&mut self, snap: &Snapshot) -> Result<(), String> {
        let r = &snap.run;
        if !self.fits(snap) {
            return Err("fmi2SetFMUstate: the FMU state does not fit this model (parameter or input count)".into());
        }
        match (&snap.sim, &r.prepared) {
            (None, _) => {
                self.sim = None;
                self.base_loads.clear();
            }
            (Some(ss), Some((params, _))) => self.restore_simulation(ss, params, &r.params)?,
            (Some(_), None) => {
                return Err("fmi2SetFMUstate: inconsistent FMU state (simulation without preparation record)".into())
            }
        }
        self.run = r.clone();
        Ok(())
    }

    /// The simulation part of `restore`: a model for the state's parameters `prepared_params`
    /// (this one when only tunable parameters differ), then the state itself.
    fn restore_simulation(&mut self, ss: &SimSnapshot, prepared_params: &[f64], params: &[f64]) -> Result<(), String> {
        let reuse = self.sim.is_some()
            && self.run.prepared.as_ref().is_some_and(|p| {
                // same non-tunable parameters: the model is the same
                p.0.iter()
                    .zip(prepared_params)
                    .zip(&self.table.params)
                    .all(|((a, b), tp)| tp.target == ParamTarget::LoadScale || a.to_bits() == b.to_bits())
            });
        if !reuse {
            let (sim, base) = self.build(prepared_params).map_err(|e| format!("fmi2SetFMUstate: {e}"))?;
            self.sim = Some(sim);
            self.base_loads = base;
        }
        let scale = self.load_scale(params);
        let sim = self.sim.as_mut().unwrap();
        let st = &ss.state;
        let s0 = &sim.state;
        let fits = st.x.len() == s0.x.len()
            && st.v.len() == s0.v.len()
            && st.a.len() == s0.a.len()
            && st.eas.len() == s0.eas.len()
            && st.prev_force.len() == s0.prev_force.len()
            && st.reactions.len() == s0.reactions.len()
            && st.inputs.len() == s0.inputs.len()
            && st.inputs_prev.len() == s0.inputs_prev.len()
            && st.past_a.iter().zip(&s0.past_a).all(|(a, b)| a.len() == b.len());
        if !fits {
            self.sim = None;
            return Err("fmi2SetFMUstate: the FMU state does not fit this model (vector sizes)".into());
        }
        let before = std::mem::replace(&mut sim.state, st.clone());
        // finite values can still overflow in the outputs (fuzz finding: a coordinate
        // of 1.8e308 gave an infinite output with fmi2OK): such a state is refused
        if let Some(k) = sim.nonfinite_output() {
            sim.state = before;
            let name = sim.model.outputs.get(k).map(|o| o.name.clone()).unwrap_or_default();
            return Err(format!("fmi2SetFMUstate: corrupted FMU state: output '{name}' would not be finite"));
        }
        sim.forget_factorization();
        sim.model.loads = scaled_loads(&self.base_loads, scale);
        sim.stats = stats(ss.counters);
        Ok(())
    }
}
