//! The Co-Simulation state machine of one instance: its modes, the one table per standard of
//! where each function is accepted (`allowed` for FMI 2.0, `allowed3` for FMI 3.0), the
//! functions this FMU does not provide (`unsupported`, `unsupported3`), and the transitions
//! (`Machine::on`). Nothing here knows the model.
//!
//! An FMI 3.0 instance runs the same model side through the FMI 2.0 entry points of
//! `instance.rs`: each of those functions names its FMI 3.0 counterpart (`Function::fmi3`),
//! whose row of the FMI 3.0 table is checked, and log messages are worded for the standard of
//! the instance (`fmi3_text`).
//!
//! The table is the one source of the state rules: every entry point checks its mode with
//! `Machine::check`, the unit tests write the table to `tests/fmu/allowed_states.json` (and
//! fail when the committed file differs), and the fmpy misuse matrix
//! (`tests/fmu/test_misuse_matrix.py`) reads its expectations from that file.
//!
//! Two rules precede the table: NULL pointers are dealt with first (`ffi.rs`: refused, or a
//! no-op for `fmi2FreeFMUstate`), and a call on an empty array (`nvr == 0`) of the get/set and
//! input/output-derivative functions does nothing and returns `fmi2OK` in every state.

/// The states of the co-simulation state machine this FMU can be in (its steps are synchronous:
/// no Step In Progress or Step Canceled).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Instantiated = 0,
    InitializationMode = 1,
    StepComplete = 2,
    StepFailed = 3,
    Terminated = 4,
    Error = 5,
}

use Mode::*;

impl Mode {
    /// Every mode, in the order of their numbers.
    pub(crate) const ALL: [Mode; 6] = [Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error];

    /// The mode stored as `v` in a serialized FMU state.
    pub(crate) fn from_u8(v: u8) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| *m as u8 == v)
    }

    /// The name used in log messages (and in `allowed_states.json`).
    pub(crate) fn name(self) -> &'static str {
        match self {
            Instantiated => "Instantiated",
            InitializationMode => "Initialization Mode",
            StepComplete => "Step Complete",
            StepFailed => "Step Failed",
            Terminated => "Terminated",
            Error => "Error",
        }
    }

    /// The name in the words of `standard` (FMI 3.0 calls Step Complete "Step Mode").
    pub(crate) fn name_in(self, standard: Standard) -> &'static str {
        match (standard, self) {
            (Standard::Fmi3, StepComplete) => "Step Mode",
            _ => self.name(),
        }
    }
}

/// The FMI standard an instance was created through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Standard {
    Fmi2,
    Fmi3,
}

/// The modes an FMI 3.0 instance can be in (no Step Failed: a discarded step leaves it in Step
/// Mode at the start of the step, and the master may retry).
pub(crate) const MODES3: [Mode; 5] = [Instantiated, InitializationMode, StepComplete, Terminated, Error];

/// A function of one standard's table.
pub(crate) trait Entry: Copy {
    /// The exported name.
    fn name(self) -> &'static str;
    /// The modes in which it is accepted.
    fn allowed(self) -> &'static [Mode];
    /// Why it is not provided; None for the provided ones.
    fn unsupported(self) -> Option<&'static str>;
}

/// Declares a function enum from one list of names: the enum, every function in the standard's
/// order (`ALL`, for the tests) and the exported name `<prefix><Name>`.
macro_rules! functions {
    ($(#[$doc:meta])* $enum:ident, $prefix:literal, $($f:ident),* $(,)?) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub(crate) enum $enum {
            $($f,)*
        }

        impl $enum {
            /// Every function, in the order of the standard's header.
            #[allow(dead_code)] // FMI 3.0's: by the tests only
            pub(crate) const ALL: [$enum; [$($enum::$f),*].len()] = [$($enum::$f,)*];

            /// The exported name.
            pub(crate) fn name(self) -> &'static str {
                match self {
                    $($enum::$f => concat!($prefix, stringify!($f)),)*
                }
            }
        }
    };
}

functions!(
    /// The FMI 2.0 functions that take an `fmi2Component` (`fmi2GetTypesPlatform`,
    /// `fmi2GetVersion` and `fmi2Instantiate` have no instance and no state).
    Function,
    "fmi2",
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
);

