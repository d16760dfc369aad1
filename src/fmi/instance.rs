//! One FMU instance: the FMI 2.0 Co-Simulation state machine around a `Simulation`, in plain
//! Rust (the C ABI in `ffi.rs` only converts pointers). Every method returns an `fmi2Status`
//! and logs the reason of anything that is not `fmi2OK`.
//!
//! Semantics (see docs/fmi.md):
//! - Parameters are applied when initialization ends (the scene is rebuilt with them); only
//!   `load_scale` is tunable between steps.
//! - Dynamic scenes: `fmi2DoStep(tc, h)` is one `Simulation::advance(tc + h - t)` (internal
//!   steps of the scene's `dt`, cut-back on Newton failure, rollback on error). When a step
//!   cannot be completed the state stays at `tc`, the call returns `fmi2Discard`, and
//!   `fmi2Terminated` is true with `fmi2LastSuccessfulTime = tc`.
//! - Static scenes: solved at `fmi2ExitInitializationMode`; outputs are constant and
//!   `fmi2DoStep` only advances the time.
//! - Any `fmi2Error` puts the instance in the error state (only getters for debugging, FMU
//!   state functions, `fmi2Reset` and `fmi2FreeInstance` are then allowed).

use super::logger::{Cat, Logger};
use super::types::*;
use super::vars::{Causality, ParamTarget, Role, Table, VarType, Variability};
use crate::model::{InputKind, Load};
use crate::scene::Scene;
use crate::simulation::{Simulation, State, Stats};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// The states of the co-simulation state machine we can be in (no asynchronous steps).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Instantiated = 0,
    InitializationMode = 1,
    StepComplete = 2,
    StepFailed = 3,
    Terminated = 4,
    Error = 5,
}

impl Mode {
    pub fn from_u8(v: u8) -> Option<Mode> {
        Some(match v {
            0 => Mode::Instantiated,
            1 => Mode::InitializationMode,
            2 => Mode::StepComplete,
            3 => Mode::StepFailed,
            4 => Mode::Terminated,
            5 => Mode::Error,
            _ => return None,
        })
    }
    fn name(self) -> &'static str {
        match self {
            Mode::Instantiated => "Instantiated",
            Mode::InitializationMode => "Initialization Mode",
            Mode::StepComplete => "Step Complete",
            Mode::StepFailed => "Step Failed",
            Mode::Terminated => "Terminated",
            Mode::Error => "Error",
        }
    }
}

use Mode::*;

/// Everything of a run except the simulation itself (what `fmi2Reset` restores and what an
/// FMU state stores).
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub mode: Mode,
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
    /// (parameters, inputs) the simulation was prepared with (built and initialized, or
    /// statically solved); None when there is no simulation.
    pub prepared: Option<(Vec<f64>, Vec<f64>)>,
}

/// The simulation part of an FMU state.
#[derive(Clone, Debug, PartialEq)]
pub struct SimSnapshot {
    pub state: State,
    /// steps, newton_iterations, factorizations, cutbacks, element_evaluations
    pub counters: [u64; 5],
}

/// A complete FMU state.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    pub run: Run,
    pub sim: Option<SimSnapshot>,
}

fn counters(s: &Stats) -> [u64; 5] {
    [
        s.steps as u64,
        s.newton_iterations as u64,
        s.factorizations as u64,
        s.cutbacks as u64,
        s.element_evaluations as u64,
    ]
}

/// Magic value marking a live instance (catches some stale or foreign pointers).
pub const INSTANCE_MAGIC: u64 = 0x414e_4346_5348_454c;

/// An FMU instance.
pub struct Instance {
    pub magic: u64,
    pub log: Logger,
    pub resources: PathBuf,
    /// The scene as read from the resources.
    scene: Scene,
    /// The scene fully expanded (every default explicit), for parameter pointers.
    scene_json: serde_json::Value,
    pub table: Table,
    pub guid: String,
    pub run: Run,
    sim: Option<Simulation>,
    /// The simulation's loads before `load_scale`.
    base_loads: Vec<Load>,
    /// FMU states handed out by `fmi2GetFMUstate`/`fmi2DeSerializeFMUstate` and not freed.
    pub snapshots: HashSet<usize>,
    /// The state and counters before the step in progress (buffers reused by every
    /// `fmi2DoStep`, so that a step allocates nothing once they have their sizes).
    step_backup: Option<(crate::simulation::State, crate::simulation::Stats)>,
}

