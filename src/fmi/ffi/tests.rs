//! Every FMI function in every mode, through the exported C functions: a call the table
//! (`machine::allowed`) accepts is not refused for its state and returns what it should; any
//! other call returns `fmi2Error`, leaves the instance in the error state and logs that the
//! state (or the FMU) does not allow it. Also: empty calls and a NULL component.

use super::*;
use crate::fmi::machine::{allowed, unsupported, Function, Mode};
use std::sync::{Arc, Mutex, OnceLock};

type Log = Arc<Mutex<Vec<(fmi2Status, String)>>>;

/// A resources directory with the Iso plate scene, shared by the tests of this process. Named
/// by the scene's hash, so that test runs reuse one directory instead of leaving one per
/// process; the scene is written under a temporary name and renamed, so that test processes
/// running at once never read a half-written file.
fn resources() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fmu/scenes/iso_plate.json");
        let text = std::fs::read(scene).unwrap();
        let tag: String = crate::fmi::hash::sha256(&text)[..6].iter().map(|b| format!("{b:02x}")).collect();
        let dir = std::env::temp_dir().join(format!("ancf-shell-ffi-tests-{tag}")).join("resources");
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("iso_plate.json");
        if std::fs::read(&file).ok().as_deref() != Some(&text[..]) {
            let tmp = dir.with_file_name(format!("scene.{}.tmp", std::process::id()));
            std::fs::write(&tmp, &text).unwrap();
            std::fs::rename(&tmp, &file).unwrap();
        }
        dir
    })
}

/// A registered instance in `mode`, with an FMU state taken right after instantiation (and its
/// bytes).
struct Fixture {
    c: fmi2Component,
    log: Log,
    snap: fmi2FMUstate,
    bytes: Vec<u8>,
    vr: [u32; 4],
}

const Z: usize = 0; // tip.z, an output
const SCALE: usize = 1; // load_scale, the tunable Real parameter
const ITER: usize = 2; // analysis.max_iterations, a fixed Integer parameter
const MIN_STEP: usize = 3; // analysis.min_step

unsafe fn mode_of(c: fmi2Component) -> Mode {
    instance(c).expect("a live instance").mode()
}

impl Fixture {
    unsafe fn new(mode: Mode) -> Fixture {
        let log: Log = Arc::default();
        let l = log.clone();
        let sink = Sink::Rust(Box::new(move |s, _, m| l.lock().unwrap().push((s, m.to_string()))));
        let inst = Instance::new(Logger::new(sink, "matrix", false), resources(), None, None).unwrap();
        let vr = ["tip.z", "load_scale", "analysis.max_iterations", "analysis.min_step"]
            .map(|n| inst.table().by_name(n).unwrap().vr);
        let c = register(Box::new(inst));
        let mut snap = null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut snap), fmi2OK);
        let mut size = 0;
        assert_eq!(fmi2SerializedFMUstateSize(c, snap, &mut size), fmi2OK);
        let mut bytes = vec![0u8; size];
        assert_eq!(fmi2SerializeFMUstate(c, snap, bytes.as_mut_ptr() as *mut fmi2Byte, size), fmi2OK);
        let f = Fixture { c, log, snap, bytes, vr };
        f.reach(mode);
        assert_eq!(mode_of(c), mode);
        f
    }

    unsafe fn reach(&self, mode: Mode) {
        let c = self.c;
        let init = || {
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
            if mode != Mode::InitializationMode {
                assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
            }
        };
        match mode {
            Mode::Instantiated => {}
            Mode::InitializationMode | Mode::StepComplete => init(),
            Mode::StepFailed => {
                // at most 8 Newton iterations, a short cut-back and 1000 times the load: the step
                // cannot converge
                assert_eq!(fmi2SetInteger(c, &self.vr[ITER], 1, &8), fmi2OK);
                assert_eq!(fmi2SetReal(c, &self.vr[MIN_STEP], 1, &2e-4), fmi2OK);
                assert_eq!(fmi2SetReal(c, &self.vr[SCALE], 1, &1000.0), fmi2OK);
                init();
                assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), fmi2Discard);
            }
            Mode::Terminated => {
                init();
                assert_eq!(fmi2Terminate(c), fmi2OK);
            }
            Mode::Error => {
                init();
                let mut v = 0.0;
                assert_eq!(fmi2GetReal(c, &123456, 1, &mut v), fmi2Error);
            }
        }
    }

    fn messages_from(&self, n0: usize) -> String {
        self.log.lock().unwrap()[n0..].iter().map(|m| m.1.as_str()).collect::<Vec<_>>().join(" | ")
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        // SAFETY: the component of this fixture (a second free is ignored)
        unsafe { fmi2FreeInstance(self.c) };
    }
}

