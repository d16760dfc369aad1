//! The bodies of the cargo-fuzz targets (`fuzz/fuzz_targets/*.rs` call these), kept in the
//! library so that stable Rust replays the committed corpora (`tests/fuzz_corpus.rs`). Each
//! function takes arbitrary bytes and must never panic; a panic here is a finding (see
//! docs/fuzzing.md):
//!
//! - [`scene`]: bytes -> UTF-8 -> JSON -> `--set` overrides -> scene validation -> the FMU's
//!   description (GUID, variable table, modelDescription.xml) -> model -> initial state.
//! - [`state`]: `fmi2DeSerializeFMUstate` of the bytes on a live instance (verbatim, or as a
//!   payload the harness frames with a correct header and checksum), then `fmi2SetFMUstate`
//!   and a few steps.
//! - [`fmi_calls`]: the bytes are a program of FMI calls (with their arguments) on one or two
//!   live instances made through the exported C functions.
//!
//! Besides crashes and hangs, the harness checks what docs/fmi.md promises: a panic caught
//! inside the FMI layer (it is logged) is a finding; every status is a valid `fmi2Status`; an
//! `fmi2Error` leaves the instance in the error state and logs why; `fmi2Discard` logs why;
//! log messages are `%`/`#`-escaped and short; values read with `fmi2OK` are finite; a
//! successful step ends at `tc + h` and a discarded one leaves the time alone; a restored FMU
//! state gives back the time, mode and outputs it was taken with; a deserialized state
//! serializes back to the same bytes.
//!
//! Work per input is capped so that legitimately long computations are not reported as hangs:
//! scenes of more than 64 elements (up to the 4096 x 4096 meshes that validation accepts) are
//! built under a `memory_limit` of [`LARGE_SCENE_LIMIT_MIB`] and must be refused with a memory
//! error before anything large is allocated, communication steps are limited to 16 internal
//! steps, and the solver settings the fuzzer may set (step size, minimum step, iteration
//! limits, load steps) are kept in ranges that bound the work of one call.

use ancf_shell::fmi_internals::ffi::*;
use ancf_shell::fmi_internals::logger::{Cat, LOG_CATEGORIES};
use ancf_shell::fmi_internals::types::*;
use ancf_shell::fmi_internals::{Instance, Mode};
use ancf_shell::scene::{MeshSpec, Scene};
use ancf_shell::{MemoryError, ModelError, Simulation};
use std::cell::RefCell;
use std::collections::HashMap;
use std::ffi::{c_void, CStr, CString};
use std::path::PathBuf;
use std::ptr::{null, null_mut};
use std::sync::OnceLock;

// ============================================================================ scene target

/// Most elements of a scene whose model is built (larger ones are only validated).
pub const MAX_ELEMENTS: usize = 64;
/// Most nodes of an explicit mesh whose model is built.
pub const MAX_NODES: usize = 512;
/// Most layers of a scene whose model is built.
pub const MAX_LAYERS: usize = 8;

/// The `memory_limit` (MiB) that scenes too large to run are built under: below the memory
/// estimate of any model of more than [`MAX_ELEMENTS`] elements or [`MAX_NODES`] nodes.
pub const LARGE_SCENE_LIMIT_MIB: f64 = 0.25;

/// Elements and nodes of a scene's mesh.
fn mesh_size(s: &Scene) -> (usize, usize) {
    match &s.mesh {
        MeshSpec::Plate(p) => (p.nx.saturating_mul(p.ny), (p.nx + 1).saturating_mul(p.ny + 1)),
        MeshSpec::CylinderPanel(c) => (c.nx.saturating_mul(c.ny), (c.nx + 1).saturating_mul(c.ny + 1)),
        MeshSpec::Explicit(m) => (m.elements.len(), m.nodes.len()),
        // refused by validation (a mesh file is resolved by Scene::load only)
        MeshSpec::File(_) => (0, 0),
    }
}

fn small_enough(s: &Scene) -> bool {
    let (elements, nodes) = mesh_size(s);
    elements <= MAX_ELEMENTS && nodes <= MAX_NODES && s.layers.len() <= MAX_LAYERS
}

/// A scene too large to run, under a small `memory_limit`: the library, the CLI's path and the
/// FMU's must refuse a large mesh with the memory error (naming the estimate) before building
/// it; a scene that is only many-layered may fit and is built.
fn large_scene(mut value: serde_json::Value) {
    value["memory_limit"] = serde_json::json!(LARGE_SCENE_LIMIT_MIB);
    let scene = match Scene::from_value(value.clone()) {
        Ok(s) => s,
        Err(e) => panic!("the scene with a memory_limit is refused: {e}"),
    };
    let (elements, nodes) = mesh_size(&scene);
    let large = elements > MAX_ELEMENTS || nodes > MAX_NODES;
    match Simulation::new(&scene) {
        Err(ModelError::Memory(MemoryError::TooLarge { estimate, .. })) => {
            assert!(estimate.total() > (LARGE_SCENE_LIMIT_MIB * 1048576.0) as u64, "refused within the limit")
        }
        Err(e) => assert!(!large, "a mesh of {elements} elements, {nodes} nodes is refused with `{e}`, not for memory"),
        Ok(_) => assert!(!large, "a mesh of {elements} elements, {nodes} nodes fits in {LARGE_SCENE_LIMIT_MIB} MiB"),
    }
    if large {
        let text = serde_json::to_string(&value).unwrap_or_default();
        let e = ancf_shell::fmi_internals::describe(&text, std::path::Path::new(".")).err().unwrap_or_default();
        assert!(e.contains("needs an estimated"), "the FMU's description of a large mesh gives `{e}`");
    }
}

/// Scene target: the text up to the first NUL byte is the scene; the lines after it are
/// `--set path=value` overrides (at most 8).
pub fn scene(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let (json, sets) = match text.split_once('\0') {
        Some((j, s)) => (j, s),
        None => (text, ""),
    };
    let Ok(mut value) = serde_json::from_str::<serde_json::Value>(json) else { return };
    for line in sets.lines().take(8) {
        if let Err(e) = ancf_shell::scene::apply_override(&mut value, line) {
            let _ = e.to_string();
        }
    }
    let scene = match Scene::from_value(value.clone()) {
        Ok(s) => s,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    if !small_enough(&scene) {
        large_scene(value);
        return;
    }
    // The FMU's path (packager and fmi2Instantiate): GUID, variable table, model description.
    // a mesh file would be read from the disk: not a property of the bytes fuzzed here
    let names_file = value.get("mesh").and_then(|m| m.get("file")).is_some();
    if let (false, Ok(text)) = (names_file, serde_json::to_string(&value)) {
        match ancf_shell::fmi_internals::describe(&text, std::path::Path::new(".")) {
            Ok((sc, expanded, table, guid)) => {
                let xml = ancf_shell::fmi_internals::xml::model_description(&sc, &table, &guid);
                assert!(xml.contains(&guid), "the model description lacks the GUID");
                // every variable is addressable by its value reference
                for (k, v) in table.vars.iter().enumerate() {
                    assert_eq!(v.vr as usize, k, "value references are not 0, 1, 2, ...");
                    assert!(table.by_vr(v.vr).is_some());
                }
                // the expanded scene parses back to the same expansion
                let again = Scene::from_value(expanded.clone()).map(|s| serde_json::to_value(&s).ok());
                assert!(matches!(&again, Ok(Some(v)) if *v == expanded), "the expanded scene does not round-trip");
            }
            Err(e) => {
                let _ = e.len();
            }
        }
    }
    // The CLI's path (`ancf-shell run`): the model and its initial state (one residual
    // evaluation, and the mass factorization for a consistent initial acceleration).
    let Ok(mut sim) = Simulation::new(&scene) else { return };
    if sim.initialize().is_ok() {
        let _ = sim.outputs();
    }
}

// ============================================================================ FMI plumbing

/// The scenes the FMI targets instantiate (files in `fuzz/scenes/`): 2x2 plates with a large
/// step, so that a step takes about a millisecond.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `tiny_dynamic.json`: every kind of load, input (force, moment, motion), output and
    /// parameter; HHT alpha -0.1, consistent initial acceleration, full Newton.
    Dynamic = 0,
    /// `tiny_static.json`: a two-ply laminate solved statically, a force input.
    Static = 1,
    /// `tiny_plain.json`: no prescribed motion, Chrono-compatible HHT settings.
    Plain = 2,
}

impl Kind {
    /// Scene `v % 3`.
    pub fn from_byte(v: u8) -> Kind {
        [Kind::Dynamic, Kind::Static, Kind::Plain][v as usize % 3]
    }
    fn name(self) -> &'static str {
        ["dynamic", "static", "plain"][self as usize]
    }
}

const DYNAMIC_SCENE: &str = include_str!("../../fuzz/scenes/tiny_dynamic.json");
const STATIC_SCENE: &str = include_str!("../../fuzz/scenes/tiny_static.json");
const PLAIN_SCENE: &str = include_str!("../../fuzz/scenes/tiny_plain.json");

/// An unpacked FMU's resources for one of the fuzzing scenes.
pub struct Fmu {
    pub dir: PathBuf,
    pub uri: CString,
    pub guid: CString,
    pub table: ancf_shell::fmi_internals::Table,
}