functions!(
    /// The FMI 3.0 functions that take an `fmi3Instance` (`fmi3GetVersion` and the three
    /// `fmi3Instantiate...` functions have no instance and no state). The Model Exchange and
    /// Scheduled Execution ones are exported (masters load every function) and refuse.
    Function3,
    "fmi3",
    SetDebugLogging,
    FreeInstance,
    EnterInitializationMode,
    ExitInitializationMode,
    EnterEventMode,
    Terminate,
    Reset,
    GetFloat32,
    GetFloat64,
    GetInt8,
    GetUInt8,
    GetInt16,
    GetUInt16,
    GetInt32,
    GetUInt32,
    GetInt64,
    GetUInt64,
    GetBoolean,
    GetString,
    GetBinary,
    GetClock,
    SetFloat32,
    SetFloat64,
    SetInt8,
    SetUInt8,
    SetInt16,
    SetUInt16,
    SetInt32,
    SetUInt32,
    SetInt64,
    SetUInt64,
    SetBoolean,
    SetString,
    SetBinary,
    SetClock,
    GetNumberOfVariableDependencies,
    GetVariableDependencies,
    GetFMUState,
    SetFMUState,
    FreeFMUState,
    SerializedFMUStateSize,
    SerializeFMUState,
    DeserializeFMUState,
    GetDirectionalDerivative,
    GetAdjointDerivative,
    EnterConfigurationMode,
    ExitConfigurationMode,
    GetIntervalDecimal,
    GetIntervalFraction,
    GetShiftDecimal,
    GetShiftFraction,
    SetIntervalDecimal,
    SetIntervalFraction,
    SetShiftDecimal,
    SetShiftFraction,
    EvaluateDiscreteStates,
    UpdateDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetContinuousStateDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
    GetNumberOfEventIndicators,
    GetNumberOfContinuousStates,
    EnterStepMode,
    GetOutputDerivatives,
    DoStep,
    ActivateModelPartition,
);

impl Function {
    /// The FMI 3.0 function that does what this one does (the row of the FMI 3.0 table an FMI
    /// 3.0 instance checks); None for the FMI 2.0 functions without one.
    pub(crate) fn fmi3(self) -> Option<Function3> {
        use Function as F;
        use Function3 as G;
        Some(match self {
            F::SetDebugLogging => G::SetDebugLogging,
            F::FreeInstance => G::FreeInstance,
            F::SetupExperiment | F::EnterInitializationMode => G::EnterInitializationMode,
            F::ExitInitializationMode => G::ExitInitializationMode,
            F::Terminate => G::Terminate,
            F::Reset => G::Reset,
            F::GetReal => G::GetFloat64,
            F::GetInteger => G::GetInt32,
            F::GetBoolean => G::GetBoolean,
            F::GetString => G::GetString,
            F::SetReal => G::SetFloat64,
            F::SetInteger => G::SetInt32,
            F::SetBoolean => G::SetBoolean,
            F::SetString => G::SetString,
            F::GetFMUstate => G::GetFMUState,
            F::SetFMUstate => G::SetFMUState,
            F::FreeFMUstate => G::FreeFMUState,
            F::SerializedFMUstateSize => G::SerializedFMUStateSize,
            F::SerializeFMUstate => G::SerializeFMUState,
            F::DeSerializeFMUstate => G::DeserializeFMUState,
            F::GetDirectionalDerivative => G::GetDirectionalDerivative,
            F::GetRealOutputDerivatives => G::GetOutputDerivatives,
            F::DoStep => G::DoStep,
            F::SetRealInputDerivatives
            | F::CancelStep
            | F::GetStatus
            | F::GetRealStatus
            | F::GetIntegerStatus
            | F::GetBooleanStatus
            | F::GetStringStatus => return None,
        })
    }
}

/// The names FMI 2.0 messages use and their FMI 3.0 words (function names follow
/// `Function::fmi3`).
const FMI3_WORDS: &[(&str, &str)] = &[
    ("fmi2Instantiate", "fmi3InstantiateCoSimulation"),
    ("fmi2LastSuccessfulTime", "lastSuccessfulTime"),
    ("fmi2Terminated", "terminated"),
    ("fmi2Component", "fmi3Instance"),
    ("fmi2FMUstate", "fmi3FMUState"),
    ("fmi2StatusKind", "status kind"),
];

