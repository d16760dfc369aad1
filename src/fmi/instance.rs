//! One FMU instance: the state machine (`machine.rs`) around the model side (`adapter.rs`),
//! the master's logger, and the FMU states handed out to the master. In plain Rust: the C ABI
//! in `ffi.rs` only converts pointers.
//!
//! Every FMI function here first asks the machine whether the current mode accepts it (the one
//! table, `machine::allowed`), then lets the adapter do the work, then logs the reason of
//! anything that is not `fmi2OK` and moves the machine. Any `fmi2Error` puts the instance in
//! the error state.

use super::adapter::{describe, read_scene, Adapter, Fault, Run, Snapshot};
use super::logger::{Cat, Logger};
use super::machine::{Entry, Event, Function, Function3, Machine, Mode, Standard};
use super::types::*;
use super::vars::{Table, VarType};
use crate::simulation::Simulation;
use std::collections::HashSet;
use std::path::Path;

/// The name of a variable type in the words of `standard`.
fn type_name(ty: VarType, standard: Standard) -> &'static str {
    match (standard, ty) {
        (Standard::Fmi2, VarType::Real) => "Real",
        (Standard::Fmi2, VarType::Integer) => "Integer",
        (Standard::Fmi3, VarType::Real) => "Float64",
        (Standard::Fmi3, VarType::Integer) => "Int32",
    }
}

/// Magic value marking a live instance (catches some stale or foreign pointers).
const INSTANCE_MAGIC: u64 = 0x414e_4346_5348_454c;

/// An FMU instance.
pub struct Instance {
    magic: u64,
    log: Logger,
    /// The FMU's GUID (derived from the scene; serialized states carry it).
    guid: String,
    machine: Machine,
    model: Adapter,
    /// FMU states handed out by `fmi2GetFMUstate`/`fmi2DeSerializeFMUstate` and not freed: the
    /// addresses of boxed snapshots, which are the master's `fmi2FMUstate` handles.
    states: HashSet<usize>,
}

/// Why an instance could not be created.
#[derive(Debug)]
pub struct InstantiateError(pub String);

impl Instance {
    /// Creates an FMI 2.0 instance from an unpacked FMU's resources directory. `guid`, when
    /// given, must equal the GUID derived from the scene found there.
    pub fn new(
        log: Logger,
        resources: &Path,
        guid: Option<&str>,
        model_identifier: Option<&str>,
    ) -> Result<Instance, InstantiateError> {
        Instance::for_standard(Standard::Fmi2, log, resources, guid, model_identifier)
    }

    /// Creates an instance of `standard` (the GUID is FMI 3.0's instantiation token).
    pub fn for_standard(
        standard: Standard,
        log: Logger,
        resources: &Path,
        guid: Option<&str>,
        model_identifier: Option<&str>,
    ) -> Result<Instance, InstantiateError> {
        let (text, path) = read_scene(resources, model_identifier).map_err(InstantiateError)?;
        let (scene, scene_json, table, own_guid) = describe(&text, resources)
            .map_err(|e| InstantiateError(format!("the scene {} is not usable: {e}", path.display())))?;
        if let Some(g) = guid {
            if g.trim() != own_guid {
                return Err(InstantiateError(format!(
                    "fmuGUID '{g}' does not match this FMU's GUID '{own_guid}' (modelDescription.xml and binary/resources are inconsistent)"
                )));
            }
        }
        let inst = Instance {
            magic: INSTANCE_MAGIC,
            log,
            guid: own_guid,
            machine: Machine::new(standard),
            model: Adapter::new(scene, scene_json, table),
            states: HashSet::new(),
        };
        inst.log.log(
            fmi2OK,
            Cat::Events,
            &format!(
                "instantiated from {} ({} variables, GUID {})",
                path.display(),
                inst.table().vars.len(),
                inst.guid
            ),
        );
        Ok(inst)
    }

    pub fn mode(&self) -> Mode {
        self.machine.mode()
    }

    /// The variable table (value references, names, types).
    pub fn table(&self) -> &Table {
        self.model.table()
    }

    /// The simulation (after initialization).
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub fn simulation(&self) -> Option<&Simulation> {
        self.model.simulation()
    }

    /// Current FMU time.
    pub fn time(&self) -> f64 {
        self.model.time()
    }

    /// The run's values (parameters, inputs, times, status flags).
    pub fn run(&self) -> &Run {
        self.model.run()
    }

    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub fn logger(&self) -> &Logger {
        &self.log
    }

    /// Whether this is a live instance (not freed, not a foreign object).
    pub(crate) fn is_live(&self) -> bool {
        self.magic == INSTANCE_MAGIC
    }