fn make_fmu(text: &str) -> Fmu {
    let (scene, _, table, guid) =
        ancf_shell::fmi_internals::describe(text, std::path::Path::new(".")).expect("the fuzzing scene is valid");
    let sum = ancf_shell::fmi_internals::hash::sha256(text.as_bytes());
    let tag: String = sum[..6].iter().map(|b| format!("{b:02x}")).collect();
    let dir = std::env::temp_dir().join(format!("ancf-shell-fuzz-{tag}")).join("resources");
    std::fs::create_dir_all(&dir).expect("cannot create the fuzzing resources directory");
    let file = dir.join(format!("{}.json", ancf_shell::fmi_internals::xml::model_identifier(&scene)));
    if std::fs::read_to_string(&file).ok().as_deref() != Some(text) {
        // write and rename: parallel fuzzing jobs never see a half-written scene
        let tmp = dir.with_file_name(format!("scene.{}.tmp", std::process::id()));
        std::fs::write(&tmp, text).expect("cannot write the fuzzing scene");
        std::fs::rename(&tmp, &file).expect("cannot move the fuzzing scene into place");
    }
    let uri = CString::new(format!("file://{}", dir.display())).expect("no NUL in the temporary path");
    Fmu { dir, uri, guid: CString::new(guid).expect("no NUL in a GUID"), table }
}

/// The resources of scene `k` (created on first use under the temporary directory).
pub fn fmu(k: Kind) -> &'static Fmu {
    static D: OnceLock<Fmu> = OnceLock::new();
    static S: OnceLock<Fmu> = OnceLock::new();
    static P: OnceLock<Fmu> = OnceLock::new();
    match k {
        Kind::Dynamic => D.get_or_init(|| make_fmu(DYNAMIC_SCENE)),
        Kind::Static => S.get_or_init(|| make_fmu(STATIC_SCENE)),
        Kind::Plain => P.get_or_init(|| make_fmu(PLAIN_SCENE)),
    }
}

/// One message the FMU sent to the logger.
#[derive(Clone, Debug)]
struct Msg {
    env: usize,
    name: Option<String>,
    status: fmi2Status,
    category: Option<String>,
    text: Option<Vec<u8>>,
}

thread_local! {
    static LOG: RefCell<Vec<Msg>> = const { RefCell::new(Vec::new()) };
}

/// The master's logger: records the message (never unwinds).
unsafe extern "C" fn logger(
    env: fmi2ComponentEnvironment,
    name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
) {
    let s = |p: fmi2String| (!p.is_null()).then(|| CStr::from_ptr(p).to_string_lossy().into_owned());
    let text = (!message.is_null()).then(|| CStr::from_ptr(message).to_bytes().to_vec());
    let m = Msg { env: env as usize, name: s(name), status, category: s(category), text };
    let _ = LOG.try_with(|l| {
        if let Ok(mut l) = l.try_borrow_mut() {
            l.push(m)
        }
    });
}

type PlainLogger = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String);
type VariadicLogger =
    unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);

/// The logger as `fmi2CallbackLogger`. Stable Rust cannot define a C-variadic function; the
/// FMU calls its logger with the five fixed arguments and no variadic ones (docs/fmi.md,
/// "Logging"), and for such a call the C calling conventions of the supported platforms
/// (x86-64 System V, AArch64) pass the fixed arguments of a variadic prototype exactly as for
/// the non-variadic function, so this function is called correctly through that type.
fn c_logger() -> fmi2CallbackLogger {
    // SAFETY: see above; both are `extern "C"` function pointers of the same size.
    Some(unsafe { std::mem::transmute::<PlainLogger, VariadicLogger>(logger) })
}

fn log_len() -> usize {
    LOG.with(|l| l.borrow().len())
}

fn log_since(n: usize) -> Vec<Msg> {
    LOG.with(|l| l.borrow()[n..].to_vec())
}

fn log_clear() {
    LOG.with(|l| l.borrow_mut().clear());
}

/// The environment pointer given to instance slot `slot` (a tag, never dereferenced).
fn env_tag(slot: usize) -> fmi2ComponentEnvironment {
    (0x1000 + 16 * slot) as *mut c_void
}

fn callbacks(slot: usize) -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: c_logger(),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: env_tag(slot),
    }
}

/// Checks the messages logged since `mark` by the call `what` (a finding panics).
fn check_messages(what: &str, mark: usize, env: usize, name: Option<&str>) -> Vec<Msg> {
    let msgs = log_since(mark);
    for m in &msgs {
        let text = m.text.as_deref().unwrap_or_default();
        let shown = String::from_utf8_lossy(text);
        if shown.contains("internal error (panic") {
            panic!("{what}: the FMI layer caught a panic: {shown}");
        }
        assert!(m.text.is_some(), "{what}: a NULL message was logged");
        assert_eq!(m.env, env, "{what}: the logger got a componentEnvironment that is not the instance's");
        if let Some(n) = name {
            assert_eq!(m.name.as_deref(), Some(n), "{what}: the logger got another instance name");
        }
        let cat = m.category.as_deref().unwrap_or("(NULL)");
        assert!(LOG_CATEGORIES.iter().any(|(c, _)| *c == cat), "{what}: undeclared log category {cat}");
        assert!((0..=4).contains(&m.status), "{what}: logged with status {}", m.status);
        assert!(text.len() < 2048, "{what}: a log message of {} bytes", text.len());
        let mut i = 0;
        while i < text.len() {
            let c = text[i];
            if c == b'%' || c == b'#' {
                assert!(text.get(i + 1) == Some(&c), "{what}: unescaped '{}' in the message {shown:?}", c as char);
                i += 2;
            } else {
                i += 1;
            }
        }
    }
    msgs
}

/// A live instance (component) made by `fmi2Instantiate`.
fn inst<'a>(c: fmi2Component) -> &'a Instance {
    // SAFETY: only called on components this harness made and has not freed, between calls.
    unsafe { &*(c as *const Instance) }
}

/// Whether an output of `c`'s simulation is not finite.
fn nonfinite_outputs(c: fmi2Component) -> bool {
    inst(c).simulation().is_some_and(|s| s.nonfinite_output().is_some())
}

/// Whether `c`'s current parameters keep initialization (model build, static solve) cheap.
fn params_in_budget(c: fmi2Component) -> bool {
    let i = inst(c);
    i.table().params.iter().zip(&i.run().params).all(|(p, &v)| match bounds(&i.table().vars[p.var].name) {
        Some((lo, hi)) => !(v.is_finite() && v > 0.0) || (lo..=hi).contains(&v),
        None => true,
    })
}

/// Whether a communication step of `h` on `c` stays within the work budget (at most 16
/// internal steps, and at most 20000 Newton iterations even when every step is cut back to the
/// minimum step).
fn step_in_budget(c: fmi2Component, tc: f64, h: f64) -> bool {
    let i = inst(c);
    if !(h.is_finite() && h > 0.0) {
        return true; // refused at once
    }
    if let Some(stop) = i.run().stop_time {
        if tc + h > stop + 1e-12 + 1e-9 * stop.abs().max(h) {
            return true; // refused at once
        }
    }
    let Some(sim) = i.simulation() else { return true };
    let Some(d) = sim.dynamic_spec() else { return true };
    let dt = d.dt;
    if !(dt.is_finite() && dt > 0.0) || h > 16.0 * dt {
        return false;
    }
    let it = &d.integrator;
    let halvings = (dt / it.min_step).log2().max(0.0) + 2.0;
    let steps = (h / dt).ceil() + 1.0;
    it.max_iterations as f64 * halvings * steps <= 20000.0
}

/// Ranges the fuzzer's values for the solver settings are folded into (positive finite values
/// outside them; zero, negative and non-finite values are passed on: they are refused).
fn bounds(name: &str) -> Option<(f64, f64)> {
    Some(match name {
        "analysis.dt" => (1e-3, 0.05),
        "analysis.min_step" => (1e-6, 1e-2),
        "analysis.max_iterations" => (1.0, 30.0),
        "analysis.load_steps" => (1.0, 8.0),
        "analysis.min_increment" => (1e-4, 1.0),
        _ => return None,
    })
}

fn fold(name: &str, v: f64, integer: bool) -> f64 {
    match bounds(name) {
        Some((lo, hi)) if v.is_finite() && v > 0.0 && !(lo..=hi).contains(&v) => {
            let f = (v.to_bits() % 1024) as f64 / 1023.0;
            let x = lo + (hi - lo) * f;
            if integer {
                x.round()
            } else {
                x
            }
        }
        _ => v,
    }
}

/// The bytes of a serialized state around `payload` (header with the right magic, version,
/// length and GUID; SHA-256 checksum), as `state::encode` writes them.
pub fn frame(guid: &str, payload: &[u8]) -> Vec<u8> {
    let mut b = Vec::with_capacity(payload.len() + guid.len() + 60);
    b.extend_from_slice(ancf_shell::fmi_internals::state::MAGIC);
    b.extend_from_slice(&ancf_shell::fmi_internals::state::FORMAT_VERSION.to_le_bytes());
    let total = (12 + 4 + 8 + 4 + guid.len() + payload.len() + 32) as u64;
    b.extend_from_slice(&total.to_le_bytes());
    b.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    b.extend_from_slice(guid.as_bytes());
    b.extend_from_slice(payload);
    let sum = ancf_shell::fmi_internals::hash::sha256(&b);
    b.extend_from_slice(&sum);
    b
}

/// The payload of serialized state bytes (what `frame` wraps), if they have a header.
pub fn payload(bytes: &[u8]) -> Option<&[u8]> {
    let glen = u32::from_le_bytes(bytes.get(24..28)?.try_into().ok()?) as usize;
    bytes.get(28 + glen..bytes.len().checked_sub(32)?)
}

/// Bytes read from the fuzz input; zeros once it is exhausted.
struct Bytes<'a> {
    d: &'a [u8],
    p: usize,
}

impl<'a> Bytes<'a> {
    fn new(d: &'a [u8]) -> Self {
        Bytes { d, p: 0 }
    }
    fn done(&self) -> bool {
        self.p >= self.d.len()
    }
    fn u8(&mut self) -> u8 {
        let v = self.d.get(self.p).copied().unwrap_or(0);
        self.p += 1;
        v
    }
    fn array<const N: usize>(&mut self) -> [u8; N] {
        let mut a = [0; N];
        for x in &mut a {
            *x = self.u8();
        }
        a
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.array())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.array())
    }
    fn bool(&mut self) -> bool {
        self.u8() & 1 == 1
    }
    fn take(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.u8()).collect()
    }
}