/// A message of the model side (written with FMI 2.0 names) in FMI 3.0 words: every `fmi2Name`
/// becomes the FMI 3.0 name of that function (`fmi2GetReal` -> `fmi3GetFloat64`) or word, other
/// `fmi2...` names `fmi3...`.
pub(crate) fn fmi3_text(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len() + 16);
    let mut rest = msg;
    while let Some(k) = rest.find("fmi2") {
        out.push_str(&rest[..k]);
        let tail = &rest[k..];
        let end = tail[4..].find(|c: char| !c.is_ascii_alphanumeric()).map_or(tail.len(), |e| e + 4);
        let word = &tail[..end];
        let function = Function::ALL.iter().find(|f| f.name() == word).and_then(|f| f.fmi3());
        match (function, FMI3_WORDS.iter().find(|(n, _)| *n == word)) {
            (Some(f), _) => out.push_str(f.name()),
            (None, Some((_, w))) => out.push_str(w),
            (None, None) => {
                out.push_str("fmi3");
                out.push_str(&word[4..]);
            }
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

const ALL: &[Mode] = &Mode::ALL;
/// After a discarded step (Step Failed) FMI 2.0 allows only getters, status functions, the FMU
/// state functions, `fmi2Terminate`, `fmi2Reset` and `fmi2FreeInstance`: neither setters nor
/// `fmi2DoStep` (a master goes on by `fmi2SetFMUstate` to a saved state).
const STEP: &[Mode] = &[StepComplete];
/// Inputs and parameters may also be set in Instantiated, before `fmi2SetupExperiment`: not in
/// the standard's table for inputs, but fmpy does it (harmless). Which parameters may be set
/// after initialization (the tunable ones) is the variable table's business.
const SET: &[Mode] = &[Instantiated, InitializationMode, StepComplete];
/// Values stay readable after a failed step, after termination and, for debugging, in the
/// error state.
const GET: &[Mode] = &[InitializationMode, StepComplete, StepFailed, Terminated, Error];
const STATUS: &[Mode] = &[StepComplete, StepFailed, Terminated];

/// The modes in which `f` is accepted: the one allowed-state table of this FMU (the standard's
/// table, section 4.2 of FMI 2.0, with the leniencies of docs/fmi.md). A call in another mode
/// is refused with `fmi2Error` and puts the instance in the error state.
pub(crate) fn allowed(f: Function) -> &'static [Mode] {
    use Function::*;
    match f {
        SetDebugLogging | FreeInstance | Reset => ALL,
        SetupExperiment | EnterInitializationMode => &[Instantiated],
        ExitInitializationMode => &[InitializationMode],
        // a second fmi2Terminate is fine
        Terminate => &[StepComplete, StepFailed, Terminated],
        GetReal | GetInteger | GetBoolean | GetString => GET,
        SetReal | SetInteger | SetBoolean | SetString => SET,
        GetFMUstate | SetFMUstate | FreeFMUstate | SerializedFMUstateSize | SerializeFMUstate | DeSerializeFMUstate => {
            ALL
        }
        DoStep => STEP,
        SetRealInputDerivatives => SET,
        GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => STATUS,
        // not provided (see `unsupported`): refused in every state
        GetDirectionalDerivative | GetRealOutputDerivatives | CancelStep => &[],
    }
}

/// Why a function this FMU does not provide is refused (the model description declares the
/// capability false); None for the provided ones.
pub(crate) fn unsupported(f: Function) -> Option<&'static str> {
    use Function::*;
    match f {
        GetDirectionalDerivative => Some("providesDirectionalDerivative = false"),
        GetRealOutputDerivatives => Some("maxOutputDerivativeOrder = 0"),
        CancelStep => Some("fmi2DoStep runs synchronously: there is no step in progress"),
        _ => None,
    }
}

impl Entry for Function {
    fn name(self) -> &'static str {
        Function::name(self)
    }
    fn allowed(self) -> &'static [Mode] {
        allowed(self)
    }
    fn unsupported(self) -> Option<&'static str> {
        unsupported(self)
    }
}

const ALL3: &[Mode] = &MODES3;
/// Values stay readable after termination and, for debugging, in the error state.
const GET3: &[Mode] = &[InitializationMode, StepComplete, Terminated, Error];
/// Inputs and parameters with an exact start value may be set in Instantiated (FMI 3.0 allows
/// it); which parameters may be set in Step Mode (the tunable ones) is the variable table's
/// business.
const SET3: &[Mode] = &[Instantiated, InitializationMode, StepComplete];