    // ---------------------------------------------------------------- helpers

    /// Enters the error state, logs why and returns `fmi2Error`.
    pub(crate) fn error(&mut self, msg: &str) -> fmi2Status {
        // the mode first: the instance is in the error state even if logging fails
        self.machine.on(Event::Fail);
        self.log.log(fmi2Error, Cat::Error, msg);
        fmi2Error
    }

    fn discard(&self, msg: &str) -> fmi2Status {
        self.log.log(fmi2Discard, Cat::Discard, msg);
        fmi2Discard
    }

    fn fault(&mut self, f: Fault) -> fmi2Status {
        match f {
            Fault::Error(msg) => self.error(&msg),
            Fault::Discard(msg) => self.discard(&msg),
        }
    }

    /// The state check of every entry point: Err(`fmi2Error`, logged, error state) when the
    /// table does not accept `f` in the current mode. An FMI 3.0 instance checks the row of
    /// the FMI 3.0 function that `f` stands for.
    fn enter(&mut self, f: Function) -> Result<(), fmi2Status> {
        let checked = match (self.machine.standard(), f.fmi3()) {
            (Standard::Fmi2, _) => self.machine.check(f),
            (Standard::Fmi3, Some(g)) => self.machine.check(g),
            (Standard::Fmi3, None) => Err(format!("{}: not a function of FMI 3.0", f.name())),
        };
        checked.map_err(|msg| self.error(&msg))
    }

    /// The state check of an FMI 3.0 function that has no FMI 2.0 counterpart.
    pub(crate) fn enter3(&mut self, f: Function3) -> Result<(), fmi2Status> {
        self.machine.check(f).map_err(|msg| self.error(&msg))
    }

    /// The standard the instance was created through.
    pub fn standard(&self) -> Standard {
        self.machine.standard()
    }

    /// A NULL pointer argument `what` of `f`.
    pub(crate) fn null_arg(&mut self, f: Function, what: &str) -> fmi2Status {
        self.error(&format!("{}: {what} is NULL", f.name()))
    }

    /// Logs an FMI call (category logFmiCalls); `msg` is only formatted when that is on.
    pub(crate) fn trace(&self, msg: impl FnOnce() -> String) {
        if self.log.enabled(Cat::Calls) {
            self.log.log(fmi2OK, Cat::Calls, &msg());
        }
    }

    // ---------------------------------------------------------------- life cycle

    pub fn set_debug_logging(&mut self, on: bool, cats: &[&str]) -> fmi2Status {
        if let Err(s) = self.enter(Function::SetDebugLogging) {
            return s;
        }
        match self.log.set_debug_logging(on, cats) {
            Ok(()) => fmi2OK,
            Err(e) => self.error(&format!("fmi2SetDebugLogging: {e}")),
        }
    }

    /// Whether `fmi2FreeInstance` may free the instance now (a refusal is logged).
    pub(crate) fn may_free(&mut self) -> bool {
        self.enter(Function::FreeInstance).is_ok()
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> fmi2Status {
        if let Err(s) = self.enter(Function::SetupExperiment) {
            return s;
        }
        match self.model.setup_experiment(tolerance, start, stop, &self.log) {
            Ok(()) => fmi2OK,
            Err(e) => self.error(&e),
        }
    }

    pub fn enter_initialization_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.enter(Function::EnterInitializationMode) {
            return s;
        }
        if !self.run().setup_done {
            self.log.log(fmi2OK, Cat::Events, "fmi2SetupExperiment was not called: start time 0, no stop time");
        }
        self.machine.on(Event::EnterInitialization);
        fmi2OK
    }