/// Values that make solvers and state machines misbehave.
const SPECIAL_REALS: [f64; 32] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    0.1,
    0.01,
    -0.01,
    1e-3,
    1e3,
    1e6,
    1e9,
    1e12,
    1e15,
    1e18,
    1e300,
    -1e300,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    5e-324,
    f64::EPSILON,
    1e-300,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    -f64::NAN,
    3.0e8,
    -5.0,
    100.0,
    1e-9,
];

/// A real: a special value, a power of two times a small mantissa, raw bits, or a small number.
fn real(b: &mut Bytes) -> f64 {
    match b.u8() % 8 {
        0 | 1 => SPECIAL_REALS[b.u8() as usize % SPECIAL_REALS.len()],
        2 | 3 => {
            let e = b.u8();
            let m = b.u8();
            let sign = if e & 0x80 != 0 { -1.0 } else { 1.0 };
            sign * (1.0 + m as f64 / 256.0) * 2f64.powi((e & 0x7f) as i32 - 64)
        }
        4 => b.f64(),
        _ => (b.u8() as i8) as f64 / 4.0,
    }
}

const SPECIAL_INTS: [i32; 12] = [0, 1, -1, 2, 5, 10, 30, 100, 1000, 1001, i32::MAX, i32::MIN];

fn integer(b: &mut Bytes) -> i32 {
    match b.u8() % 3 {
        0 => (b.u8() as i8) as i32,
        1 => SPECIAL_INTS[b.u8() as usize % SPECIAL_INTS.len()],
        _ => b.u32() as i32,
    }
}

/// `ANCF_FUZZ_TRACE=1` prints every call, its status and its messages to stderr (to read
/// what an input does: `ANCF_FUZZ_TRACE=1 cargo +nightly fuzz run fmi_calls FILE`).
fn tracing() -> bool {
    static T: OnceLock<bool> = OnceLock::new();
    *T.get_or_init(|| std::env::var_os("ANCF_FUZZ_TRACE").is_some_and(|v| v != "0"))
}

/// Whether the status is a valid `fmi2Status` of a synchronous FMU.
fn valid(what: &str, s: fmi2Status) {
    assert!((0..=4).contains(&s), "{what} returned {s}, not an fmi2Status");
}

// ============================================================================ the harness

const STATE_SLOTS: usize = 4;
const BUFFERS: usize = 3;
/// Most calls a program makes.
pub const MAX_OPS: usize = 64;

/// The calls of a program (opcode modulo 32; bit 7 of the opcode byte picks the instance).
pub mod op {
    pub const SETUP: u8 = 0;
    pub const ENTER: u8 = 1;
    pub const EXIT: u8 = 2;
    pub const STEP: u8 = 3;
    pub const GET_REAL: u8 = 4;
    pub const SET_REAL: u8 = 5;
    pub const GET_INTEGER: u8 = 6;
    pub const SET_INTEGER: u8 = 7;
    pub const BOOLEAN_STRING: u8 = 8;
    pub const GET_STATE: u8 = 9;
    pub const SET_STATE: u8 = 10;
    pub const FREE_STATE: u8 = 11;
    pub const SERIALIZE: u8 = 12;
    pub const DESERIALIZE: u8 = 13;
    pub const RESET: u8 = 14;
    pub const TERMINATE: u8 = 15;
    pub const FREE_INSTANCE: u8 = 16;
    pub const INSTANTIATE: u8 = 17;
    pub const DEBUG_LOGGING: u8 = 18;
    pub const STATUS: u8 = 19;
    pub const UNSUPPORTED: u8 = 20;
    pub const NULL_ARGUMENT: u8 = 21;
    pub const NULL_COMPONENT: u8 = 22;
    pub const FOREIGN_STATE: u8 = 23;
    pub const INFO: u8 = 24;
}

/// What was true when an FMU state was taken (checked when it is set again).
#[derive(Clone, Debug, PartialEq)]
struct Record {
    time: u64,
    mode: Mode,
    outputs: Option<Vec<u64>>,
}

fn observe(c: fmi2Component) -> Record {
    let i = inst(c);
    Record {
        time: i.time().to_bits(),
        mode: i.mode(),
        outputs: i.simulation().map(|s| s.outputs().iter().map(|v| v.to_bits()).collect()),
    }
}

/// One instance slot of the harness.
struct Slot {
    c: fmi2Component,
    kind: Kind,
    name: CString,
    states: [fmi2FMUstate; STATE_SLOTS],
    records: HashMap<usize, Record>,
}

impl Slot {
    fn empty(kind: Kind) -> Slot {
        Slot { c: null_mut(), kind, name: c"fuzz".into(), states: [null_mut(); STATE_SLOTS], records: HashMap::new() }
    }
}

/// Runs FMI calls on up to two instances and checks what docs/fmi.md promises about them.
pub struct Harness {
    slots: [Slot; 2],
    buffers: [Vec<u8>; BUFFERS],
}

impl Default for Harness {
    fn default() -> Self {
        Self::new()
    }
}

impl Harness {
    pub fn new() -> Harness {
        log_clear();
        Harness { slots: [Slot::empty(Kind::Dynamic), Slot::empty(Kind::Dynamic)], buffers: Default::default() }
    }

    fn live(&self, s: usize) -> bool {
        !self.slots[s].c.is_null()
    }

    /// After a call on slot `s`: its messages, its status and the error state.
    fn after(&mut self, s: usize, what: &str, mark: usize, status: fmi2Status) {
        valid(what, status);
        let slot = &self.slots[s];
        let msgs = check_messages(what, mark, env_tag(s) as usize, slot.name.to_str().ok());
        if tracing() {
            eprintln!("[{s}] {what} -> {}", status_name(status));
            for m in &msgs {
                eprintln!(
                    "      {}: {}",
                    m.category.as_deref().unwrap_or("?"),
                    String::from_utf8_lossy(m.text.as_deref().unwrap_or_default())
                );
            }
        }
        if slot.c.is_null() {
            return;
        }
        let i = inst(slot.c);
        if status == fmi2Error {
            assert_eq!(i.mode(), Mode::Error, "{what} returned fmi2Error but the instance is not in the error state");
            if i.logger().enabled(Cat::Error) {
                assert!(msgs.iter().any(|m| m.status == fmi2Error), "{what} returned fmi2Error without logging why");
            }
        }
        if status == fmi2Discard && i.logger().enabled(Cat::Discard) {
            assert!(msgs.iter().any(|m| m.status == fmi2Discard), "{what} returned fmi2Discard without logging why");
        }
    }

    /// `fmi2Instantiate` of the fuzzing scene `kind` into the empty slot `s`.
    pub fn instantiate(&mut self, s: usize, kind: Kind, logging_on: bool) -> bool {
        let f = fmu(kind);
        let name = CString::new(format!("fuzz{s} 100% #1")).unwrap();
        let cb = callbacks(s);
        let mark = log_len();
        // SAFETY: valid NUL-terminated strings and callbacks that outlive the call.
        let c = unsafe {
            fmi2Instantiate(name.as_ptr(), fmi2CoSimulation, f.guid.as_ptr(), f.uri.as_ptr(), &cb, 0, logging_on as i32)
        };
        let slot = &mut self.slots[s];
        slot.kind = kind;
        slot.name = name;
        slot.c = c;
        slot.records.clear();
        self.after(s, "fmi2Instantiate", mark, fmi2OK);
        !c.is_null()
    }