/// The FMI 3.0 table (Co-Simulation without Event Mode: after initialization the instance is in
/// Step Mode; a discarded step leaves it there, at the start of the step). A call in another
/// mode is refused with `fmi3Error` and puts the instance in the error state.
pub(crate) fn allowed3(f: Function3) -> &'static [Mode] {
    use Function3::*;
    match f {
        SetDebugLogging | FreeInstance | Reset => ALL3,
        EnterInitializationMode => &[Instantiated],
        ExitInitializationMode => &[InitializationMode],
        // a second fmi3Terminate is fine
        Terminate => &[StepComplete, Terminated],
        GetFloat32 | GetFloat64 | GetInt8 | GetUInt8 | GetInt16 | GetUInt16 | GetInt32 | GetUInt32 | GetInt64
        | GetUInt64 | GetBoolean | GetString | GetBinary | GetClock => GET3,
        SetFloat32 | SetFloat64 | SetInt8 | SetUInt8 | SetInt16 | SetUInt16 | SetInt32 | SetUInt32 | SetInt64
        | SetUInt64 | SetBoolean | SetString | SetBinary | SetClock => SET3,
        GetFMUState | SetFMUState | FreeFMUState | SerializedFMUStateSize | SerializeFMUState | DeserializeFMUState => {
            ALL3
        }
        DoStep => &[StepComplete],
        // not provided (see `unsupported3`): refused in every state
        EnterEventMode
        | GetNumberOfVariableDependencies
        | GetVariableDependencies
        | GetDirectionalDerivative
        | GetAdjointDerivative
        | EnterConfigurationMode
        | ExitConfigurationMode
        | GetIntervalDecimal
        | GetIntervalFraction
        | GetShiftDecimal
        | GetShiftFraction
        | SetIntervalDecimal
        | SetIntervalFraction
        | SetShiftDecimal
        | SetShiftFraction
        | EvaluateDiscreteStates
        | UpdateDiscreteStates
        | EnterStepMode
        | GetOutputDerivatives
        | EnterContinuousTimeMode
        | CompletedIntegratorStep
        | SetTime
        | SetContinuousStates
        | GetContinuousStateDerivatives
        | GetEventIndicators
        | GetContinuousStates
        | GetNominalsOfContinuousStates
        | GetNumberOfEventIndicators
        | GetNumberOfContinuousStates
        | ActivateModelPartition => &[],
    }
}

/// Why an FMI 3.0 function this FMU does not provide is refused (the model description declares
/// the capability false or has no such variables); None for the provided ones.
pub(crate) fn unsupported3(f: Function3) -> Option<&'static str> {
    use Function3::*;
    match f {
        EnterEventMode | EvaluateDiscreteStates | UpdateDiscreteStates => {
            Some("hasEventMode = false: there is no Event Mode")
        }
        EnterStepMode => Some("hasEventMode = false: fmi3ExitInitializationMode enters Step Mode"),
        GetNumberOfVariableDependencies | GetVariableDependencies => Some("providesPerElementDependencies = false"),
        GetDirectionalDerivative => Some("providesDirectionalDerivatives = false"),
        GetAdjointDerivative => Some("providesAdjointDerivatives = false"),
        EnterConfigurationMode | ExitConfigurationMode => Some("there are no structural parameters"),
        GetIntervalDecimal | GetIntervalFraction | GetShiftDecimal | GetShiftFraction | SetIntervalDecimal
        | SetIntervalFraction | SetShiftDecimal | SetShiftFraction => Some("there are no clocks"),
        GetOutputDerivatives => Some("maxOutputDerivativeOrder = 0"),
        EnterContinuousTimeMode
        | CompletedIntegratorStep
        | SetTime
        | SetContinuousStates
        | GetContinuousStateDerivatives
        | GetEventIndicators
        | GetContinuousStates
        | GetNominalsOfContinuousStates
        | GetNumberOfEventIndicators
        | GetNumberOfContinuousStates => Some("a Model Exchange function: this FMU is Co-Simulation only"),
        ActivateModelPartition => Some("a Scheduled Execution function: this FMU is Co-Simulation only"),
        _ => None,
    }
}

impl Entry for Function3 {
    fn name(self) -> &'static str {
        Function3::name(self)
    }
    fn allowed(self) -> &'static [Mode] {
        allowed3(self)
    }
    fn unsupported(self) -> Option<&'static str> {
        unsupported3(self)
    }
}

/// What moves the machine from one mode to another.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Event {
    /// `fmi2EnterInitializationMode` succeeded.
    EnterInitialization,
    /// `fmi2ExitInitializationMode` succeeded (the simulation is prepared).
    ExitInitialization,
    /// `fmi2DoStep` could not complete the step (it returns `fmi2Discard`).
    StepDiscarded,
    /// `fmi2Terminate` succeeded.
    Terminate,
    /// `fmi2Reset`.
    Reset,
    /// A call returned `fmi2Error` (or panicked).
    Fail,
    /// `fmi2SetFMUstate` restored a state taken in this mode.
    Restore(Mode),
}