/// One well-formed call of `f` on `x` (with component `c`: the fixture's or NULL), and the
/// status it returns in a mode that accepts it.
unsafe fn call(f: Function, x: &Fixture, c: fmi2Component) -> (fmi2Status, fn(Mode) -> fmi2Status) {
    use Function::*;
    let ok: fn(Mode) -> fmi2Status = |_| fmi2OK;
    let error: fn(Mode) -> fmi2Status = |_| fmi2Error;
    let vr = &x.vr;
    let (mut real, mut int, mut status) = (0.0, 0, 0);
    let mut new: fmi2FMUstate = null_mut();
    let mut snap = x.snap;
    match f {
        SetDebugLogging => (fmi2SetDebugLogging(c, 0, 0, std::ptr::null()), ok),
        FreeInstance => {
            fmi2FreeInstance(c);
            (fmi2OK, ok)
        }
        SetupExperiment => (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), ok),
        EnterInitializationMode => (fmi2EnterInitializationMode(c), ok),
        ExitInitializationMode => (fmi2ExitInitializationMode(c), ok),
        Terminate => (fmi2Terminate(c), ok),
        Reset => (fmi2Reset(c), ok),
        GetReal => (fmi2GetReal(c, &vr[Z], 1, &mut real), ok),
        GetInteger => (fmi2GetInteger(c, &vr[ITER], 1, &mut int), ok),
        // this FMU has no Boolean or String variables: refused for the type, not the state
        GetBoolean => (fmi2GetBoolean(c, &vr[Z], 1, &mut int), error),
        GetString => (fmi2GetString(c, &vr[Z], 1, &mut std::ptr::null()), error),
        SetReal => (fmi2SetReal(c, &vr[SCALE], 1, &1.0), ok),
        // a fixed parameter: after initialization it is refused as fixed
        SetInteger => (fmi2SetInteger(c, &vr[ITER], 1, &100), |m| match m {
            Mode::Instantiated | Mode::InitializationMode => fmi2OK,
            _ => fmi2Error,
        }),
        SetBoolean => (fmi2SetBoolean(c, &vr[Z], 1, &0), error),
        SetString => (fmi2SetString(c, &vr[Z], 1, &c"x".as_ptr()), error),
        GetFMUstate => (fmi2GetFMUstate(c, &mut new), ok),
        SetFMUstate => (fmi2SetFMUstate(c, x.snap), ok),
        FreeFMUstate => (fmi2FreeFMUstate(c, &mut snap), ok),
        SerializedFMUstateSize => (fmi2SerializedFMUstateSize(c, x.snap, &mut 0), ok),
        SerializeFMUstate => {
            let mut buf = vec![0u8; x.bytes.len()];
            (fmi2SerializeFMUstate(c, x.snap, buf.as_mut_ptr() as *mut fmi2Byte, buf.len()), ok)
        }
        DeSerializeFMUstate => {
            (fmi2DeSerializeFMUstate(c, x.bytes.as_ptr() as *const fmi2Byte, x.bytes.len(), &mut new), ok)
        }
        GetDirectionalDerivative => (fmi2GetDirectionalDerivative(c, &vr[Z], 1, &vr[SCALE], 1, &1.0, &mut real), error),
        SetRealInputDerivatives => (fmi2SetRealInputDerivatives(c, &vr[Z], 1, &1, &1.0), error),
        GetRealOutputDerivatives => (fmi2GetRealOutputDerivatives(c, &vr[Z], 1, &1, &mut real), error),
        // the step of the failing instance fails again
        DoStep => (fmi2DoStep(c, 0.0, 1e-3, 1), |m| if m == Mode::StepFailed { fmi2Discard } else { fmi2OK }),
        CancelStep => (fmi2CancelStep(c), error),
        // nothing is pending: the kinds these functions could answer are not available
        GetStatus => (fmi2GetStatus(c, fmi2DoStepStatus, &mut status), |_| fmi2Discard),
        GetRealStatus => (fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &mut real), ok),
        GetIntegerStatus => (fmi2GetIntegerStatus(c, fmi2DoStepStatus, &mut int), |_| fmi2Discard),
        GetBooleanStatus => (fmi2GetBooleanStatus(c, fmi2Terminated, &mut int), ok),
        GetStringStatus => (fmi2GetStringStatus(c, fmi2DoStepStatus, &mut std::ptr::null()), |_| fmi2Discard),
    }
}