    /// `fmi2Instantiate` with good or bad arguments (the bad ones must give NULL and a message).
    fn instantiate_variant(&mut self, s: usize, b: &mut Bytes) {
        let kind = Kind::from_byte(b.u8());
        let v = b.u8() % 16;
        let logging_on = b.bool();
        let f = fmu(kind);
        let dir = f.dir.display().to_string();
        let enc: String = dir.bytes().map(|c| if c == b'/' { "/".to_string() } else { format!("%{c:02X}") }).collect();
        let mut name = CString::new(format!("fuzz{s} 100% #1")).unwrap();
        let mut guid = f.guid.clone();
        let mut fmu_type = fmi2CoSimulation;
        let mut loc: Option<CString> = Some(f.uri.clone());
        let mut cb = callbacks(s);
        let mut cb_null = false;
        let mut good = true;
        match v {
            0 => {}
            1 => loc = Some(CString::new(format!("file:{dir}")).unwrap()),
            2 => loc = Some(CString::new(format!("file://localhost{dir}/")).unwrap()),
            3 => loc = Some(CString::new(format!("FILE://{enc}")).unwrap()),
            4 => loc = Some(CString::new(dir.clone()).unwrap()),
            5 => guid = CString::new(format!("  {}  ", f.guid.to_str().unwrap())).unwrap(),
            6 => {
                name = CString::new("").unwrap();
                good = false;
            }
            7 => {
                guid = CString::new("{not-the-guid}").unwrap();
                good = false;
            }
            8 => {
                fmu_type = if b.bool() { fmi2ModelExchange } else { b.u32() as i32 };
                good = fmu_type == fmi2CoSimulation;
            }
            9 => {
                loc = None; // falls back to <library>/../../resources, which is not there
                good = false;
            }
            10 => {
                let n = b.u8() as usize % 24;
                let raw: Vec<u8> = b.take(n).into_iter().map(|c| c.max(1)).collect();
                loc = Some(CString::new(raw).unwrap());
                good = false; // unless it happens to name the directory
            }
            11 => {
                cb_null = true;
                good = false;
            }
            12 => {
                cb.logger = None;
                good = false;
            }
            13 => {
                // memory callbacks are never called (canNotUseMemoryManagementFunctions)
                unsafe extern "C" fn alloc(_: usize, _: usize) -> *mut c_void {
                    null_mut()
                }
                unsafe extern "C" fn free(_: *mut c_void) {}
                cb.allocateMemory = Some(alloc);
                cb.freeMemory = Some(free);
            }
            14 => {
                loc = Some(CString::new("http://example.com/resources").unwrap());
                good = false;
            }
            _ => {
                name = CString::new("   ").unwrap();
                good = false;
            }
        }
        let visible = b.bool() as i32;
        let mark = log_len();
        // SAFETY: valid strings or NULL, callbacks valid for the call.
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmu_type,
                guid.as_ptr(),
                loc.as_ref().map_or(null(), |l| l.as_ptr()),
                if cb_null { null() } else { &cb },
                visible,
                logging_on as i32,
            )
        };
        let msgs = check_messages("fmi2Instantiate", mark, env_tag(s) as usize, name.to_str().ok());
        if c.is_null() {
            assert!(!good || v == 10, "fmi2Instantiate refused good arguments (variant {v})");
            if !cb_null && cb.logger.is_some() {
                assert!(msgs.iter().any(|m| m.status == fmi2Error), "fmi2Instantiate gave NULL without a message");
            }
            return;
        }
        assert!(good || v == 10, "fmi2Instantiate accepted bad arguments (variant {v})");
        if self.live(s) {
            // keep the slot's instance; free the new one
            let mark = log_len();
            // SAFETY: a component just returned by fmi2Instantiate, not used again.
            unsafe { fmi2FreeInstance(c) };
            check_messages("fmi2FreeInstance", mark, env_tag(s) as usize, name.to_str().ok());
        } else {
            let slot = &mut self.slots[s];
            slot.c = c;
            slot.kind = kind;
            slot.name = name;
            slot.records.clear();
        }
    }

    fn free_instance(&mut self, s: usize) {
        if !self.live(s) {
            return;
        }
        let mark = log_len();
        // SAFETY: a live component of this harness; never used again.
        unsafe { fmi2FreeInstance(self.slots[s].c) };
        let slot = &mut self.slots[s];
        slot.c = null_mut();
        // its states went with it (their stale pointers are kept: they are only compared)
        slot.records.clear();
        self.after(s, "fmi2FreeInstance", mark, fmi2OK);
    }

    fn free_all(&mut self) {
        for s in 0..2 {
            self.free_instance(s);
        }
        log_clear();
    }

    fn vr(&self, s: usize, b: &mut Bytes) -> u32 {
        let n = fmu(self.slots[s].kind).table.vars.len() as u32;
        match b.u8() {
            k @ 0..=199 => k as u32 % n,
            k @ 200..=239 => n + (k - 200) as u32,
            k @ 240..=254 => [u32::MAX, u32::MAX - 1, 1 << 31, 9999, n - 1, 0][(k - 240) as usize % 6],
            _ => b.u32(),
        }
    }

    fn vrs(&self, s: usize, b: &mut Bytes) -> Vec<u32> {
        let n = b.u8() as usize % 5;
        (0..n).map(|_| self.vr(s, b)).collect()
    }

    fn var_name(&self, s: usize, vr: u32) -> Option<&'static str> {
        fmu(self.slots[s].kind).table.by_vr(vr).map(|v| v.name.as_str())
    }

    /// `fmi2GetReal` of `vrs` on slot `s` (values read with fmi2OK must be finite).
    fn get_real(&mut self, s: usize, vrs: &[u32]) {
        let c = self.slots[s].c;
        if inst(c).mode() == Mode::InitializationMode && !params_in_budget(c) {
            return; // an output would prepare (solve) with out-of-budget parameters
        }
        let mut v = vec![0.0; vrs.len()];
        let mark = log_len();
        // SAFETY: a live component, arrays of vrs.len() elements.
        let st = unsafe { fmi2GetReal(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        self.after(s, "fmi2GetReal", mark, st);
        if st == fmi2OK {
            assert!(v.iter().all(|x| x.is_finite()), "fmi2GetReal {vrs:?} returned fmi2OK and {v:?}");
        }
    }

    /// One call of a program on slot `s`.
    fn op(&mut self, s: usize, code: u8, b: &mut Bytes) {
        match code % 32 {
            op::INSTANTIATE => return self.instantiate_variant(s, b),
            op::NULL_COMPONENT => return null_component(b),
            _ => {}
        }
        if !self.live(s) {
            return;
        }
        let c = self.slots[s].c;
        macro_rules! call {
            ($name:expr, $e:expr) => {{
                let mark = log_len();
                // SAFETY: a live component; every pointer argument is valid for the call.
                let st = unsafe { $e };
                self.after(s, $name, mark, st);
                st
            }};
        }
        match code % 32 {
            op::SETUP => {
                let tol_def = b.bool() as i32;
                let tol = real(b);
                let start = real(b);
                let stop_def = b.bool() as i32;
                let stop = if b.bool() { start + 0.05 * (1 + b.u8() % 8) as f64 } else { real(b) };
                let st = call!("fmi2SetupExperiment", fmi2SetupExperiment(c, tol_def, tol, start, stop_def, stop));
                if st == fmi2OK {
                    assert!(inst(c).time().is_finite());
                }
            }
            op::ENTER => {
                call!("fmi2EnterInitializationMode", fmi2EnterInitializationMode(c));
            }
            op::EXIT if params_in_budget(c) => {
                let st = call!("fmi2ExitInitializationMode", fmi2ExitInitializationMode(c));
                if st == fmi2OK {
                    let i = inst(c);
                    assert_eq!(i.mode(), Mode::StepComplete);
                    let out = i.simulation().map(|s| s.outputs()).unwrap_or_default();
                    assert!(out.iter().all(|v| v.is_finite()), "initialized with non-finite outputs {out:?}");
                }
            }
            op::EXIT => {}
            op::STEP => self.do_step(s, b),
            op::GET_REAL => {
                let vrs = self.vrs(s, b);
                self.get_real(s, &vrs);
            }
            op::SET_REAL => {
                let vrs = self.vrs(s, b);
                let v: Vec<f64> = vrs
                    .iter()
                    .map(|&vr| {
                        let x = real(b);
                        self.var_name(s, vr).map_or(x, |n| fold(n, x, false))
                    })
                    .collect();
                let st = call!("fmi2SetReal", fmi2SetReal(c, vrs.as_ptr(), vrs.len(), v.as_ptr()));
                if st == fmi2OK {
                    assert!(v.iter().all(|x| x.is_finite()), "fmi2SetReal accepted {v:?}");
                }
            }
            op::GET_INTEGER => {
                let vrs = self.vrs(s, b);
                if inst(c).mode() == Mode::InitializationMode && !params_in_budget(c) {
                    return;
                }
                let mut v = vec![0; vrs.len()];
                call!("fmi2GetInteger", fmi2GetInteger(c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()));
            }
            op::SET_INTEGER => {
                let vrs = self.vrs(s, b);
                let v: Vec<i32> = vrs
                    .iter()
                    .map(|&vr| {
                        let x = integer(b);
                        self.var_name(s, vr).map_or(x, |n| fold(n, x as f64, true) as i32)
                    })
                    .collect();
                call!("fmi2SetInteger", fmi2SetInteger(c, vrs.as_ptr(), vrs.len(), v.as_ptr()));
            }
            op::BOOLEAN_STRING => {
                let which = b.u8() % 4;
                let vrs = self.vrs(s, b);
                let mut bools = vec![0; vrs.len()];
                let strs = vec![c"x".as_ptr(); vrs.len()];
                let mut out = vec![null(); vrs.len()];
                let (n, p) = (vrs.len(), vrs.as_ptr());
                match which {
                    0 => call!("fmi2GetBoolean", fmi2GetBoolean(c, p, n, bools.as_mut_ptr())),
                    1 => call!("fmi2SetBoolean", fmi2SetBoolean(c, p, n, bools.as_ptr())),
                    2 => call!("fmi2GetString", fmi2GetString(c, p, n, out.as_mut_ptr())),
                    _ => call!("fmi2SetString", fmi2SetString(c, p, n, strs.as_ptr())),
                };
            }
            op::GET_STATE => {
                let k = b.u8() as usize % STATE_SLOTS;
                let mut h = self.slots[s].states[k];
                let st = call!("fmi2GetFMUstate", fmi2GetFMUstate(c, &mut h));
                if st == fmi2OK {
                    assert!(!h.is_null(), "fmi2GetFMUstate returned fmi2OK and NULL");
                    let rec = observe(c);
                    let slot = &mut self.slots[s];
                    slot.states[k] = h;
                    slot.records.insert(h as usize, rec);
                }
            }
            op::SET_STATE => {
                let k = b.u8() as usize % STATE_SLOTS;
                let h = self.slots[s].states[k];
                let st = call!("fmi2SetFMUstate", fmi2SetFMUstate(c, h));
                if st == fmi2OK {
                    if let Some(rec) = self.slots[s].records.get(&(h as usize)) {
                        let now = observe(c);
                        assert_eq!(&now, rec, "fmi2SetFMUstate: not the time, mode and outputs the state was taken at");
                    } else if nonfinite_outputs(c) {
                        panic!("fmi2SetFMUstate accepted a state whose outputs are not finite");
                    }
                }
            }
            op::FREE_STATE => {
                let k = b.u8() as usize % STATE_SLOTS;
                let mut h = self.slots[s].states[k];
                let old = h as usize;
                let st = call!("fmi2FreeFMUstate", fmi2FreeFMUstate(c, &mut h));
                if st == fmi2OK {
                    assert!(h.is_null(), "fmi2FreeFMUstate did not set the handle to NULL");
                    let slot = &mut self.slots[s];
                    slot.states[k] = h;
                    slot.records.remove(&old);
                }
            }
            op::SERIALIZE => {
                let k = b.u8() as usize % STATE_SLOTS;
                let j = b.u8() as usize % BUFFERS;
                // variant 1: a buffer one byte short; 2: a NULL buffer; 3: a NULL size pointer
                let variant = b.u8() % 4;
                let h = self.slots[s].states[k];
                let mut size = 0usize;
                let psize: *mut usize = if variant == 3 { null_mut() } else { &mut size };
                let st = call!("fmi2SerializedFMUstateSize", fmi2SerializedFMUstateSize(c, h, psize));
                if st != fmi2OK || variant == 3 {
                    return;
                }
                let n = if variant == 1 { size.saturating_sub(1) } else { size };
                let mut buf = vec![0u8; n];
                let p = if variant == 2 { null_mut() } else { buf.as_mut_ptr() as *mut fmi2Byte };
                let st = call!("fmi2SerializeFMUstate", fmi2SerializeFMUstate(c, h, p, n));
                if st == fmi2OK {
                    assert!(variant == 0, "fmi2SerializeFMUstate accepted a short or NULL buffer");
                    self.buffers[j] = buf;
                }
            }
            op::DESERIALIZE => {
                let j = b.u8() as usize % BUFFERS;
                let k = b.u8() as usize % STATE_SLOTS;
                let bytes = self.mutate(s, j, b);
                let null_buf = b.bool();
                let mut h = self.slots[s].states[k];
                let p = if null_buf { null() } else { bytes.as_ptr() as *const fmi2Byte };
                let n = if null_buf { bytes.len().max(1) } else { bytes.len() };
                let st = call!("fmi2DeSerializeFMUstate", fmi2DeSerializeFMUstate(c, p, n, &mut h));
                if st == fmi2OK {
                    assert!(!h.is_null() && !null_buf);
                    let slot = &mut self.slots[s];
                    slot.states[k] = h;
                    slot.records.remove(&(h as usize));
                    self.reserialize(s, h, &bytes);
                }
            }
            op::RESET => {
                let st = call!("fmi2Reset", fmi2Reset(c));
                if st == fmi2OK {
                    assert_eq!(inst(c).mode(), Mode::Instantiated);
                }
            }
            op::TERMINATE => {
                call!("fmi2Terminate", fmi2Terminate(c));
            }
            op::FREE_INSTANCE => self.free_instance(s),
            op::DEBUG_LOGGING => {
                let on = b.bool() as i32;
                let n = b.u8() as usize % 4;
                let names: Vec<Option<CString>> = (0..n)
                    .map(|_| match b.u8() as usize % (LOG_CATEGORIES.len() + 3) {
                        k if k < LOG_CATEGORIES.len() => Some(CString::new(LOG_CATEGORIES[k].0).unwrap()),
                        k if k == LOG_CATEGORIES.len() => Some(CString::new("logNoSuchCategory %s #").unwrap()),
                        k if k == LOG_CATEGORIES.len() + 1 => Some(CString::new("").unwrap()),
                        _ => None,
                    })
                    .collect();
                let ptrs: Vec<fmi2String> = names.iter().map(|x| x.as_ref().map_or(null(), |s| s.as_ptr())).collect();
                let p = if n > 0 && b.u8() == 0 { null() } else { ptrs.as_ptr() };
                call!("fmi2SetDebugLogging", fmi2SetDebugLogging(c, on, n, p));
            }
            op::STATUS => {
                let which = b.u8() % 5;
                let kind = match b.u8() % 8 {
                    k @ 0..=3 => k as i32,
                    4 => -1,
                    5 => 4,
                    6 => 1000,
                    _ => b.u32() as i32,
                };
                let mut st_out = 0;
                let mut r = 0.0;
                let mut i = 0;
                let mut sp = null();
                match which {
                    0 => {
                        call!("fmi2GetStatus", fmi2GetStatus(c, kind, &mut st_out));
                    }
                    1 => {
                        let st = call!("fmi2GetRealStatus", fmi2GetRealStatus(c, kind, &mut r));
                        if st == fmi2OK {
                            assert!(r.is_finite(), "fmi2GetRealStatus returned fmi2OK and {r}");
                        }
                    }
                    2 => {
                        call!("fmi2GetIntegerStatus", fmi2GetIntegerStatus(c, kind, &mut i));
                    }
                    3 => {
                        let st = call!("fmi2GetBooleanStatus", fmi2GetBooleanStatus(c, kind, &mut i));
                        if st == fmi2OK {
                            assert!(i == 0 || i == 1, "fmi2GetBooleanStatus returned {i}");
                        }
                    }
                    _ => {
                        call!("fmi2GetStringStatus", fmi2GetStringStatus(c, kind, &mut sp));
                    }
                }
            }
            op::UNSUPPORTED => {
                let which = b.u8() % 4;
                let vrs = self.vrs(s, b);
                let order = vec![1; vrs.len()];
                let mut v = vec![0.0; vrs.len()];
                let (n, p) = (vrs.len(), vrs.as_ptr());
                match which {
                    0 => call!(
                        "fmi2GetDirectionalDerivative",
                        fmi2GetDirectionalDerivative(c, p, n, p, n, v.as_ptr(), v.as_mut_ptr())
                    ),
                    1 => call!(
                        "fmi2SetRealInputDerivatives",
                        fmi2SetRealInputDerivatives(c, p, n, order.as_ptr(), v.as_ptr())
                    ),
                    2 => call!(
                        "fmi2GetRealOutputDerivatives",
                        fmi2GetRealOutputDerivatives(c, p, n, order.as_ptr(), v.as_mut_ptr())
                    ),
                    _ => call!("fmi2CancelStep", fmi2CancelStep(c)),
                };
            }
            op::NULL_ARGUMENT => {
                let vr = [0u32];
                let mut v = [0.0];
                let mut iv = [0];
                match b.u8() % 10 {
                    0 => call!("fmi2GetReal", fmi2GetReal(c, null(), 1, v.as_mut_ptr())),
                    1 => call!("fmi2GetReal", fmi2GetReal(c, vr.as_ptr(), 1, null_mut())),
                    2 => call!("fmi2SetReal", fmi2SetReal(c, vr.as_ptr(), 1, null())),
                    3 => call!("fmi2GetInteger", fmi2GetInteger(c, null(), 1, iv.as_mut_ptr())),
                    4 => call!("fmi2SetInteger", fmi2SetInteger(c, vr.as_ptr(), 1, null())),
                    5 => call!("fmi2GetFMUstate", fmi2GetFMUstate(c, null_mut())),
                    6 => call!("fmi2DeSerializeFMUstate", fmi2DeSerializeFMUstate(c, null(), 0, null_mut())),
                    7 => call!("fmi2GetRealStatus", fmi2GetRealStatus(c, fmi2LastSuccessfulTime, null_mut())),
                    8 => call!("fmi2GetBooleanStatus", fmi2GetBooleanStatus(c, fmi2Terminated, null_mut())),
                    _ => call!("fmi2SetFMUstate", fmi2SetFMUstate(c, null_mut())),
                };
            }
            op::FOREIGN_STATE => {
                // the other slot's FMU state: refused (states belong to their instance)
                let k = b.u8() as usize % STATE_SLOTS;
                let mut h = self.slots[1 - s].states[k];
                let theirs = h;
                match b.u8() % 4 {
                    0 => call!("fmi2SetFMUstate", fmi2SetFMUstate(c, h)),
                    1 => call!("fmi2GetFMUstate", fmi2GetFMUstate(c, &mut h)),
                    2 => call!("fmi2FreeFMUstate", fmi2FreeFMUstate(c, &mut h)),
                    _ => {
                        let mut n = 0;
                        call!("fmi2SerializedFMUstateSize", fmi2SerializedFMUstateSize(c, h, &mut n))
                    }
                };
                // a foreign pointer is neither adopted nor freed (unless the address is reused by
                // one of this instance's own states)
                if !theirs.is_null() && !inst(c).owns_state(theirs) {
                    assert_eq!(h, theirs, "a foreign FMU state pointer was changed");
                }
            }
            op::INFO => {
                // SAFETY: static strings.
                let (tp, ver) = unsafe { (CStr::from_ptr(fmi2GetTypesPlatform()), CStr::from_ptr(fmi2GetVersion())) };
                assert_eq!((tp.to_bytes(), ver.to_bytes()), (&b"default"[..], &b"2.0"[..]));
            }
            _ => {}
        }
    }

    /// Bytes to deserialize: buffer `j` as is, with a byte changed (refused by the checksum),
    /// with payload bytes changed and a valid frame around them, truncated, padded, or bytes of
    /// the input (raw or framed).
    fn mutate(&self, s: usize, j: usize, b: &mut Bytes) -> Vec<u8> {
        let mut v = self.buffers[j].clone();
        let guid = fmu(self.slots[s].kind).guid.to_str().unwrap();
        match b.u8() % 8 {
            0 | 1 => v,
            2 => {
                let k = b.u32() as usize;
                let x = b.u8().max(1);
                if !v.is_empty() {
                    let n = v.len();
                    v[k % n] ^= x;
                }
                v
            }
            3 | 4 => {
                let mut p = payload(&v).map(<[u8]>::to_vec).unwrap_or_default();
                for _ in 0..1 + b.u8() % 4 {
                    let k = b.u32() as usize;
                    let x = b.u8();
                    if !p.is_empty() {
                        let n = p.len();
                        p[k % n] = x;
                    }
                }
                frame(guid, &p)
            }
            5 => {
                let n = b.u32() as usize % (v.len() + 1);
                v.truncate(n);
                v
            }
            6 => {
                let n = 1 + b.u8() as usize % 8;
                v.extend(b.take(n));
                v
            }
            _ => {
                let n = b.u8() as usize;
                let raw = b.take(n);
                if b.bool() {
                    frame(guid, &raw)
                } else {
                    raw
                }
            }
        }
    }

    /// A deserialized state serializes back to the bytes it came from.
    fn reserialize(&mut self, s: usize, h: fmi2FMUstate, bytes: &[u8]) {
        let c = self.slots[s].c;
        let mut n = 0usize;
        let mark = log_len();
        // SAFETY: a live component, its own state, a valid out-pointer.
        let st = unsafe { fmi2SerializedFMUstateSize(c, h, &mut n) };
        self.after(s, "fmi2SerializedFMUstateSize", mark, st);
        assert_eq!(st, fmi2OK, "the size of a deserialized state");
        let mut buf = vec![0u8; n];
        let mark = log_len();
        // SAFETY: as above; the buffer holds n bytes.
        let st = unsafe { fmi2SerializeFMUstate(c, h, buf.as_mut_ptr() as *mut fmi2Byte, n) };
        self.after(s, "fmi2SerializeFMUstate", mark, st);
        assert_eq!(st, fmi2OK, "serializing a deserialized state");
        assert!(
            buf == bytes,
            "a deserialized state serializes to other bytes ({} vs {} bytes)",
            buf.len(),
            bytes.len()
        );
    }

    /// `fmi2DoStep` with a communication point and a step size chosen from the input.
    fn do_step(&mut self, s: usize, b: &mut Bytes) {
        let c = self.slots[s].c;
        let t = inst(c).time();
        let stop = inst(c).run().stop_time;
        let dt = fmu(self.slots[s].kind).table.step_size;
        let tc = match b.u8() % 8 {
            0..=3 => t,
            4 => t * (1.0 + 1e-10),
            5 => t + 1e-6,
            6 => real(b),
            _ => t - dt,
        };
        let h = match b.u8() % 16 {
            0..=3 => dt,
            4 => 0.5 * dt,
            5 => 2.0 * dt,
            6 => 3.7 * dt,
            7 => 16.0 * dt,
            8 => 1.5 * dt,
            9 => 0.0,
            10 => -dt,
            11 => stop.map_or(dt, |stop| stop - t + dt),
            12 => stop.map_or(dt, |stop| stop - t),
            13 => 1e-9 * dt,
            _ => real(b),
        };
        let no_prior = b.bool() as i32;
        self.step(s, tc, h, no_prior);
    }

    /// `fmi2DoStep(tc, h)` on slot `s`, if within the work budget.
    fn step(&mut self, s: usize, tc: f64, h: f64, no_prior: i32) {
        let c = self.slots[s].c;
        if !step_in_budget(c, tc, h) {
            return;
        }
        let before = inst(c).time();
        let mark = log_len();
        // SAFETY: a live component.
        let st = unsafe { fmi2DoStep(c, tc, h, no_prior) };
        self.after(s, "fmi2DoStep", mark, st);
        let i = inst(c);
        if st == fmi2OK {
            assert_eq!(i.time().to_bits(), (tc + h).to_bits(), "fmi2DoStep({tc}, {h}) ended at {}", i.time());
            let out = i.simulation().map(|s| s.outputs()).unwrap_or_default();
            assert!(out.iter().all(|v| v.is_finite()), "fmi2DoStep returned fmi2OK with outputs {out:?}");
        } else if st == fmi2Discard {
            assert_eq!(i.mode(), Mode::StepFailed, "a discarded step leaves the instance in Step Failed");
            assert_eq!(i.time().to_bits(), before.to_bits(), "a discarded step moved the time");
            assert!(i.run().terminated && i.run().last_successful_time == tc);
            let out = i.simulation().map(|s| s.outputs()).unwrap_or_default();
            assert!(out.iter().all(|v| v.is_finite()), "a discarded step left outputs {out:?}");
        }
    }

    /// Runs a program (as `fmi_calls` does after its configuration byte).
    fn run(&mut self, program: &[u8]) {
        let mut b = Bytes::new(program);
        let mut ops = 0;
        while !b.done() && ops < MAX_OPS {
            let code = b.u8();
            if tracing() {
                eprintln!("[{}] op {} at byte {}", code >> 7, (code & 0x7f) % 32, b.p - 1);
            }
            self.op((code >> 7) as usize, code & 0x7f, &mut b);
            ops += 1;
        }
    }
}

/// Calls with a NULL component: refused with fmi2Error, nothing crashes.
fn null_component(b: &mut Bytes) {
    let c = null_mut();
    let mut v = [0.0];
    let vr = [0u32];
    let mut h = null_mut();
    // SAFETY: every export checks for a NULL component.
    let st = unsafe {
        match b.u8() % 8 {
            0 => fmi2DoStep(c, 0.0, 0.01, 0),
            1 => fmi2GetReal(c, vr.as_ptr(), 1, v.as_mut_ptr()),
            2 => fmi2SetReal(c, vr.as_ptr(), 1, v.as_ptr()),
            3 => fmi2Reset(c),
            4 => fmi2GetFMUstate(c, &mut h),
            5 => fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
            6 => fmi2Terminate(c),
            _ => {
                fmi2FreeInstance(c);
                fmi2Error
            }
        }
    };
    assert_eq!(st, fmi2Error, "a call with a NULL component");
}

impl Drop for Harness {
    fn drop(&mut self) {
        // instances (and their FMU states) are freed also when a check fails
        for slot in &mut self.slots {
            if !slot.c.is_null() {
                // SAFETY: a live component of this harness.
                unsafe { fmi2FreeInstance(slot.c) };
                slot.c = null_mut();
            }
        }
        log_clear();
    }
}

// ============================================================================ fmi_calls target

/// FMI call program target. Byte 0: bit 0 a second instance; bits 1-2 and 3-4 the scene of
/// each ([`Kind::from_byte`]); bit 5 `loggingOn`. Then calls: an opcode byte (bit 7 the instance, the rest
/// modulo 32 the function, see [`op`]) followed by the bytes of its arguments; at most
/// [`MAX_OPS`] calls.
pub fn fmi_calls(data: &[u8]) {
    let cfg = data.first().copied().unwrap_or(0);
    let mut h = Harness::new();
    for s in 0..1 + (cfg & 1) as usize {
        let kind = Kind::from_byte((cfg >> (1 + 2 * s)) & 3);
        assert!(h.instantiate(s, kind, cfg & 32 != 0), "fmi2Instantiate of the fuzzing scene failed");
    }
    h.run(data.get(1..).unwrap_or_default());
    h.free_all();
}

// ============================================================================ state target

/// Real serialized states of scene `k` (after initialization; after 1 and after 3 steps), the
/// bases of the state target's edit mode.
fn real_states(k: Kind) -> &'static [Vec<u8>] {
    static D: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    static S: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    static P: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    let make = || {
        [0usize, 1, 3]
            .iter()
            .map(|&steps| {
                let mut h = Harness::new();
                assert!(h.instantiate(0, k, false), "fmi2Instantiate of the fuzzing scene failed");
                let mut p = Prog::default();
                p.stage(0, 2);
                for _ in 0..steps {
                    p.step(0);
                }
                p.get_state(0, 0).serialize(0, 0, 0);
                h.run(&p.0);
                let b = std::mem::take(&mut h.buffers[0]);
                assert!(!b.is_empty(), "no state of the fuzzing scene was serialized");
                let p = payload(&b).unwrap();
                let (single, elems) = fields(p);
                let end = single.iter().chain(&elems).map(|&(o, w)| o + w).max();
                assert_eq!(end, Some(p.len()), "the harness's payload layout differs from state.rs");
                h.free_all();
                b
            })
            .collect()
    };
    match k {
        Kind::Dynamic => D.get_or_init(make),
        Kind::Static => S.get_or_init(make),
        Kind::Plain => P.get_or_init(make),
    }
}

