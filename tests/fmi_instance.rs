//! The FMU instance through its Rust API (no C ABI): state machine, variable table, FMU
//! states and their serialization, step failure. The C ABI is tested by c_tests/harness.c and
//! the fmpy tests in tests/fmu/ (tests/fmu/run.sh).

use ancf_shell::fmi_internals::types::*;
use ancf_shell::fmi_internals::vars::Causality;
use ancf_shell::fmi_internals::{describe, Instance, Logger, Mode, Sink};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

const ISO: &str = "fmu/scenes/iso_plate.json";

fn resources(scene: &str, tag: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fmi-{tag}")).join("resources");
    std::fs::create_dir_all(&dir).unwrap();
    let name = Path::new(scene).file_name().unwrap();
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join(scene), dir.join(name)).unwrap();
    dir
}

type Log = Arc<Mutex<Vec<(fmi2Status, String, String)>>>;

fn instance(scene: &str, tag: &str) -> (Instance, Log) {
    open(&resources(scene, tag), tag)
}

/// The resources of a bundled scene with `edit` applied to its JSON.
fn edited_resources(scene: &str, tag: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let dir = resources(scene, tag);
    let path = dir.join(Path::new(scene).file_name().unwrap());
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut v);
    std::fs::write(&path, v.to_string()).unwrap();
    dir
}

/// An instance on the resources in `dir`, logging into the returned list.
fn open(dir: &Path, tag: &str) -> (Instance, Log) {
    let log: Log = Arc::default();
    let l = log.clone();
    let sink = Sink::Rust(Box::new(move |s, c, m| l.lock().unwrap().push((s, c.to_string(), m.to_string()))));
    (Instance::new(Logger::new(sink, tag, false), dir, None, None).unwrap(), log)
}

fn last(log: &Log) -> String {
    log.lock().unwrap().last().map(|m| m.2.clone()).unwrap_or_default()
}

fn vr(i: &Instance, name: &str) -> u32 {
    i.table().by_name(name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

fn init(i: &mut Instance) {
    assert_eq!(i.setup_experiment(None, 0.0, None), fmi2OK);
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.exit_initialization_mode(), fmi2OK);
}

fn steps(i: &mut Instance, k0: usize, n: usize, h: f64, out: u32) -> Vec<f64> {
    (k0..k0 + n)
        .map(|k| {
            let tc = k as f64 * h;
            assert_eq!(i.do_step(tc, (k + 1) as f64 * h - tc), fmi2OK);
            let mut z = [0.0];
            assert_eq!(i.get_real(&[out], &mut z), fmi2OK);
            z[0]
        })
        .collect()
}

#[test]
fn table_and_model_description_agree() {
    for scene in ["fmu/scenes/iso_plate.json", "fmu/scenes/ort_cylinder.json", "fmu/scenes/ort_cylinder_static.json"] {
        let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(scene)).unwrap();
        let (sc, _, table, guid) = describe(&text, Path::new(".")).unwrap();
        let xml = ancf_shell::fmi_internals::xml::model_description(&sc, &table, &guid);
        assert!(xml.contains(&format!("guid=\"{guid}\"")));
        for v in &table.vars {
            let needle =
                format!("name=\"{}\" valueReference=\"{}\" causality=\"{}\"", v.name, v.vr, v.causality.as_str());
            assert!(xml.contains(&needle), "{scene}: {needle}");
        }
        assert_eq!(table.vars[0].name, "time");
        assert!(table.vars.iter().any(|v| v.causality == Causality::Output));
        // the GUID is a function of the content
        assert_eq!(describe(&text, Path::new(".")).unwrap().3, guid);
        let changed = text.replacen("\"description\": \"", "\"description\": \"x", 1);
        assert_ne!(describe(&changed, Path::new(".")).unwrap().3, guid);
    }
}