#[test]
fn every_function_in_every_mode_as_the_table_says() {
    for f in Function::ALL {
        for mode in Mode::ALL {
            // SAFETY: the fixture's live component and pointers
            unsafe {
                let x = Fixture::new(mode);
                let n0 = x.log.lock().unwrap().len();
                let (status, expected) = call(f, &x, x.c);
                let log = x.messages_from(n0);
                let name = f.name();
                if allowed(f).contains(&mode) {
                    assert!(!log.contains("not allowed in state"), "{name} in {mode:?}: refused ({log})");
                    assert_eq!(status, expected(mode), "{name} in {mode:?}: {log}");
                } else {
                    let why = match unsupported(f) {
                        Some(_) => format!("{name}: not supported ("),
                        None => format!("{name}: not allowed in state {}", mode.name()),
                    };
                    assert_eq!(status, fmi2Error, "{name} in {mode:?}: {log}");
                    assert!(log.contains(&why), "{name} in {mode:?}: {log}");
                    assert_eq!(mode_of(x.c), Mode::Error, "{name} in {mode:?}");
                }
            }
        }
    }
}

/// An empty array (`nvr == 0`, NULL pointers) does nothing, in every mode.
#[test]
fn empty_calls_are_ok_in_every_mode() {
    let (vr, n) = (std::ptr::null(), 0);
    for mode in Mode::ALL {
        // SAFETY: the fixture's live component; no array is read with n = 0
        unsafe {
            let x = Fixture::new(mode);
            let c = x.c;
            let n0 = x.log.lock().unwrap().len();
            let statuses = [
                fmi2GetReal(c, vr, n, null_mut()),
                fmi2GetInteger(c, vr, n, null_mut()),
                fmi2GetBoolean(c, vr, n, null_mut()),
                fmi2GetString(c, vr, n, null_mut()),
                fmi2SetReal(c, vr, n, std::ptr::null()),
                fmi2SetInteger(c, vr, n, std::ptr::null()),
                fmi2SetBoolean(c, vr, n, std::ptr::null()),
                fmi2SetString(c, vr, n, std::ptr::null()),
                fmi2SetRealInputDerivatives(c, vr, n, std::ptr::null(), std::ptr::null()),
                fmi2GetRealOutputDerivatives(c, vr, n, std::ptr::null(), null_mut()),
            ];
            assert_eq!(statuses, [fmi2OK; 10], "in {mode:?}");
            assert_eq!(mode_of(c), mode);
            assert_eq!(x.messages_from(n0), "", "in {mode:?}");
        }
    }
}

#[test]
fn a_null_component_is_refused_by_every_function() {
    // SAFETY: a NULL component is never dereferenced
    unsafe {
        let x = Fixture::new(Mode::StepComplete);
        for f in Function::ALL {
            if f != Function::FreeInstance {
                assert_eq!(call(f, &x, null_mut()).0, fmi2Error, "{}", f.name());
            }
        }
        fmi2FreeInstance(null_mut()); // ignored
        assert_eq!(mode_of(x.c), Mode::StepComplete);
    }
}