/// The mode after `e` in mode `from`. Events come only from calls the table accepted, so the
/// pairs not listed do not occur.
fn next(from: Mode, e: Event) -> Mode {
    match (from, e) {
        (_, Event::Fail) => Error,
        (_, Event::Reset) => Instantiated,
        (_, Event::Restore(m)) => m,
        (Instantiated, Event::EnterInitialization) => InitializationMode,
        (InitializationMode, Event::ExitInitialization) => StepComplete,
        (StepComplete, Event::StepDiscarded) => StepFailed,
        (StepComplete | StepFailed | Terminated, Event::Terminate) => Terminated,
        (m, e) => {
            debug_assert!(false, "no transition for {e:?} in {m:?}");
            m
        }
    }
}

/// The mode of one instance, and the standard whose table it follows.
#[derive(Debug)]
pub(crate) struct Machine {
    mode: Mode,
    standard: Standard,
}

impl Machine {
    /// The machine after `fmi2Instantiate` (or `fmi3InstantiateCoSimulation`).
    pub(crate) fn new(standard: Standard) -> Machine {
        Machine { mode: Instantiated, standard }
    }

    pub(crate) fn mode(&self) -> Mode {
        self.mode
    }

    pub(crate) fn standard(&self) -> Standard {
        self.standard
    }

    /// Whether `f` may be called now; Err is the message of the refusal.
    pub(crate) fn check(&self, f: impl Entry) -> Result<(), String> {
        let allowed = f.allowed();
        if allowed.contains(&self.mode) {
            return Ok(());
        }
        if let Some(why) = f.unsupported() {
            return Err(format!("{}: not supported ({why})", f.name()));
        }
        let std = self.standard;
        let list: Vec<&str> = allowed.iter().map(|m| m.name_in(std)).collect();
        Err(format!("{}: not allowed in state {} (allowed in: {})", f.name(), self.mode.name_in(std), list.join(", ")))
    }

    /// Takes the transition of `e`; a discarded step leaves an FMI 3.0 instance in Step Mode.
    pub(crate) fn on(&mut self, e: Event) {
        if self.standard == Standard::Fmi3 && e == Event::StepDiscarded {
            return;
        }
        self.mode = next(self.mode, e);
    }
}