/// 64-bit patterns for the edit mode: counts, sizes and doubles that break assumptions.
const SPECIAL_WORDS: [u64; 16] = [
    0,
    1,
    2,
    u64::MAX,
    u64::MAX - 1,
    1 << 53,
    1 << 63,
    0x7ff0_0000_0000_0000, // inf
    0x7ff8_0000_0000_0000, // NaN
    0x8000_0000_0000_0000, // -0.0
    0xbff0_0000_0000_0000, // -1.0
    0x0000_0000_0000_0001, // the smallest subnormal
    0x7fef_ffff_ffff_ffff, // f64::MAX
    0x0190_0000_0000_0000, // ~1e-300
    0x3f84_7ae1_47ae_147b, // 0.01
    u32::MAX as u64,
];

/// The fields of a payload as `state::encode` lays them out: (offset, width) of the single
/// fields (flags, times, counters, vector lengths) and of the vector elements.
/// (offset, width) of fields in a payload.
type Spans = Vec<(usize, usize)>;

fn fields(p: &[u8]) -> (Spans, Spans) {
    let mut single = Vec::new();
    let mut elems = Vec::new();
    let mut o = 0usize;
    let word = |o: usize| p.get(o..o + 8).map_or(0, |b| u64::from_le_bytes(b.try_into().unwrap()) as usize);
    let one = |o: &mut usize, w: usize, single: &mut Vec<(usize, usize)>| {
        single.push((*o, w));
        *o += w;
        p.get(*o - w).copied().unwrap_or(0)
    };
    let vector = |o: &mut usize, each: usize, single: &mut Vec<(usize, usize)>, elems: &mut Vec<(usize, usize)>| {
        let n = word(*o).min(p.len() / 8);
        single.push((*o, 8));
        *o += 8;
        for _ in 0..n * each {
            elems.push((*o, 8));
            *o += 8;
        }
    };
    one(&mut o, 1, &mut single); // mode
    one(&mut o, 1, &mut single); // setup done
    one(&mut o, 8, &mut single); // start time
    if one(&mut o, 1, &mut single) == 1 {
        one(&mut o, 8, &mut single); // stop time
    }
    vector(&mut o, 1, &mut single, &mut elems); // parameters
    vector(&mut o, 1, &mut single, &mut elems); // inputs
    one(&mut o, 8, &mut single); // static time
    one(&mut o, 8, &mut single); // last successful time
    one(&mut o, 1, &mut single); // terminated
    if one(&mut o, 1, &mut single) == 1 {
        vector(&mut o, 1, &mut single, &mut elems); // prepared parameters
        vector(&mut o, 1, &mut single, &mut elems); // prepared inputs
    }
    let n = word(o).min(p.len());
    one(&mut o, 8, &mut single); // number of input derivatives
    for _ in 0..n {
        if one(&mut o, 1, &mut single) == 1 {
            one(&mut o, 8, &mut single); // an input derivative
        }
    }
    if one(&mut o, 1, &mut single) == 1 {
        one(&mut o, 8, &mut single); // time of the previous inputs
        vector(&mut o, 1, &mut single, &mut elems); // previous inputs
    }
    if one(&mut o, 1, &mut single) == 1 {
        one(&mut o, 8, &mut single); // t
        for _ in 0..3 {
            vector(&mut o, 1, &mut single, &mut elems); // x, v, a
        }
        vector(&mut o, 5, &mut single, &mut elems); // EAS parameters
        for _ in 0..2 {
            vector(&mut o, 1, &mut single, &mut elems); // prev_force, reactions
        }
        one(&mut o, 8, &mut single); // strain energy
        for _ in 0..2 {
            vector(&mut o, 1, &mut single, &mut elems); // inputs, inputs_prev
        }
        for _ in 0..3 {
            one(&mut o, 8, &mut single); // h_next, good_steps, response scale
        }
        for _ in 0..2 {
            vector(&mut o, 1, &mut single, &mut elems); // past accelerations
        }
        one(&mut o, 8, &mut single); // past steps
        one(&mut o, 8, &mut single); // past step size
        one(&mut o, 1, &mut single); // period-two flag
        for _ in 0..6 {
            one(&mut o, 8, &mut single); // counters
        }
    }
    single.retain(|&(o, w)| o + w <= p.len());
    elems.retain(|&(o, w)| o + w <= p.len());
    (single, elems)
}

