//! The FMI 2.0 Co-Simulation state machine of one instance: its modes, the one table of where
//! each function is accepted (`allowed`), the functions this FMU does not provide
//! (`unsupported`), and the transitions (`Machine::on`). Nothing here knows the model.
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
}

/// Declares [`Function`] from one list of names: the enum, every function in the standard's
/// order (`Function::ALL`, for the tests) and the exported name `fmi2<Name>`.
macro_rules! functions {
    ($($f:ident),* $(,)?) => {
        /// The FMI functions that take an `fmi2Component` (`fmi2GetTypesPlatform`,
        /// `fmi2GetVersion` and `fmi2Instantiate` have no instance and no state).
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub(crate) enum Function {
            $($f,)*
        }

        impl Function {
            /// Every function, in the order of the standard's header.
            #[cfg(test)]
            pub(crate) const ALL: [Function; [$(Function::$f),*].len()] = [$(Function::$f,)*];

            /// The exported name.
            pub(crate) fn name(self) -> &'static str {
                match self {
                    $(Function::$f => concat!("fmi2", stringify!($f)),)*
                }
            }
        }
    };
}

functions!(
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

/// The mode of one instance.
#[derive(Debug)]
pub(crate) struct Machine {
    mode: Mode,
}

impl Machine {
    /// The machine after `fmi2Instantiate`.
    pub(crate) fn new() -> Machine {
        Machine { mode: Instantiated }
    }

    pub(crate) fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether `f` may be called now; Err is the message of the refusal.
    pub(crate) fn check(&self, f: Function) -> Result<(), String> {
        let allowed = allowed(f);
        if allowed.contains(&self.mode) {
            return Ok(());
        }
        if let Some(why) = unsupported(f) {
            return Err(format!("{}: not supported ({why})", f.name()));
        }
        let list: Vec<&str> = allowed.iter().map(|m| m.name()).collect();
        Err(format!("{}: not allowed in state {} (allowed in: {})", f.name(), self.mode.name(), list.join(", ")))
    }

    /// Takes the transition of `e`.
    pub(crate) fn on(&mut self, e: Event) {
        self.mode = next(self.mode, e);
    }
}

/// The table as JSON (what `tests/fmu/allowed_states.json` holds): the modes, the allowed modes
/// of every function, and the reasons of the unsupported ones. One function per line.
#[cfg(test)]
pub(crate) fn table_json() -> String {
    let q = |s: &str| serde_json::to_string(s).unwrap();
    let modes = |ms: &[Mode]| ms.iter().map(|m| q(m.name())).collect::<Vec<_>>().join(", ");
    let mut o = String::from("{\n");
    o.push_str(&format!(
        "  \"about\": {},\n",
        q("The allowed-state table of the FMU (src/fmi/machine.rs, fn allowed), written by its unit tests: do not edit.")
    ));
    o.push_str(&format!("  \"modes\": [{}],\n", modes(&Mode::ALL)));
    let allowed: Vec<String> =
        Function::ALL.iter().map(|&f| format!("    {}: [{}]", q(f.name()), modes(allowed(f)))).collect();
    o.push_str(&format!("  \"allowed\": {{\n{}\n  }},\n", allowed.join(",\n")));
    let unsupported: Vec<String> = Function::ALL
        .iter()
        .filter_map(|&f| unsupported(f).map(|why| format!("    {}: {}", q(f.name()), q(why))))
        .collect();
    o.push_str(&format!("  \"unsupported\": {{\n{}\n  }}\n", unsupported.join(",\n")));
    o.push_str("}\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The committed JSON is the table: rewritten and failing when it is not.
    #[test]
    fn committed_table_is_current() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmu/allowed_states.json");
        let want = table_json();
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        if have != want {
            std::fs::write(&path, &want).unwrap();
            panic!(
                "{} did not match the table in src/fmi/machine.rs; it has been rewritten: commit it",
                path.display()
            );
        }
        let v: serde_json::Value = serde_json::from_str(&want).unwrap();
        assert_eq!(v["allowed"].as_object().unwrap().len(), Function::ALL.len());
    }

    #[test]
    fn unsupported_functions_are_refused_everywhere() {
        for f in Function::ALL {
            if unsupported(f).is_some() {
                assert!(allowed(f).is_empty(), "{f:?}");
                for m in Mode::ALL {
                    let err = Machine { mode: m }.check(f).unwrap_err();
                    assert!(err.starts_with(&format!("{}: not supported (", f.name())), "{err}");
                }
            }
        }
    }

    #[test]
    fn refusals_name_the_state_and_the_allowed_ones() {
        let m = Machine { mode: Terminated };
        assert_eq!(
            m.check(Function::DoStep).unwrap_err(),
            "fmi2DoStep: not allowed in state Terminated (allowed in: Step Complete)"
        );
        assert!(m.check(Function::GetReal).is_ok());
        for (k, mode) in Mode::ALL.into_iter().enumerate() {
            assert_eq!(Mode::from_u8(k as u8), Some(mode));
        }
        assert_eq!(Mode::from_u8(6), None);
    }

    #[test]
    fn transitions() {
        let mut m = Machine::new();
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
    }
}