#[test]
fn golden_first_steps_and_state_round_trip() {
    let (mut i, _) = instance(ISO, "state");
    init(&mut i);
    let z = vr(&i, "tip.z");
    let first = steps(&mut i, 0, 5, 1e-3, z);
    assert!((first[0] - (-0.0001836)).abs() < 5e-5);
    let snap = i.snapshot();
    let bytes = i.serialize(&snap);
    let a = steps(&mut i, 5, 5, 1e-3, z);
    assert_eq!(i.restore(&snap), fmi2OK);
    let b = steps(&mut i, 5, 5, 1e-3, z);
    assert_eq!(a, b);
    // through bytes into a fresh instance
    let (mut j, _) = instance(ISO, "fresh");
    let s2 = j.deserialize(&bytes).unwrap();
    assert_eq!(s2, snap);
    assert_eq!(j.restore(&s2), fmi2OK);
    assert_eq!(j.mode(), Mode::StepComplete);
    assert_eq!(steps(&mut j, 5, 5, 1e-3, z), a);
    // reset gives a fresh instance
    assert_eq!(i.reset(), fmi2OK);
    init(&mut i);
    assert_eq!(steps(&mut i, 0, 5, 1e-3, z), first);
}

#[test]
fn damaged_states_are_refused() {
    let (mut i, log) = instance(ISO, "damaged");
    init(&mut i);
    let snap = i.snapshot();
    let bytes = i.serialize(&snap);
    for k in [0, 13, 20, 40, bytes.len() / 2, bytes.len() - 1] {
        let mut b = bytes.clone();
        b[k] ^= 0x20;
        assert!(i.deserialize(&b).is_err(), "flipped byte {k}");
        assert_eq!(i.reset(), fmi2OK);
    }
    for n in [0, 10, 60, bytes.len() - 1] {
        assert!(i.deserialize(&bytes[..n]).is_err(), "truncated to {n}");
        assert!(!last(&log).is_empty());
        i.reset();
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(i.deserialize(&longer).is_err());
}

#[test]
fn state_machine_and_values() {
    let (mut i, log) = instance(ISO, "machine");
    let z = vr(&i, "tip.z");
    let scale = vr(&i, "load_scale");
    assert_eq!(i.do_step(0.0, 1e-3), fmi2Error);
    assert!(last(&log).contains("not allowed"));
    assert_eq!(i.mode(), Mode::Error);
    assert_eq!(i.reset(), fmi2OK);
    assert_eq!(i.set_real(&[scale], &[2.0]), fmi2OK); // before setup: lenient
    assert_eq!(i.set_real(&[scale], &[f64::NAN]), fmi2Discard);
    init(&mut i);
    let mut v = [0.0];
    assert_eq!(i.get_real(&[scale], &mut v), fmi2OK);
    assert_eq!(v[0], 2.0);
    assert_eq!(i.set_real(&[z], &[1.0]), fmi2Error);
    assert!(last(&log).contains("output"));
    i.reset();
    init(&mut i);
    assert_eq!(i.get_real(&[9999], &mut v), fmi2Error);
    assert!(last(&log).contains("9999"));
    i.reset();
    init(&mut i);
    assert_eq!(i.do_step(0.5, 1e-3), fmi2Error);
    i.reset();
    init(&mut i);
    assert_eq!(i.terminate(), fmi2OK);
    assert_eq!(i.get_real(&[z], &mut v), fmi2OK);
    assert_eq!(i.do_step(0.0, 1e-3), fmi2Error);
}

fn set(i: &mut Instance, name: &str, v: f64) {
    let r = vr(i, name);
    let s = if i.table().vars[r as usize].ty == ancf_shell::fmi_internals::vars::VarType::Integer {
        i.set_integer(&[r], &[v as i32])
    } else {
        i.set_real(&[r], &[v])
    };
    assert_eq!(s, fmi2OK, "{name}");
}

/// An instance whose steps cannot converge (at most 8 Newton iterations, 1000 times the load:
/// the iterates blow up to a non-finite residual)
/// until `load_scale` is set back to 1.
fn failing_instance(tag: &str) -> (Instance, Log) {
    let (mut i, log) = instance(ISO, tag);
    set(&mut i, "analysis.max_iterations", 8.0);
    set(&mut i, "analysis.min_step", 2e-4);
    set(&mut i, "load_scale", 1000.0);
    init(&mut i);
    (i, log)
}

#[test]
fn impossible_step_is_discarded_with_terminated() {
    let (mut i, log) = failing_instance("discard");
    let z = vr(&i, "tip.z");
    // two good steps first, so that the failed one starts from a moving state with EAS
    // parameters, step-size memory and a kept factorization
    set(&mut i, "load_scale", 1.0);
    steps(&mut i, 0, 2, 1e-3, z);
    set(&mut i, "load_scale", 1000.0);
    let snap = i.snapshot();
    let before = i.serialize(&snap);
    assert_eq!(i.do_step(2e-3, 1e-3), fmi2Discard);
    assert!(last(&log).contains("could not be completed"));
    let mut t = -1.0;
    let mut term = 0;
    assert_eq!(i.get_real_status(fmi2LastSuccessfulTime, &mut t), fmi2OK);
    assert_eq!(i.get_boolean_status(fmi2Terminated, &mut term), fmi2OK);
    assert_eq!((t, term), (2e-3, 1));
    let mut v = [f64::NAN];
    assert_eq!(i.get_real(&[z], &mut v), fmi2OK);
    assert!(v[0].is_finite());
    assert_eq!(i.mode(), Mode::StepFailed);
    assert_eq!(i.time(), 2e-3);
    // the instance is exactly as before the step: simulation state (positions, velocities,
    // accelerations, EAS parameters, time, step-size memory, counters), parameters and inputs
    // bit for bit (Debug prints the shortest round-trip form of every double); only the FMI
    // status fields (mode, terminated; the last successful time is tc) say that a step was
    // discarded
    let now = format!("{:?}", i.snapshot());
    let status = |s: &str| (s.matches("mode: StepFailed").count(), s.matches("terminated: true").count());
    assert_eq!(status(&now), (1, 1), "{now}");
    let now =
        now.replacen("mode: StepFailed", "mode: StepComplete", 1).replacen("terminated: true", "terminated: false", 1);
    assert!(now == format!("{snap:?}"), "the failed step changed the state");
    // FMI 2.0 allows neither a setter nor a step in Step Failed: refused, the instance is in
    // the error state
    let scale = vr(&i, "load_scale");
    assert_eq!(i.set_real(&[scale], &[1.0]), fmi2Error);
    assert!(last(&log).contains("not allowed in state Step Failed"), "{}", last(&log));
    assert_eq!(i.mode(), Mode::Error);
    // a master goes on from the state saved before the step, in the same instance ...
    let saved = i.deserialize(&before).expect("saved state");
    assert_eq!(i.restore(&saved), fmi2OK);
    assert_eq!(i.mode(), Mode::StepComplete);
    set(&mut i, "load_scale", 1.0);
    let retry = steps(&mut i, 2, 3, 1e-3, z);
    assert_eq!(i.mode(), Mode::StepComplete);
    assert_eq!(i.get_boolean_status(fmi2Terminated, &mut term), fmi2OK);
    assert_eq!(term, 0);
    let snap = i.snapshot();
    let after = i.serialize(&snap);
    // ... bit-identically to a fresh instance restored from that state
    let (mut j, _) = failing_instance("discard-fresh");
    let saved = j.deserialize(&before).expect("saved state");
    assert_eq!(j.restore(&saved), fmi2OK);
    set(&mut j, "load_scale", 1.0);
    let fresh = steps(&mut j, 2, 3, 1e-3, z);
    assert_eq!(retry, fresh);
    let snap = j.snapshot();
    assert_eq!(j.serialize(&snap), after);
    assert_eq!(i.terminate(), fmi2OK);
}

#[test]
fn static_scene_solves_at_initialization() {
    let (mut i, _) = instance("fmu/scenes/iso_plate_static.json", "static");
    init(&mut i);
    let z = vr(&i, "tip.z");
    let mut a = [0.0];
    i.get_real(&[z], &mut a);
    assert!(a[0] < -0.5, "static deflection {}", a[0]);
    assert_eq!(i.do_step(0.0, 0.5), fmi2OK);
    let mut b = [0.0];
    i.get_real(&[z], &mut b);
    assert_eq!(a, b);
    assert_eq!(i.time(), 0.5);
}

/// A static FMU is quasi-static: `load_scale` set in step mode is solved at the next step, from
/// the last equilibrium, and equals a fresh static solve at that scale; back to the first scale
/// it returns to the first solution.
#[test]
fn static_scene_solves_again_when_load_scale_changes() {
    let fresh = |scale: f64| {
        let (mut i, _) = instance("fmu/scenes/iso_plate_static.json", "static-fresh");
        set(&mut i, "load_scale", scale);
        init(&mut i);
        let mut a = [0.0];
        let z = vr(&i, "tip.z");
        i.get_real(&[z], &mut a);
        a[0]
    };
    let (mut i, _) = instance("fmu/scenes/iso_plate_static.json", "static");
    init(&mut i);
    let z = vr(&i, "tip.z");
    let get = |i: &mut Instance| {
        let mut a = [0.0];
        assert_eq!(i.get_real(&[z], &mut a), fmi2OK);
        a[0]
    };
    let full = get(&mut i);
    let mut t = 0.0;
    for scale in [0.5, 0.25, 1.0] {
        set(&mut i, "load_scale", scale);
        assert_eq!(i.do_step(t, 0.5), fmi2OK);
        t += 0.5;
        let now = get(&mut i);
        let want = if scale == 1.0 { full } else { fresh(scale) };
        assert!((now - want).abs() <= 1e-9 * want.abs(), "scale {scale}: {now} vs fresh solve {want}");
    }
    assert!((get(&mut i) - full).abs() < 1e-9 * full.abs());
    // no change: the step only advances the time
    let before = get(&mut i);
    assert_eq!(i.do_step(t, 0.5), fmi2OK);
    assert_eq!(get(&mut i), before);
}

/// With `jacobian: reuse` the integrator keeps a factorization across steps, which an FMU
/// state cannot carry (the core exposes no way to drop it): a restored state continues with the
/// matrix the instance has at hand, so the continuation agrees with the original run to the
/// Newton tolerance, not to the bit. This measures it.
#[test]
fn state_restore_with_jacobian_reuse() {
    let dir = edited_resources("fmu/scenes/ort_cylinder.json", "reuse", |v| {
        v["analysis"]["dynamic"]["integrator"]["jacobian"] = serde_json::json!("reuse");
    });
    let mk = || open(&dir, "r").0;
    let mut i = mk();
    init(&mut i);
    let z = vr(&i, "tip.z");
    steps(&mut i, 0, 5, 2e-3, z);
    let snap = i.snapshot();
    let a = steps(&mut i, 5, 10, 2e-3, z);
    assert_eq!(i.restore(&snap), fmi2OK);
    let b = steps(&mut i, 5, 10, 2e-3, z);
    let mut j = mk();
    assert_eq!(j.restore(&snap), fmi2OK);
    let c = steps(&mut j, 5, 10, 2e-3, z);
    let d = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
    println!("jacobian reuse: restored in the same instance {:.2e} m, in a fresh one {:.2e} m", d(&a, &b), d(&a, &c));
    assert!(d(&a, &b) < 1e-9 && d(&a, &c) < 1e-9);
}

/// Error-controlled steps through the FMU: communication steps of 10 ms, an FMU state taken
/// mid-run (response scale and the controller's proposed step in it) gives the same steps
/// after a restore, in the same instance and through bytes in a fresh one.
#[test]
fn error_controlled_steps_restore_exactly() {
    let dir = edited_resources(ISO, "error-control", |v| {
        v["analysis"]["dynamic"]["dt"] = serde_json::json!(0.02);
        v["analysis"]["dynamic"]["integrator"] = serde_json::json!({
            "jacobian": "once_per_step", "reltol": 1e-6, "error_tolerance": 1e-3
        });
    });
    let mk = || open(&dir, "e").0;
    let mut i = mk();
    init(&mut i);
    let z = vr(&i, "tip.z");
    steps(&mut i, 0, 10, 0.01, z);
    assert_eq!(i.time(), 0.1);
    let snap = i.snapshot();
    let bytes = i.serialize(&snap);
    let a = steps(&mut i, 10, 10, 0.01, z);
    assert_eq!(i.restore(&snap), fmi2OK);
    assert_eq!(steps(&mut i, 10, 10, 0.01, z), a);
    let mut j = mk();
    let s2 = j.deserialize(&bytes).unwrap();
    assert_eq!(s2, snap);
    assert_eq!(j.restore(&s2), fmi2OK);
    assert_eq!(steps(&mut j, 10, 10, 0.01, z), a);
    assert!(a[9] < -0.1, "the tip moved: {}", a[9]);
}

/// An instance of the Iso plate refined to `n` x `n` elements (the scene written into its
/// resources).
fn refined_iso(n: usize, tag: &str) -> (Instance, Log) {
    let dir = edited_resources(ISO, tag, |v| {
        v["mesh"]["plate"]["nx"] = n.into();
        v["mesh"]["plate"]["ny"] = n.into();
    });
    open(&dir, tag)
}

#[test]
fn threads_parameter_sets_the_element_loop_and_refuses_out_of_range() {
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let (mut i, log) = refined_iso(24, &format!("threads-{threads}"));
        let t = vr(&i, "threads");
        assert_eq!(i.table().vars[t as usize].start, Some(1.0), "start: the scene's value");
        for bad in [0, 65, -3] {
            // rejected as other out-of-range integers are: the instance stays usable
            assert_eq!(i.set_integer(&[t], &[bad]), fmi2Discard, "threads = {bad}");
            let msg = last(&log);
            assert!(msg.contains("threads") && msg.contains(&bad.to_string()), "{msg}");
        }
        assert_eq!(i.set_integer(&[t], &[threads]), fmi2OK);
        init(&mut i);
        let mut got = [0];
        assert_eq!(i.get_integer(&[t], &mut got), fmi2OK);
        assert_eq!(got[0], threads);
        assert_eq!(i.simulation().unwrap().model.threads, threads as usize);
        assert_eq!(i.set_integer(&[t], &[1]), fmi2Error, "fixed: refused after initialization");
        i.reset();
        assert_eq!(i.set_integer(&[t], &[threads]), fmi2OK);
        init(&mut i);
        let z = vr(&i, "tip.z");
        runs.push(steps(&mut i, 0, 5, 1e-3, z));
    }
    // the two element loops sum the element contributions in a different order: round-off
    for (a, b) in runs[0].iter().zip(&runs[1]) {
        assert!((a - b).abs() <= 1e-12 * a.abs(), "{a} vs {b}");
    }
}

/// On a model of more than 10,000 unknowns `threads` also runs the Cholesky factorization on
/// the instance's pool: the steps agree with one thread's to round-off, and freeing the
/// instance joins the pool's threads.
#[test]
fn threads_parameter_runs_the_factorization_of_large_models_in_parallel() {
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let (mut i, _log) = refined_iso(42, &format!("threads-factor-{threads}"));
        let t = vr(&i, "threads");
        assert_eq!(i.set_integer(&[t], &[threads]), fmi2OK);
        init(&mut i);
        assert!(i.simulation().unwrap().model.free.len() >= ancf_shell::linsolve::PARALLEL_MIN_UNKNOWNS);
        let z = vr(&i, "tip.z");
        runs.push(steps(&mut i, 0, 3, 1e-3, z));
    }
    for (a, b) in runs[0].iter().zip(&runs[1]) {
        assert!((a - b).abs() <= 1e-10 * a.abs(), "{a} vs {b}");
    }
}