/// The edit mode: `[base]` then edits `[field, kind, value...]` applied to the payload of one
/// of the real states (`real_states`), framed with a valid header and checksum afterwards.
/// Field byte: bit 0 clear, single field `(b >> 1) % n`; set, vector element
/// `(b >> 1 | next << 7) % n`. Kind: 0 a special word (next byte), 1 raw 8 bytes, 2 one byte,
/// 3 a real (`real`); a 1-byte field takes the lowest byte.
fn edited(k: Kind, rest: &[u8]) -> Vec<u8> {
    let mut b = Bytes::new(rest);
    let bases = real_states(k);
    let base = &bases[b.u8() as usize % bases.len()];
    let mut p = payload(base).expect("a real state has a payload").to_vec();
    let (single, elems) = fields(&p);
    while !b.done() {
        let sel = b.u8();
        let (off, w) = if sel & 1 == 0 || elems.is_empty() {
            single[(sel >> 1) as usize % single.len()]
        } else {
            elems[((sel >> 1) as usize | (b.u8() as usize) << 7) % elems.len()]
        };
        let v: [u8; 8] = match b.u8() % 4 {
            0 => SPECIAL_WORDS[b.u8() as usize % SPECIAL_WORDS.len()].to_le_bytes(),
            1 => b.array::<8>(),
            2 => [b.u8(), 0, 0, 0, 0, 0, 0, 0],
            _ => real(&mut b).to_le_bytes(),
        };
        p[off..off + w].copy_from_slice(&v[..w]);
    }
    frame(fmu(k).guid.to_str().unwrap(), &p)
}