/// Why an instance could not be created.
#[derive(Debug)]
pub struct InstantiateError(pub String);

/// Reads the scene of an unpacked FMU: the only `*.json` in `resources`, or
/// `<model_identifier>.json` if there are several.
pub fn read_scene(resources: &Path, model_identifier: Option<&str>) -> Result<(String, PathBuf), String> {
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

/// Scene, expanded JSON, table and GUID of a scene text (what both the packager and the
/// binary derive).
pub fn describe(text: &str) -> Result<(Scene, serde_json::Value, Table, String), String> {
    let raw = Scene::json_value(text).map_err(|e| format!("{e}"))?;
    let guid = super::xml::guid(&raw);
    let scene = Scene::from_value(raw).map_err(|e| format!("{e}"))?;
    let model = crate::model::Model::new(&scene).map_err(|e| format!("{e}"))?;
    let table = Table::new(&scene, &model).map_err(|e| format!("{e}"))?;
    let expanded = serde_json::to_value(&scene).map_err(|e| format!("scene: {e}"))?;
    Ok((scene, expanded, table, guid))
}

fn fresh_run(t: &Table, model_inputs: usize) -> Run {
    Run {
        mode: Instantiated,
        setup_done: false,
        start_time: 0.0,
        stop_time: None,
        params: t.params.iter().map(|p| p.start).collect(),
        inputs: vec![0.0; model_inputs],
        static_time: 0.0,
        last_successful_time: 0.0,
        terminated: false,
        prepared: None,
    }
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

type R = Result<(), fmi2Status>;

impl Instance {
    /// Creates an instance from an unpacked FMU's resources directory. `guid`, when given,
    /// must equal the GUID derived from the scene found there.
    pub fn new(
        log: Logger,
        resources: &Path,
        guid: Option<&str>,
        model_identifier: Option<&str>,
    ) -> Result<Instance, InstantiateError> {
        let (text, path) = read_scene(resources, model_identifier).map_err(InstantiateError)?;
        let (scene, scene_json, table, own_guid) = describe(&text)
            .map_err(|e| InstantiateError(format!("the scene {} is not usable: {e}", path.display())))?;
        if let Some(g) = guid {
            if g.trim() != own_guid {
                return Err(InstantiateError(format!(
                    "fmuGUID '{g}' does not match this FMU's GUID '{own_guid}' (modelDescription.xml and binary/resources are inconsistent)"
                )));
            }
        }
        let n_inputs = table.inputs.len();
        let run = fresh_run(&table, n_inputs);
        let inst = Instance {
            magic: INSTANCE_MAGIC,
            log,
            resources: resources.to_path_buf(),
            scene,
            scene_json,
            table,
            guid: own_guid,
            run,
            sim: None,
            base_loads: Vec::new(),
            snapshots: HashSet::new(),
            step_backup: None,
        };
        inst.log.log(
            fmi2OK,
            Cat::Events,
            &format!("instantiated from {} ({} variables, GUID {})", path.display(), inst.table.vars.len(), inst.guid),
        );
        Ok(inst)
    }

    pub fn mode(&self) -> Mode {
        self.run.mode
    }

    /// The simulation (after initialization).
    pub fn simulation(&self) -> Option<&Simulation> {
        self.sim.as_ref()
    }

    /// Current FMU time.
    pub fn time(&self) -> f64 {
        match (&self.sim, self.table.is_static) {
            (Some(s), false) => s.time(),
            (_, true) if self.run.prepared.is_some() => self.run.static_time,
            _ => self.run.start_time,
        }
    }

    // ---------------------------------------------------------------- helpers

    /// Logs an error, enters the error state and returns `fmi2Error`.
    pub fn error(&mut self, msg: &str) -> fmi2Status {
        self.log.log(fmi2Error, Cat::Error, msg);
        self.run.mode = Error;
        fmi2Error
    }

    fn discard(&self, msg: &str) -> fmi2Status {
        self.log.log(fmi2Discard, Cat::Discard, msg);
        fmi2Discard
    }

    /// Refuses a call outside `allowed` modes.
    pub fn require(&mut self, func: &str, allowed: &[Mode]) -> R {
        if allowed.contains(&self.run.mode) {
            return Ok(());
        }
        let list: Vec<&str> = allowed.iter().map(|m| m.name()).collect();
        let m = self.run.mode.name();
        Err(self.error(&format!("{func}: not allowed in state {m} (allowed in: {})", list.join(", "))))
    }

    pub fn trace(&self, msg: impl FnOnce() -> String) {
        if self.log.enabled(Cat::Calls) {
            self.log.log(fmi2OK, Cat::Calls, &msg());
        }
    }

    /// Builds a simulation for parameter values `params` (rebuilding the scene if any
    /// non-tunable parameter differs from its start value).
    fn build(&self, params: &[f64]) -> Result<(Simulation, Vec<Load>), String> {
        let mut changed = Vec::new();
        for (k, p) in self.table.params.iter().enumerate() {
            if let ParamTarget::Json(ptr) = &p.target {
                if params[k].to_bits() != p.start.to_bits() {
                    changed.push((k, ptr.clone()));
                }
            }
        }
        let scene = if changed.is_empty() {
            self.scene.clone()
        } else {
            let mut v = self.scene_json.clone();
            for (k, ptr) in changed {
                let var = &self.table.vars[self.table.params[k].var];
                let val = params[k];
                let num = match var.ty {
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
            Scene::from_value(v).map_err(|e| format!("the parameters give an invalid scene: {e}"))?
        };
        let sim = Simulation::new(&scene).map_err(|e| format!("the parameters give an invalid model: {e}"))?;
        let base = sim.model.loads.clone();
        Ok((sim, base))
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
    fn prepare(&mut self) -> Result<(), String> {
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
            self.log.log(fmi2OK, Cat::Solver, &format!("static solution in {} load increments", steps.len()));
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
        self.sim = Some(sim);
        self.base_loads = base;
        self.run.prepared = Some(key);
        Ok(())
    }

    fn var_of(&mut self, func: &str, vr: u32, ty: VarType) -> Result<usize, fmi2Status> {
        match self.table.by_vr(vr) {
            Some(v) if v.ty == ty => Ok(vr as usize),
            Some(v) => {
                let msg = format!("{func}: value reference {vr} ({}) is a {:?} variable, not {:?}", v.name, v.ty, ty);
                Err(self.error(&msg))
            }
            None => Err(self.error(&format!(
                "{func}: unknown value reference {vr} (this FMU has 0..={})",
                self.table.vars.len() - 1
            ))),
        }
    }

    // ---------------------------------------------------------------- life cycle

    pub fn set_debug_logging(&mut self, on: bool, cats: &[&str]) -> fmi2Status {
        match self.log.set_debug_logging(on, cats) {
            Ok(()) => fmi2OK,
            Err(e) => self.error(&format!("fmi2SetDebugLogging: {e}")),
        }
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status {
        if let Err(s) = self.require("fmi2SetupExperiment", &[Instantiated]) {
            return s;
        }
        if !start.is_finite() {
            return self.error(&format!("fmi2SetupExperiment: startTime {start} is not finite"));
        }
        if let Some(t) = stop {
            if !t.is_finite() || t < start {
                return self
                    .error(&format!("fmi2SetupExperiment: stopTime {t} is not finite or before startTime {start}"));
            }
        }
        if let Some(tol) = tolerance {
            // The scene's Newton tolerances rule; the master's tolerance is only reported.
            self.log.log(
                fmi2OK,
                Cat::Events,
                &format!("tolerance {tol} noted; the scene's solver tolerances are used (parameters analysis.*)"),
            );
        }
        self.run.start_time = start;
        self.run.stop_time = stop;
        self.run.setup_done = true;
        fmi2OK
    }

    pub fn enter_initialization_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.require("fmi2EnterInitializationMode", &[Instantiated]) {
            return s;
        }
        if !self.run.setup_done {
            self.log.log(fmi2OK, Cat::Events, "fmi2SetupExperiment was not called: start time 0, no stop time");
        }
        self.run.mode = InitializationMode;
        fmi2OK
    }

    pub fn exit_initialization_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.require("fmi2ExitInitializationMode", &[InitializationMode]) {
            return s;
        }
        if let Err(e) = self.prepare() {
            return self.error(&format!("fmi2ExitInitializationMode: {e}"));
        }
        self.run.last_successful_time = self.time();
        self.run.mode = StepComplete;
        self.log.log(fmi2OK, Cat::Events, &format!("initialized at t = {}", self.time()));
        fmi2OK
    }

    pub fn terminate(&mut self) -> fmi2Status {
        if self.run.mode == Terminated {
            self.log.log(fmi2OK, Cat::Events, "fmi2Terminate: already terminated");
            return fmi2OK;
        }
        if let Err(s) = self.require("fmi2Terminate", &[StepComplete, StepFailed]) {
            return s;
        }
        self.run.mode = Terminated;
        self.log.log(fmi2OK, Cat::Events, &format!("terminated at t = {}", self.time()));
        fmi2OK
    }

    /// Back to exactly the state after `fmi2Instantiate` (FMU states handed out stay valid).
    pub fn reset(&mut self) -> fmi2Status {
        self.sim = None;
        self.base_loads.clear();
        self.run = fresh_run(&self.table, self.table.inputs.len());
        self.log.log(fmi2OK, Cat::Events, "reset");
        fmi2OK
    }

    // ---------------------------------------------------------------- get / set

    fn get_value(&mut self, func: &str, idx: usize) -> Result<f64, fmi2Status> {
        let role = self.table.vars[idx].role.clone();
        match role {
            Role::Time => Ok(self.time()),
            Role::Param(k) => Ok(self.run.params[k]),
            Role::Input(k) => Ok(self.run.inputs[k]),
            Role::Output(k) => {
                if self.run.mode == InitializationMode {
                    if let Err(e) = self.prepare() {
                        return Err(self.error(&format!("{func}: cannot compute the initial outputs: {e}")));
                    }
                }
                match &self.sim {
                    Some(s) => Ok(s.output(k)),
                    None => {
                        let name = self.table.vars[idx].name.clone();
                        Err(self.error(&format!("{func}: output {name} has no value yet")))
                    }
                }
            }
        }
    }

    fn get_any(&mut self, func: &str, ty: VarType, vrs: &[u32], out: &mut dyn FnMut(usize, f64)) -> fmi2Status {
        if vrs.is_empty() {
            return fmi2OK;
        }
        if let Err(s) = self.require(func, &[InitializationMode, StepComplete, StepFailed, Terminated, Error]) {
            return s;
        }
        for (i, &vr) in vrs.iter().enumerate() {
            let idx = match self.var_of(func, vr, ty) {
                Ok(x) => x,
                Err(s) => return s,
            };
            match self.get_value(func, idx) {
                Ok(v) => out(i, v),
                Err(s) => return s,
            }
        }
        fmi2OK
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> fmi2Status {
        self.get_any("fmi2GetReal", VarType::Real, vrs, &mut |i, v| values[i] = v)
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> fmi2Status {
        self.get_any("fmi2GetInteger", VarType::Integer, vrs, &mut |i, v| values[i] = v as i32)
    }

    /// Checks and stores one value. Returns Discard for rejected values (state unchanged).
    fn set_value(&mut self, func: &str, idx: usize, v: f64) -> fmi2Status {
        let var = self.table.vars[idx].clone();
        if !v.is_finite() {
            return self
                .discard(&format!("{func}: value {v} for {} (vr {}) rejected: it must be finite", var.name, var.vr));
        }
        let mode = self.run.mode;
        match var.role {
            Role::Time => self.error(&format!("{func}: time (vr 0) cannot be set")),
            Role::Output(_) => {
                self.error(&format!("{func}: {} (vr {}) is an output and cannot be set", var.name, var.vr))
            }
            Role::Input(k) => {
                self.run.inputs[k] = v;
                fmi2OK
            }
            Role::Param(k) => {
                let tunable = var.variability == Variability::Tunable;
                if !(matches!(mode, Instantiated | InitializationMode)
                    || (matches!(mode, StepComplete | StepFailed) && tunable))
                {
                    return self.error(&format!(
                        "{func}: parameter {} (vr {}) is fixed: it can only be set before fmi2ExitInitializationMode",
                        var.name, var.vr
                    ));
                }
                if var.ty == VarType::Integer && v < 1.0 {
                    return self.discard(&format!("{func}: value {v} for {} rejected: it must be >= 1", var.name));
                }
                self.run.params[k] = v;
                if matches!(mode, StepComplete | StepFailed) && self.table.params[k].target == ParamTarget::LoadScale {
                    if let Some(sim) = self.sim.as_mut() {
                        sim.model.loads = scaled_loads(&self.base_loads, v);
                    }
                    // the running simulation now belongs to these values
                    if let Some(p) = self.run.prepared.as_mut() {
                        p.0[k] = v;
                    }
                }
                fmi2OK
            }
        }
    }

    fn set_any(&mut self, func: &str, ty: VarType, vrs: &[u32], value: &dyn Fn(usize) -> f64) -> fmi2Status {
        if vrs.is_empty() {
            return fmi2OK;
        }
        // Inputs in Instantiated: not in the standard's table, but fmpy does it (harmless).
        // In Step Failed (a discarded step left the state unchanged) a master may change inputs
        // before it retries, as FMI 3 allows.
        if let Err(s) = self.require(func, &[Instantiated, InitializationMode, StepComplete, StepFailed]) {
            return s;
        }
        let mut worst = fmi2OK;
        for (i, &vr) in vrs.iter().enumerate() {
            let idx = match self.var_of(func, vr, ty) {
                Ok(x) => x,
                Err(s) => return s,
            };
            let s = self.set_value(func, idx, value(i));
            if s == fmi2Error {
                return s;
            }
            worst = worst.max(s);
        }
        worst
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        self.set_any("fmi2SetReal", VarType::Real, vrs, &|i| values[i])
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        self.set_any("fmi2SetInteger", VarType::Integer, vrs, &|i| values[i] as f64)
    }

    /// Boolean and String: this FMU has no such variables.
    pub fn no_such_type(&mut self, func: &str, vrs: &[u32], setter: bool) -> fmi2Status {
        if vrs.is_empty() {
            return fmi2OK;
        }
        let allowed: &[Mode] = if setter {
            &[Instantiated, InitializationMode, StepComplete, StepFailed]
        } else {
            &[InitializationMode, StepComplete, StepFailed, Terminated, Error]
        };
        if let Err(s) = self.require(func, allowed) {
            return s;
        }
        let vr = vrs[0];
        match self.table.by_vr(vr) {
            Some(v) => {
                let msg = format!(
                    "{func}: value reference {vr} ({}) is a {:?} variable; this FMU has no variables of this type",
                    v.name, v.ty
                );
                self.error(&msg)
            }
            None => self.error(&format!("{func}: unknown value reference {vr}")),
        }
    }

    // ---------------------------------------------------------------- stepping

    pub fn do_step(&mut self, tc: f64, h: f64) -> fmi2Status {
        if let Err(s) = self.require("fmi2DoStep", &[StepComplete, StepFailed]) {
            return s;
        }
        if self.run.mode == StepFailed {
            // A discarded step left the instance exactly as it was at `tc` (state, EAS
            // parameters, time), so a retry with a shorter step is well defined (FMI 3 allows it
            // after a discard; FMI 2.0 would ask for fmi2SetFMUstate first, which also works).
            self.log.log(
                fmi2OK,
                Cat::Events,
                &format!(
                    "fmi2DoStep: retry from t = {tc} after a discarded step (the state is the one before that step)"
                ),
            );
            self.run.mode = StepComplete;
            self.run.terminated = false;
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(&format!("fmi2DoStep: communicationStepSize {h} must be finite and > 0"));
        }
        let t = self.time();
        let tol = 1e-12 + 1e-9 * t.abs().max(h);
        if !tc.is_finite() || (tc - t).abs() > tol {
            return self.error(&format!("fmi2DoStep: currentCommunicationPoint {tc} is not the FMU's time {t}"));
        }
        let target = tc + h;
        if let Some(stop) = self.run.stop_time {
            if target > stop + 1e-12 + 1e-9 * stop.abs().max(h) {
                return self.error(&format!("fmi2DoStep: the step to {target} goes past stopTime {stop}"));
            }
        }
        if self.table.is_static {
            self.run.static_time = target;
            self.run.last_successful_time = target;
            return fmi2OK;
        }
        let Some(sim) = self.sim.as_mut() else {
            return self.error("fmi2DoStep: no simulation (internal)");
        };
        let inputs = &self.run.inputs;
        // Force and moment inputs hold over the step; set before the first step they also hold
        // at the start time (the initial state is recomputed with them). Motion inputs are the
        // values to reach at the end of the step (the core moves linearly from the value at tc);
        // their value at the start time is the one set before fmi2ExitInitializationMode.
        let is_load = |kinds: &[InputKind], i: usize| matches!(kinds[i], InputKind::Force | InputKind::Moment);
        let first = sim.stats.steps == 0;
        let initial_inputs_changed =
            first
                && self.run.prepared.as_ref().is_some_and(|p| {
                    (0..inputs.len()).any(|i| is_load(&sim.model.input_kinds, i) && p.1[i] != inputs[i])
                });
        for (i, &v) in inputs.iter().enumerate() {
            if is_load(&sim.model.input_kinds, i) {
                sim.set_input(i, v);
            } else {
                sim.state.inputs[i] = v;
            }
        }
        if initial_inputs_changed {
            // inputs set between initialization and the first step hold from the start time
            if let Err(e) = sim.initialize() {
                let msg = format!("fmi2DoStep: the initial state with the new inputs failed: {e}");
                return self.error(&msg);
            }
            let inputs = self.run.inputs.clone();
            if let Some(p) = self.run.prepared.as_mut() {
                p.1 = inputs;
            }
        }
        let (before, stats_before) = self.step_backup.get_or_insert_with(Default::default);
        before.clone_from(&sim.state);
        stats_before.clone_from(&sim.stats);
        let dt = target - sim.time();
        let result = sim.advance(dt);
        let outcome = match result {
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
                if self.log.enabled(Cat::Solver) {
                    let s = &sim.stats;
                    let msg = format!(
                        "step to t = {target}: {} internal steps, {} Newton iterations, {} cut-backs",
                        s.steps - stats_before.steps,
                        s.newton_iterations - stats_before.newton_iterations,
                        s.cutbacks - stats_before.cutbacks
                    );
                    self.log.log(fmi2OK, Cat::Solver, &msg);
                }
                self.run.last_successful_time = target;
                fmi2OK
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
                self.run.mode = StepFailed;
                self.discard(&format!(
                    "fmi2DoStep: the step from {tc} to {target} could not be completed: {why}; the state stays at t = {tc} (fmi2LastSuccessfulTime), fmi2Terminated = true"
                ))
            }
        }
    }

    fn status_allowed(&mut self, func: &str) -> R {
        self.require(func, &[StepComplete, StepFailed, Terminated])
    }

    pub fn get_status(&mut self, func: &str, kind: fmi2StatusKind) -> fmi2Status {
        if let Err(s) = self.status_allowed(func) {
            return s;
        }
        if !(0..=3).contains(&kind) {
            return self.error(&format!("{func}: unknown fmi2StatusKind {kind}"));
        }
        self.discard(&format!("{func}: status kind {kind} is not available from this function (the FMU runs synchronously; use fmi2GetRealStatus(fmi2LastSuccessfulTime) or fmi2GetBooleanStatus(fmi2Terminated))"))
    }

    pub fn get_real_status(&mut self, kind: fmi2StatusKind, value: &mut f64) -> fmi2Status {
        if kind == fmi2LastSuccessfulTime {
            if let Err(s) = self.status_allowed("fmi2GetRealStatus") {
                return s;
            }
            *value = self.run.last_successful_time;
            return fmi2OK;
        }
        self.get_status("fmi2GetRealStatus", kind)
    }

    pub fn get_boolean_status(&mut self, kind: fmi2StatusKind, value: &mut i32) -> fmi2Status {
        if kind == fmi2Terminated {
            if let Err(s) = self.status_allowed("fmi2GetBooleanStatus") {
                return s;
            }
            *value = self.run.terminated as i32;
            return fmi2OK;
        }
        self.get_status("fmi2GetBooleanStatus", kind)
    }

    // ---------------------------------------------------------------- FMU state

    /// Captures the FMU state. The kept Newton matrix (Jacobian reuse) is forgotten here and
    /// on restore, so the run that continues and a run restored from this state both start the
    /// next step with a fresh factorization: continuations are bit-identical.
    pub fn snapshot(&mut self) -> Snapshot {
        if let Some(sim) = self.sim.as_mut() {
            sim.forget_factorization();
        }
        Snapshot {
            run: self.run.clone(),
            sim: self.sim.as_ref().map(|s| SimSnapshot { state: s.state.clone(), counters: counters(&s.stats) }),
        }
    }

    /// Restores a snapshot (from this instance or deserialized).
    pub fn restore(&mut self, snap: &Snapshot) -> fmi2Status {
        let r = &snap.run;
        if r.params.len() != self.table.params.len() || r.inputs.len() != self.table.inputs.len() {
            return self.error("fmi2SetFMUstate: the FMU state does not fit this model (parameter or input count)");
        }
        match (&snap.sim, &r.prepared) {
            (None, _) => {
                self.sim = None;
                self.base_loads.clear();
            }
            (Some(ss), Some((params, _))) => {
                let reuse = self.sim.is_some()
                    && self.run.prepared.as_ref().is_some_and(|p| {
                        // same non-tunable parameters: the model is the same
                        p.0.iter()
                            .zip(params)
                            .zip(&self.table.params)
                            .all(|((a, b), tp)| tp.target == ParamTarget::LoadScale || a.to_bits() == b.to_bits())
                    });
                if !reuse {
                    match self.build(params) {
                        Ok((sim, base)) => {
                            self.sim = Some(sim);
                            self.base_loads = base;
                        }
                        Err(e) => return self.error(&format!("fmi2SetFMUstate: {e}")),
                    }
                }
                let scale = self.load_scale(&r.params);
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
                    && st.inputs_prev.len() == s0.inputs_prev.len();
                if !fits {
                    self.sim = None;
                    return self.error("fmi2SetFMUstate: the FMU state does not fit this model (vector sizes)");
                }
                let before = std::mem::replace(&mut sim.state, st.clone());
                // finite values can still overflow in the outputs (fuzz finding: a coordinate
                // of 1.8e308 gave an infinite output with fmi2OK): such a state is refused
                if let Some(k) = sim.nonfinite_output() {
                    sim.state = before;
                    let name = sim.model.outputs.get(k).map(|o| o.name.clone()).unwrap_or_default();
                    return self
                        .error(&format!("fmi2SetFMUstate: corrupted FMU state: output '{name}' would not be finite"));
                }
                sim.forget_factorization();
                sim.model.loads = scaled_loads(&self.base_loads, scale);
                let c = ss.counters;
                sim.stats = Stats {
                    steps: c[0] as usize,
                    newton_iterations: c[1] as usize,
                    factorizations: c[2] as usize,
                    cutbacks: c[3] as usize,
                    element_evaluations: c[4] as usize,
                    ..Default::default()
                };
            }
            (Some(_), None) => {
                return self.error("fmi2SetFMUstate: inconsistent FMU state (simulation without preparation record)")
            }
        }
        self.run = r.clone();
        fmi2OK
    }

    /// Which calls may touch FMU states.
    pub fn state_allowed(&mut self, func: &str) -> R {
        self.require(func, &[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error])
    }

    /// Serialized form of a snapshot (see `state.rs`).
    pub fn serialize(&self, snap: &Snapshot) -> Vec<u8> {
        super::state::encode(snap, &self.guid)
    }

    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot, fmi2Status> {
        match super::state::decode(bytes, &self.guid) {
            Ok(s) => {
                if s.run.params.len() != self.table.params.len() || s.run.inputs.len() != self.table.inputs.len() {
                    return Err(self.error("fmi2DeSerializeFMUstate: the state does not fit this model"));
                }
                Ok(s)
            }
            Err(e) => Err(self.error(&format!("fmi2DeSerializeFMUstate: {e}"))),
        }
    }

    /// Unsupported optional functions.
    pub fn unsupported(&mut self, func: &str, why: &str) -> fmi2Status {
        self.error(&format!("{func}: not supported ({why})"))
    }

    /// Causality of a value reference (for tests).
    pub fn causality(&self, vr: u32) -> Option<Causality> {
        self.table.by_vr(vr).map(|v| v.causality)
    }
}