    pub fn exit_initialization_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.enter(Function::ExitInitializationMode) {
            return s;
        }
        if let Err(e) = self.model.initialize(&self.log) {
            return self.error(&e);
        }
        self.machine.on(Event::ExitInitialization);
        self.log.log(fmi2OK, Cat::Events, &format!("initialized at t = {}", self.time()));
        fmi2OK
    }

    pub fn terminate(&mut self) -> fmi2Status {
        if let Err(s) = self.enter(Function::Terminate) {
            return s;
        }
        if self.mode() == Mode::Terminated {
            self.log.log(fmi2OK, Cat::Events, "fmi2Terminate: already terminated");
            return fmi2OK;
        }
        self.machine.on(Event::Terminate);
        self.log.log(fmi2OK, Cat::Events, &format!("terminated at t = {}", self.time()));
        fmi2OK
    }

    /// Back to exactly the state after `fmi2Instantiate` (FMU states handed out stay valid).
    pub fn reset(&mut self) -> fmi2Status {
        if let Err(s) = self.enter(Function::Reset) {
            return s;
        }
        self.model.reset();
        self.machine.on(Event::Reset);
        self.log.log(fmi2OK, Cat::Events, "reset");
        fmi2OK
    }

    // ---------------------------------------------------------------- get / set

    fn get_any(&mut self, f: Function, ty: VarType, vrs: &[u32], out: &mut dyn FnMut(usize, f64)) -> fmi2Status {
        if vrs.is_empty() {
            return fmi2OK;
        }
        if let Err(s) = self.enter(f) {
            return s;
        }
        let mode = self.mode();
        for (i, &vr) in vrs.iter().enumerate() {
            let value = self
                .model
                .var_of(f.name(), vr, ty)
                .and_then(|idx| self.model.get_value(f.name(), idx, mode, &self.log));
            match value {
                Ok(v) => out(i, v),
                Err(e) => return self.error(&e),
            }
        }
        fmi2OK
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> fmi2Status {
        self.get_any(Function::GetReal, VarType::Real, vrs, &mut |i, v| values[i] = v)
    }

    pub fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> fmi2Status {
        self.get_any(Function::GetInteger, VarType::Integer, vrs, &mut |i, v| values[i] = v as i32)
    }

    fn set_any(&mut self, f: Function, ty: VarType, vrs: &[u32], value: &dyn Fn(usize) -> f64) -> fmi2Status {
        if vrs.is_empty() {
            return fmi2OK;
        }
        if let Err(s) = self.enter(f) {
            return s;
        }
        let mode = self.mode();
        let mut worst = fmi2OK;
        for (i, &vr) in vrs.iter().enumerate() {
            let idx = match self.model.var_of(f.name(), vr, ty) {
                Ok(x) => x,
                Err(e) => return self.error(&e),
            };
            match self.model.set_value(f.name(), idx, value(i), mode) {
                Ok(()) => {}
                Err(Fault::Error(e)) => return self.error(&e),
                Err(Fault::Discard(e)) => worst = worst.max(self.discard(&e)),
            }
        }
        worst
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        self.set_any(Function::SetReal, VarType::Real, vrs, &|i| values[i])
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        self.set_any(Function::SetInteger, VarType::Integer, vrs, &|i| values[i] as f64)
    }

    /// `fmi2SetRealInputDerivatives`: first derivatives of inputs for the coming step (higher
    /// orders are ignored with `fmi2Warning`).
    pub fn set_real_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &[f64]) -> fmi2Status {
        let f = Function::SetRealInputDerivatives;
        if vrs.is_empty() {
            return fmi2OK;
        }
        if let Err(s) = self.enter(f) {
            return s;
        }
        let mut worst = fmi2OK;
        for (k, &vr) in vrs.iter().enumerate() {
            let idx = match self.model.var_of(f.name(), vr, VarType::Real) {
                Ok(x) => x,
                Err(e) => return self.error(&e),
            };
            match self.model.set_input_derivative(f.name(), idx, orders[k], values[k]) {
                Ok(None) => {}
                Ok(Some(w)) => {
                    self.log.log(fmi2Warning, Cat::Warning, &w);
                    worst = worst.max(fmi2Warning);
                }
                Err(Fault::Error(e)) => return self.error(&e),
                Err(Fault::Discard(e)) => worst = worst.max(self.discard(&e)),
            }
        }
        worst
    }

    /// `fmi2Get/SetBoolean` and `fmi2Get/SetString`: this FMU has no such variables.
    pub(crate) fn no_such_type(&mut self, f: Function, vrs: &[u32]) -> fmi2Status {
        if vrs.is_empty() {
            return fmi2OK;
        }
        if let Err(s) = self.enter(f) {
            return s;
        }
        self.no_such_variables(f, vrs)
    }

    /// The FMI 3.0 getters and setters of the types this FMU has no variables of.
    pub(crate) fn no_such_type3(&mut self, f: Function3, vrs: &[u32]) -> fmi2Status {
        if vrs.is_empty() {
            return fmi2OK;
        }
        if let Err(s) = self.enter3(f) {
            return s;
        }
        self.no_such_variables(f, vrs)
    }

    fn no_such_variables(&mut self, f: impl Entry, vrs: &[u32]) -> fmi2Status {
        let vr = vrs[0];
        let func = f.name();
        let msg = match self.table().by_vr(vr) {
            Some(v) => format!(
                "{func}: value reference {vr} ({}) is a {} variable; this FMU has no variables of this type",
                v.name,
                type_name(v.ty, self.standard())
            ),
            None => format!("{func}: unknown value reference {vr}"),
        };
        self.error(&msg)
    }

    // ---------------------------------------------------------------- stepping

    pub fn do_step(&mut self, tc: f64, h: f64) -> fmi2Status {
        if let Err(s) = self.enter(Function::DoStep) {
            return s;
        }
        match self.model.do_step(tc, h, &self.log) {
            Ok(()) => fmi2OK,
            Err(Fault::Discard(msg)) => {
                self.machine.on(Event::StepDiscarded);
                self.discard(&msg)
            }
            Err(f) => self.fault(f),
        }
    }

    /// `fmi2GetStatus`, `fmi2GetIntegerStatus`, `fmi2GetStringStatus`, and the kinds that
    /// `fmi2GetRealStatus`/`fmi2GetBooleanStatus` do not answer: nothing is pending.
    pub(crate) fn get_status(&mut self, f: Function, kind: fmi2StatusKind) -> fmi2Status {
        if let Err(s) = self.enter(f) {
            return s;
        }
        let func = f.name();
        if !(0..=3).contains(&kind) {
            return self.error(&format!("{func}: unknown fmi2StatusKind {kind}"));
        }
        self.discard(&format!("{func}: status kind {kind} is not available from this function (the FMU runs synchronously; use fmi2GetRealStatus(fmi2LastSuccessfulTime) or fmi2GetBooleanStatus(fmi2Terminated))"))
    }

    pub fn get_real_status(&mut self, kind: fmi2StatusKind, value: &mut f64) -> fmi2Status {
        if kind != fmi2LastSuccessfulTime {
            return self.get_status(Function::GetRealStatus, kind);
        }
        if let Err(s) = self.enter(Function::GetRealStatus) {
            return s;
        }
        *value = self.run().last_successful_time;
        fmi2OK
    }

    pub fn get_boolean_status(&mut self, kind: fmi2StatusKind, value: &mut i32) -> fmi2Status {
        if kind != fmi2Terminated {
            return self.get_status(Function::GetBooleanStatus, kind);
        }
        if let Err(s) = self.enter(Function::GetBooleanStatus) {
            return s;
        }
        *value = self.run().terminated as i32;
        fmi2OK
    }

    /// The optional functions this FMU does not provide: refused in every state, with the
    /// reason (`machine::unsupported`).
    pub(crate) fn unsupported(&mut self, f: Function) -> fmi2Status {
        match self.enter(f) {
            Err(s) => s,
            Ok(()) => unreachable!("{} is accepted by the table but not provided", f.name()),
        }
    }

    /// The FMI 3.0 functions this FMU does not provide (`machine::unsupported3`).
    pub(crate) fn unsupported3(&mut self, f: Function3) -> fmi2Status {
        match self.enter3(f) {
            Err(s) => s,
            Ok(()) => unreachable!("{} is accepted by the table but not provided", f.name()),
        }
    }

    // ---------------------------------------------------------------- FMU state

    /// Captures the FMU state, as `fmi2GetFMUstate` (accepted in every state).
    pub fn snapshot(&mut self) -> Snapshot {
        self.model.snapshot(self.machine.mode())
    }

    /// Restores a snapshot (from this instance or deserialized), as `fmi2SetFMUstate`.
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    pub fn restore(&mut self, snap: &Snapshot) -> fmi2Status {
        if let Err(s) = self.enter(Function::SetFMUstate) {
            return s;
        }
        self.apply(snap)
    }

    fn apply(&mut self, snap: &Snapshot) -> fmi2Status {
        match self.model.restore(snap) {
            Ok(()) => {
                self.machine.on(Event::Restore(snap.mode));
                fmi2OK
            }
            Err(e) => self.error(&e),
        }
    }

    /// Serialized form of a snapshot (see `state.rs`).
    pub fn serialize(&self, snap: &Snapshot) -> Vec<u8> {
        super::state::encode(snap, &self.guid)
    }

    /// A snapshot from serialized bytes, as `fmi2DeSerializeFMUstate`.
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot, fmi2Status> {
        self.enter(Function::DeSerializeFMUstate)?;
        match super::state::decode(bytes, &self.guid) {
            Ok(s) if self.model.fits(&s) => Ok(s),
            Ok(_) => Err(self.error("fmi2DeSerializeFMUstate: the state does not fit this model")),
            Err(e) => Err(self.error(&format!("fmi2DeSerializeFMUstate: {e}"))),
        }
    }

    // ------------------------------------------- FMU states handed to the master (handles)

    /// Whether `h` is a state handed out by this instance and not freed.
    pub fn owns_state(&self, h: fmi2FMUstate) -> bool {
        !h.is_null() && self.states.contains(&(h as usize))
    }

    /// Hands out a new state.
    fn keep(&mut self, snap: Snapshot) -> fmi2FMUstate {
        let p = Box::into_raw(Box::new(snap));
        self.states.insert(p as usize);
        p as fmi2FMUstate
    }

    /// The state behind a handle of this instance.
    fn state(&self, h: fmi2FMUstate) -> Option<&Snapshot> {
        // SAFETY: an owned handle is a live Box<Snapshot> made by `keep`.
        self.owns_state(h).then(|| unsafe { &*(h as *const Snapshot) })
    }

    fn state_mut(&mut self, h: fmi2FMUstate) -> Option<&mut Snapshot> {
        // SAFETY: as in `state`; `&mut self` makes this the only reference.
        self.owns_state(h).then(|| unsafe { &mut *(h as *mut Snapshot) })
    }

    /// Stores `snap` in the state `cur` if it is one of ours, else in a new one.
    fn store(&mut self, cur: fmi2FMUstate, snap: Snapshot) -> fmi2FMUstate {
        match self.state_mut(cur) {
            Some(s) => {
                *s = snap;
                cur
            }
            None => self.keep(snap),
        }
    }

    /// `fmi2GetFMUstate` with `*FMUstate == cur`: the state written (`cur` itself or a new one).
    pub(crate) fn get_fmu_state(&mut self, cur: fmi2FMUstate) -> Result<fmi2FMUstate, fmi2Status> {
        self.enter(Function::GetFMUstate)?;
        let snap = self.snapshot();
        if !cur.is_null() && !self.owns_state(cur) {
            return Err(self.error("fmi2GetFMUstate: *FMUstate is neither NULL nor a state of this instance"));
        }
        let h = self.store(cur, snap);
        self.trace(|| format!("fmi2GetFMUstate -> {h:p} at t = {}", self.time()));
        Ok(h)
    }

    /// `fmi2SetFMUstate`.
    pub(crate) fn set_fmu_state(&mut self, h: fmi2FMUstate) -> fmi2Status {
        if let Err(s) = self.enter(Function::SetFMUstate) {
            return s;
        }
        let Some(snap) = self.state(h).cloned() else {
            return self.error("fmi2SetFMUstate: FMUstate is NULL or not a state of this instance");
        };
        self.trace(|| format!("fmi2SetFMUstate({h:p})"));
        self.apply(&snap)
    }

    /// `fmi2FreeFMUstate` of the handle `h` (NULL: nothing to free).
    pub(crate) fn free_fmu_state(&mut self, h: fmi2FMUstate) -> fmi2Status {
        if let Err(s) = self.enter(Function::FreeFMUstate) {
            return s;
        }
        if h.is_null() {
            return fmi2OK;
        }
        if !self.states.remove(&(h as usize)) {
            return self.error("fmi2FreeFMUstate: not a state of this instance (already freed?)");
        }
        // SAFETY: made by `keep` and just taken out of the set.
        drop(unsafe { Box::from_raw(h as *mut Snapshot) });
        fmi2OK
    }

    /// The bytes of the state `h`, for `fmi2SerializedFMUstateSize` and `fmi2SerializeFMUstate`
    /// (`f`).
    pub(crate) fn serialize_fmu_state(&mut self, f: Function, h: fmi2FMUstate) -> Result<Vec<u8>, fmi2Status> {
        self.enter(f)?;
        match self.state(h) {
            Some(s) => Ok(self.serialize(s)),
            None => Err(self.error(&format!("{}: FMUstate is NULL or not a state of this instance", f.name()))),
        }
    }

    /// `fmi2DeSerializeFMUstate` into `*FMUstate == cur`: the state written (`cur` itself if it
    /// is one of ours, else a new one).
    pub(crate) fn deserialize_fmu_state(
        &mut self,
        bytes: &[u8],
        cur: fmi2FMUstate,
    ) -> Result<fmi2FMUstate, fmi2Status> {
        let snap = self.deserialize(bytes)?;
        Ok(self.store(cur, snap))
    }
}

impl Drop for Instance {
    /// Frees the FMU states the master did not free.
    fn drop(&mut self) {
        for p in self.states.drain() {
            // SAFETY: made by `keep`, not freed (they leave the set when freed).
            drop(unsafe { Box::from_raw(p as *mut Snapshot) });
        }
        self.magic = 0;
    }
}