/// Serialized-state target. Byte 0: bits 0-1 the scene ([`Kind::from_byte`]); bits 2-3 what
/// the rest is: 0 the serialized bytes themselves, 1 a payload that the harness frames (header
/// with magic, version, length and GUID; checksum), 2 and 3 edits of a real state of the scene
/// (see `edited`); bits 4-5 the instance's state before `fmi2DeSerializeFMUstate` (Instantiated,
/// Initialization Mode, initialized, one step done); bits 6-7 the steps of the scene's step
/// size after `fmi2SetFMUstate`. Every variable and the status are read at the end.
pub fn state(data: &[u8]) {
    let Some((&flags, rest)) = data.split_first() else { return };
    let kind = Kind::from_byte(flags & 3);
    let f = fmu(kind);
    let bytes = match (flags >> 2) & 3 {
        0 => rest.to_vec(),
        1 => frame(f.guid.to_str().unwrap(), rest),
        _ => edited(kind, rest),
    };
    let mut h = Harness::new();
    assert!(h.instantiate(0, kind, false), "fmi2Instantiate of the fuzzing scene failed");
    h.run(&Prog::default().stage(0, (flags >> 4) & 3).0);
    let c = h.slots[0].c;
    let mut handle = null_mut();
    let mark = log_len();
    // SAFETY: a live component; the bytes live for the call.
    let st = unsafe { fmi2DeSerializeFMUstate(c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut handle) };
    h.after(0, "fmi2DeSerializeFMUstate", mark, st);
    if st != fmi2OK {
        return;
    }
    h.reserialize(0, handle, &bytes);
    let mark = log_len();
    // SAFETY: as above; the handle is the instance's own state.
    let st = unsafe { fmi2SetFMUstate(c, handle) };
    h.after(0, "fmi2SetFMUstate", mark, st);
    if st != fmi2OK {
        return;
    }
    if nonfinite_outputs(c) {
        let i = inst(c);
        let out = i.simulation().map(|s| s.outputs()).unwrap_or_default();
        panic!("fmi2SetFMUstate accepted a state whose outputs are not finite: {out:?}");
    }
    for _ in 0..flags >> 6 {
        if inst(c).mode() != Mode::StepComplete {
            break;
        }
        let t = inst(c).time();
        h.step(0, t, f.table.step_size, 0);
    }
    // read every variable and the status back
    h.get_real(0, &reals(kind));
    let mut p = Prog::default();
    for v in f.table.vars.iter().filter(|v| v.ty == ancf_shell::fmi_internals::vars::VarType::Integer) {
        p.op(0, op::GET_INTEGER).bytes(&[1, v.vr as u8]);
    }
    p.op(0, op::STATUS).bytes(&[1, 2]).op(0, op::STATUS).bytes(&[3, 3]);
    h.run(&p.0);
    h.free_all();
}

// ============================================================================ seeds

/// Writes programs for [`fmi_calls`] (the seed corpus, and the fixed sequences of [`state`]).
#[derive(Default, Clone)]
pub struct Prog(pub Vec<u8>);

impl Prog {
    pub fn op(&mut self, s: usize, code: u8) -> &mut Self {
        self.0.push(code | ((s as u8) << 7));
        self
    }
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.0.extend_from_slice(b);
        self
    }
    /// A real as raw bits.
    pub fn real(&mut self, v: f64) -> &mut Self {
        self.0.push(4);
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    pub fn setup(&mut self, s: usize, start: f64, stop: Option<f64>) -> &mut Self {
        self.op(s, op::SETUP).bytes(&[0]).real(0.0).real(start).bytes(&[stop.is_some() as u8, 0]);
        self.real(stop.unwrap_or(0.0))
    }
    /// The calls that bring a fresh instance to `stage`: 0 Instantiated, 1 Initialization Mode,
    /// 2 initialized, 3 one step done.
    pub fn stage(&mut self, s: usize, stage: u8) -> &mut Self {
        if stage >= 1 {
            self.setup(s, 0.0, None).op(s, op::ENTER);
        }
        if stage >= 2 {
            self.op(s, op::EXIT);
        }
        if stage >= 3 {
            self.step(s);
        }
        self
    }
    /// A step of the scene's step size from the FMU's time.
    pub fn step(&mut self, s: usize) -> &mut Self {
        self.op(s, op::STEP).bytes(&[0, 0, 0])
    }
    /// A step of `h` from the FMU's time.
    pub fn step_h(&mut self, s: usize, h: f64) -> &mut Self {
        self.op(s, op::STEP).bytes(&[0, 14]).real(h).bytes(&[0])
    }
    pub fn get_real(&mut self, s: usize, vrs: &[u32]) -> &mut Self {
        for chunk in vrs.chunks(4) {
            self.op(s, op::GET_REAL).bytes(&[chunk.len() as u8]);
            self.0.extend(chunk.iter().map(|&v| v as u8));
        }
        self
    }
    pub fn set_real(&mut self, s: usize, vrs: &[u32], values: &[f64]) -> &mut Self {
        self.op(s, op::SET_REAL).bytes(&[vrs.len() as u8]);
        self.0.extend(vrs.iter().map(|&v| v as u8));
        for &v in values {
            self.real(v);
        }
        self
    }
    pub fn set_integer(&mut self, s: usize, vrs: &[u32], values: &[i32]) -> &mut Self {
        self.op(s, op::SET_INTEGER).bytes(&[vrs.len() as u8]);
        self.0.extend(vrs.iter().map(|&v| v as u8));
        for &v in values {
            self.bytes(&[2]).bytes(&v.to_le_bytes());
        }
        self
    }
    pub fn get_state(&mut self, s: usize, k: u8) -> &mut Self {
        self.op(s, op::GET_STATE).bytes(&[k])
    }
    pub fn set_state(&mut self, s: usize, k: u8) -> &mut Self {
        self.op(s, op::SET_STATE).bytes(&[k])
    }
    pub fn free_state(&mut self, s: usize, k: u8) -> &mut Self {
        self.op(s, op::FREE_STATE).bytes(&[k])
    }
    /// Serializes state `k` into buffer `j`.
    pub fn serialize(&mut self, s: usize, k: u8, j: u8) -> &mut Self {
        self.op(s, op::SERIALIZE).bytes(&[k, j, 0])
    }
    /// Deserializes buffer `j` (mutation bytes `m`, see `Harness::mutate`) into state `k`.
    pub fn deserialize(&mut self, s: usize, j: u8, k: u8, m: &[u8]) -> &mut Self {
        self.op(s, op::DESERIALIZE).bytes(&[j, k]).bytes(m).bytes(&[0])
    }
}