/// A table as JSON (what `tests/fmu/allowed_states.json` and `allowed_states_fmi3.json`
/// hold): the modes, the allowed modes of every function, and the reasons of the unsupported
/// ones. One function per line.
#[cfg(test)]
fn table_json<E: Entry>(standard: Standard, modes: &[Mode], functions: &[E], source: &str) -> String {
    let q = |s: &str| serde_json::to_string(s).unwrap();
    let list = |ms: &[Mode]| ms.iter().map(|m| q(m.name_in(standard))).collect::<Vec<_>>().join(", ");
    let mut o = String::from("{\n");
    o.push_str(&format!(
        "  \"about\": {},\n",
        q(&format!("The allowed-state table of the FMU (src/fmi/machine.rs, {source}), written by its unit tests: do not edit."))
    ));
    o.push_str(&format!("  \"modes\": [{}],\n", list(modes)));
    let allowed: Vec<String> =
        functions.iter().map(|&f| format!("    {}: [{}]", q(f.name()), list(f.allowed()))).collect();
    o.push_str(&format!("  \"allowed\": {{\n{}\n  }},\n", allowed.join(",\n")));
    let unsupported: Vec<String> = functions
        .iter()
        .filter_map(|&f| f.unsupported().map(|why| format!("    {}: {}", q(f.name()), q(why))))
        .collect();
    o.push_str(&format!("  \"unsupported\": {{\n{}\n  }}\n", unsupported.join(",\n")));
    o.push_str("}\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Compares a committed JSON table with `want`: rewritten and failing when it differs.
    fn committed(file: &str, want: &str, functions: usize) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu").join(file);
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        if have != want {
            std::fs::write(&path, want).unwrap();
            panic!(
                "{} did not match the table in src/fmi/machine.rs; it has been rewritten: commit it",
                path.display()
            );
        }
        let v: serde_json::Value = serde_json::from_str(want).unwrap();
        assert_eq!(v["allowed"].as_object().unwrap().len(), functions);
    }

    /// The committed JSON files are the tables.
    #[test]
    fn committed_tables_are_current() {
        let want = table_json(Standard::Fmi2, &Mode::ALL, &Function::ALL, "fn allowed");
        committed("allowed_states.json", &want, Function::ALL.len());
        let want = table_json(Standard::Fmi3, &MODES3, &Function3::ALL, "fn allowed3");
        committed("allowed_states_fmi3.json", &want, Function3::ALL.len());
    }

    #[test]
    fn unsupported_functions_are_refused_everywhere() {
        fn check<E: Entry + std::fmt::Debug>(standard: Standard, functions: &[E]) {
            for &f in functions {
                if f.unsupported().is_some() {
                    assert!(f.allowed().is_empty(), "{f:?}");
                    for m in Mode::ALL {
                        let err = Machine { mode: m, standard }.check(f).unwrap_err();
                        assert!(err.starts_with(&format!("{}: not supported (", f.name())), "{err}");
                    }
                }
            }
        }
        check(Standard::Fmi2, &Function::ALL);
        check(Standard::Fmi3, &Function3::ALL);
    }

    /// Every FMI 3.0 function is either provided somewhere or says why not; every FMI 2.0
    /// function with a counterpart maps to a provided one, allowed where the FMI 2.0 one is
    /// (less Step Failed, which FMI 3.0 does not have).
    #[test]
    fn the_fmi3_table_covers_the_fmi2_functions() {
        for f in Function3::ALL {
            assert!(!f.allowed().is_empty() || f.unsupported().is_some(), "{f:?}");
            assert!(f.allowed().iter().all(|m| MODES3.contains(m)), "{f:?}");
        }
        for f in Function::ALL {
            let Some(g) = f.fmi3() else { continue };
            let want: Vec<Mode> = allowed(f).iter().copied().filter(|m| *m != StepFailed).collect();
            if f != Function::SetDebugLogging && f != Function::FreeInstance && f != Function::Reset {
                assert_eq!(want.is_empty(), allowed3(g).is_empty(), "{f:?} -> {g:?}");
            }
            for m in &want {
                assert!(allowed3(g).contains(m), "{f:?} allowed in {m:?}, {g:?} is not");
            }
        }
    }

    #[test]
    fn fmi3_messages() {
        assert_eq!(
            fmi3_text("fmi2GetReal: value reference 3 (x) is a Integer variable; fmi2SetupExperiment, fmi2Foo, fmi2LastSuccessfulTime."),
            "fmi3GetFloat64: value reference 3 (x) is a Integer variable; fmi3EnterInitializationMode, fmi3Foo, lastSuccessfulTime."
        );
        assert_eq!(fmi3_text("no names"), "no names");
        assert_eq!(fmi3_text("fmi2"), "fmi3");
    }

    #[test]
    fn refusals_name_the_state_and_the_allowed_ones() {
        let m = Machine { mode: Terminated, standard: Standard::Fmi2 };
        assert_eq!(
            m.check(Function::DoStep).unwrap_err(),
            "fmi2DoStep: not allowed in state Terminated (allowed in: Step Complete)"
        );
        assert!(m.check(Function::GetReal).is_ok());
        let m = Machine { mode: Terminated, standard: Standard::Fmi3 };
        assert_eq!(
            m.check(Function3::DoStep).unwrap_err(),
            "fmi3DoStep: not allowed in state Terminated (allowed in: Step Mode)"
        );
        for (k, mode) in Mode::ALL.into_iter().enumerate() {
            assert_eq!(Mode::from_u8(k as u8), Some(mode));
        }
        assert_eq!(Mode::from_u8(6), None);
    }

    #[test]
    fn transitions() {
        let mut m = Machine::new(Standard::Fmi2);
        for (e, want) in [
            (Event::EnterInitialization, InitializationMode),
            (Event::ExitInitialization, StepComplete),
            (Event::StepDiscarded, StepFailed),
            (Event::Terminate, Terminated),
            (Event::Terminate, Terminated),
            (Event::Fail, Error),
            (Event::Restore(StepFailed), StepFailed),
            (Event::Reset, Instantiated),
        ] {
            m.on(e);
            assert_eq!(m.mode(), want, "after {e:?}");
        }
        let mut m = Machine::new(Standard::Fmi3);
        for (e, want) in [
            (Event::EnterInitialization, InitializationMode),
            (Event::ExitInitialization, StepComplete),
            (Event::StepDiscarded, StepComplete),
            (Event::Terminate, Terminated),
        ] {
            m.on(e);
            assert_eq!(m.mode(), want, "after {e:?}");
        }
    }
}