/// The value references of the Real variables of scene `k`.
fn reals(k: Kind) -> Vec<u32> {
    fmu(k).table.vars.iter().filter(|v| v.ty == ancf_shell::fmi_internals::vars::VarType::Real).map(|v| v.vr).collect()
}

fn vr_of(k: Kind, name: &str) -> u32 {
    fmu(k).table.by_name(name).unwrap_or_else(|| panic!("no variable {name} in the fuzzing scene")).vr
}

/// The seed programs of the `fmi_calls` corpus (name, bytes): typical master sequences.
pub fn fmi_call_seeds() -> Vec<(String, Vec<u8>)> {
    let d = Kind::Dynamic;
    let all_d = reals(d);
    let all_s = reals(Kind::Static);
    let outputs_d: Vec<u32> = fmu(d).table.outputs.iter().map(|&i| fmu(d).table.vars[i].vr).collect();
    let mut seeds = Vec::new();

    // a plain dynamic run (debug logging on): setup, initialization, steps with every
    // variable read, terminate
    let mut p = Prog(vec![32]);
    p.stage(0, 2).get_real(0, &all_d);
    for _ in 0..4 {
        p.step(0).get_real(0, &outputs_d);
    }
    p.op(0, op::TERMINATE);
    seeds.push(("run_dynamic".to_string(), p.0));

    // inputs (force, moment, motion) and the tunable load scale between steps; a stop time
    let mut p = Prog(vec![32]);
    p.setup(0, 0.0, Some(0.05)).op(0, op::ENTER);
    p.set_real(0, &[vr_of(d, "Fz"), vr_of(d, "My")], &[-2.0, 0.05]);
    p.set_real(0, &[vr_of(d, "materials.steel_like.E"), vr_of(d, "analysis.dt")], &[3e8, 0.005]);
    p.set_integer(0, &[vr_of(d, "analysis.max_iterations")], &[12]);
    p.op(0, op::EXIT);
    for k in 0..3 {
        p.set_real(0, &[vr_of(d, "lift"), vr_of(d, "twist")], &[0.001 * k as f64, 0.01 * k as f64]);
        p.step(0).set_real(0, &[vr_of(d, "load_scale")], &[1.0 + k as f64]);
    }
    p.get_real(0, &outputs_d);
    p.op(0, op::STEP).bytes(&[0, 11, 0]); // past the stop time
    p.op(0, op::STATUS).bytes(&[1, 2]);
    seeds.push(("inputs_parameters_stop_time".to_string(), p.0));

    // FMU states: get, step, set, serialize, deserialize (as is, damaged), free, reset
    let mut p = Prog(vec![0]);
    p.stage(0, 3).get_state(0, 0).step(0).step(0).set_state(0, 0);
    p.serialize(0, 0, 0).deserialize(0, 0, 1, &[0]).set_state(0, 1).step(0);
    p.deserialize(0, 0, 2, &[3, 0, 0, 0, 0, 0, 9]); // a payload byte changed, valid frame
    p.deserialize(0, 0, 2, &[2, 40, 0, 0, 0, 1]); // a flipped byte: checksum
    p.deserialize(0, 0, 2, &[5, 100, 0, 0, 0]); // truncated
    p.free_state(0, 0).free_state(0, 1).free_state(0, 1);
    p.op(0, op::RESET).set_state(0, 0).set_state(0, 2);
    seeds.push(("fmu_states".to_string(), p.0));

    // two instances (dynamic and static), a foreign state, free and instantiate again
    let mut p = Prog(vec![1 | (Kind::Static as u8) << 3]);
    p.stage(0, 2).stage(1, 2).get_real(1, &all_s);
    p.get_state(1, 0).op(0, op::FOREIGN_STATE).bytes(&[0, 0]);
    p.step(1).serialize(1, 0, 0).deserialize(0, 0, 1, &[0]); // the static state: another GUID
    p.op(1, op::FREE_INSTANCE).op(1, op::INSTANTIATE).bytes(&[1, 0, 0, 0]);
    p.stage(1, 3).op(0, op::RESET).stage(0, 3);
    seeds.push(("two_instances".to_string(), p.0));

    // misuse: calls in the wrong state, bad value references and values, NULL arguments,
    // unknown categories and status kinds, unsupported functions, bad instantiations
    let mut p = Prog(vec![0]);
    p.step(0).op(0, op::RESET);
    p.set_real(0, &[vr_of(d, "tip.z")], &[f64::NAN]).op(0, op::RESET);
    p.op(0, op::GET_REAL).bytes(&[1, 230]).op(0, op::RESET);
    p.op(0, op::BOOLEAN_STRING).bytes(&[0, 1, 0]).op(0, op::RESET);
    p.op(0, op::DEBUG_LOGGING).bytes(&[1, 1, 8]).op(0, op::RESET);
    p.op(0, op::STATUS).bytes(&[1, 2]).op(0, op::RESET);
    p.op(0, op::UNSUPPORTED).bytes(&[3, 0]).op(0, op::RESET);
    p.op(0, op::NULL_ARGUMENT).bytes(&[0]).op(0, op::RESET);
    p.op(0, op::NULL_COMPONENT).bytes(&[0]).op(0, op::INFO);
    p.stage(0, 2).step_h(0, 0.0).op(0, op::RESET).stage(0, 2).step_h(0, f64::NAN);
    for v in [7u8, 3, 9, 11, 12, 14] {
        p.op(0, op::INSTANTIATE).bytes(&[0, v, 0, 0]);
    }
    p.op(0, op::INSTANTIATE).bytes(&[0, 8, 0, 1, 0]); // Model Exchange
    seeds.push(("misuse".to_string(), p.0));

    // a static run with a force input
    let mut p = Prog(vec![(Kind::Static as u8) << 1 | 32]);
    p.setup(0, 0.0, Some(1.0)).op(0, op::ENTER).set_real(0, &[vr_of(Kind::Static, "Fz")], &[-3.0]);
    p.get_real(0, &all_s).op(0, op::EXIT).step(0).get_real(0, &all_s).op(0, op::TERMINATE).op(0, op::TERMINATE);
    seeds.push(("run_static".to_string(), p.0));

    // the scene without prescribed motion: a force input, states, a step past the end of the
    // scene's time
    let k = Kind::Plain;
    let mut p = Prog(vec![(k as u8) << 1]);
    p.stage(0, 2).set_real(0, &[vr_of(k, "Fz")], &[1.5]).step(0).get_state(0, 0).step_h(0, 0.05);
    p.get_real(0, &reals(k)).set_state(0, 0).step(0).get_real(0, &reals(k));
    seeds.push(("run_plain".to_string(), p.0));
    seeds
}

/// The seed inputs of the `state` corpus (name, bytes): real states of both scenes at several
/// points of a run, verbatim and framed, and damaged ones.
pub fn state_seeds() -> Vec<(String, Vec<u8>)> {
    // flags: scene | what the rest is << 2 | stage before << 4 | steps after << 6
    let flags = |k: Kind, what: u8, stage: u8, steps: u8| k as u8 | what << 2 | stage << 4 | steps << 6;
    let mut seeds = Vec::new();
    for kind in [Kind::Dynamic, Kind::Static, Kind::Plain] {
        let scene = kind.name();
        for (stage, steps) in [(0u8, 0usize), (1, 0), (2, 0), (2, 1), (2, 3)] {
            let mut h = Harness::new();
            assert!(h.instantiate(0, kind, false));
            let mut p = Prog::default();
            p.stage(0, stage);
            for _ in 0..steps {
                p.step(0);
            }
            p.get_state(0, 0).serialize(0, 0, 0);
            h.run(&p.0);
            let bytes = h.buffers[0].clone();
            assert!(!bytes.is_empty(), "no state was serialized");
            h.free_all();
            let tag = format!("{scene}_stage{stage}_{steps}steps");
            let body = payload(&bytes).unwrap();
            // into an initialized instance, two steps
            seeds.push((tag.clone(), [&[flags(kind, 0, 2, 2)][..], &bytes].concat()));
            // the framed payload into a fresh instance, one step
            seeds.push((format!("{tag}_framed"), [&[flags(kind, 1, 0, 1)][..], body].concat()));
            if stage == 2 && steps == 1 {
                let raw = flags(kind, 0, 2, 1);
                let mut v = bytes[..bytes.len() / 2].to_vec();
                seeds.push((format!("{tag}_truncated"), [&[raw][..], &v].concat()));
                v = bytes.clone();
                let k = v.len() / 3;
                v[k] ^= 0x10;
                seeds.push((format!("{tag}_flipped"), [&[raw][..], &v].concat()));
                v = bytes.clone();
                v.push(0);
                seeds.push((format!("{tag}_padded"), [&[raw][..], &v].concat()));
                v = bytes.clone();
                v[12] = 1;
                seeds.push((format!("{tag}_version"), [&[raw][..], &v].concat()));
                let other = fmu(if kind == Kind::Static { Kind::Dynamic } else { Kind::Static });
                v = frame(other.guid.to_str().unwrap(), body);
                seeds.push((format!("{tag}_other_guid"), [&[raw][..], &v].concat()));
                // framed, with a bad mode byte
                v = body.to_vec();
                v[0] = 9;
                seeds.push((format!("{tag}_framed_bad_mode"), [&[flags(kind, 1, 2, 1)][..], &v].concat()));
            }
        }
        // edit mode: base 1 (one step done) unchanged, and with a changed byte and word
        seeds.push((format!("{scene}_edit_none"), vec![flags(kind, 2, 2, 2), 1]));
        // the mode byte, and the first coordinate
        seeds.push((format!("{scene}_edit_mode"), vec![flags(kind, 2, 0, 1), 1, 0, 2, 3]));
        seeds.push((format!("{scene}_edit_element"), vec![flags(kind, 2, 2, 1), 2, 1, 0, 0, 14]));
    }
    seeds
}
