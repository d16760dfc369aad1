//! A model too large for the memory is refused with one error that names the estimate and the
//! limit, before its large buffers are allocated: from the library (before the model is built,
//! and with the fill of the factorization), from the CLI in a process under an address-space
//! limit (exit status 1, not an abort), from the FMU (`fmi2Instantiate`, what `Instance::new`
//! logs; `fmi2ExitInitializationMode` with the `memory_limit` parameter) and the packager still
//! packages it.

use ancf_shell::fmi_internals::{Instance, Logger, Sink};
use ancf_shell::model::Model;
use ancf_shell::{MemoryError, ModelError, Scene, Simulation};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scene(name: &str, sets: &[&str]) -> Scene {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Scene::load(&root().join("fmu/scenes").join(name), &sets).unwrap()
}

const HUGE: [&str; 2] = ["mesh.plate.nx=4096", "mesh.plate.ny=4096"];

/// `ancf-shell run iso_plate_static.json` with `sets`, in a process whose address space is
/// limited to `bytes` (RLIMIT_AS, as `ulimit -v`).
fn run_limited(sets: &[&str], bytes: u64) -> std::process::Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ancf-shell"));
    cmd.args(["run", "fmu/scenes/iso_plate_static.json", "--quiet"]).current_dir(root());
    for s in sets {
        cmd.args(["--set", s]);
    }
    let rl = libc::rlimit { rlim_cur: bytes as libc::rlim_t, rlim_max: bytes as libc::rlim_t };
    // SAFETY: setrlimit is async-signal-safe and the closure touches nothing else.
    unsafe {
        cmd.pre_exec(move || {
            if libc::setrlimit(libc::RLIMIT_AS, &rl) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    cmd.output().unwrap()
}

#[test]
fn the_cli_refuses_a_huge_mesh_under_an_address_space_limit_and_exits_with_1() {
    let out = run_limited(&HUGE, 2 << 30);
    let err = String::from_utf8_lossy(&out.stderr);
    println!("{err}");
    assert_eq!(out.status.code(), Some(1), "not a clean exit: {:?} {err}", out.status);
    assert_eq!(err.trim().lines().count(), 1, "not one line: {err}");
    for want in ["ancf-shell: the model needs an estimated", "GiB", "element data", "RLIMIT_AS (ulimit -v)"] {
        assert!(err.contains(want), "no {want:?} in {err}");
    }
    // a model that fits runs under the same limit
    let ok = run_limited(&[], 2 << 30);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(String::from_utf8_lossy(&ok.stdout).contains("final        t = 1\n"));
}

#[test]
fn the_cli_reports_the_scene_limit() {
    let out = run_limited(&["mesh.plate.nx=64", "mesh.plate.ny=64", "memory_limit=16"], 8 << 30);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("more than the scene's memory_limit of 16.0 MiB"), "{err}");
}

#[test]
fn the_library_refuses_before_building_and_with_the_fill() {
    // before the model is built: from the mesh size alone, at once
    let t0 = std::time::Instant::now();
    let e = Model::new(&scene("iso_plate_static.json", &HUGE)).unwrap_err();
    assert!(t0.elapsed().as_secs_f64() < 1.0);
    let ModelError::Memory(MemoryError::TooLarge { estimate, limit }) = &e else { panic!("{e}") };
    assert!(estimate.total() > 100 << 30 && estimate.total() > limit.bytes, "{e}");
    // with the fill: a limit between the estimate before the build and the one with the fill
    let sets = ["mesh.plate.nx=64", "mesh.plate.ny=64"];
    let sim = Simulation::new(&scene("iso_plate_static.json", &sets)).unwrap();
    let (before, after) = (sim.model.memory_estimate().total(), sim.memory_estimate().total());
    println!("64x64: {before} bytes before the build, {after} with the fill");
    assert!(before < after);
    let mut limited = scene("iso_plate_static.json", &sets);
    limited.memory_limit = Some((before + after) as f64 / 2.0 / 1048576.0);
    Model::new(&limited).unwrap();
    let e = Simulation::new(&limited).err().expect("refused with the fill");
    assert!(e.to_string().contains("factorization") && e.to_string().contains("memory_limit"), "{e}");
}

#[test]
fn an_unsymmetric_tangent_counts_the_lu_factorization() {
    let mut damped =
        scene("iso_plate_static.json", &["mesh.plate.nx=16", "mesh.plate.ny=16", "structural_damping=0.05"]);
    // the Krylov solver (the default at this size) needs its copies of the matrix and its basis
    // instead: a few matrices' worth, no LU part
    let sim = Simulation::new(&damped).unwrap();
    let (krylov, values) = (sim.memory_estimate().part("Krylov solver"), sim.memory_estimate().part("matrix values"));
    assert!(krylov > values && krylov < 4 * values, "{:?}", sim.memory_estimate());
    assert_eq!(sim.memory_estimate().part("LU factorization"), 0);
    damped.unsymmetric_solver = ancf_shell::scene::UnsymmetricSolver::Lu;
    let sim = Simulation::new(&damped).unwrap();
    let lu = sim.memory_estimate().part("LU factorization");
    assert!(lu > 0, "{:?}", sim.memory_estimate());
    let mut limited = damped.clone();
    limited.memory_limit = Some((sim.memory_estimate().total() - lu / 2) as f64 / 1048576.0);
    let e = Simulation::new(&limited).err().expect("refused for the LU factorization");
    assert!(e.to_string().contains("LU factorization"), "{e}");
    // within the estimate, the LU factorization it counts is allowed
    limited.memory_limit = Some(1.05 * sim.memory_estimate().total() as f64 / 1048576.0);
    Simulation::new(&limited).unwrap().solve_static(|_, _| {}).unwrap();
    // symmetric: no LU part
    let plain = Simulation::new(&scene("iso_plate_static.json", &["mesh.plate.nx=16", "mesh.plate.ny=16"])).unwrap();
    assert_eq!(plain.memory_estimate().part("LU factorization"), 0);
}

fn instance(text: &str, tag: &str) -> Result<Instance, String> {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("memory-fmu-{tag}")).join("resources");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("scene.json"), text).unwrap();
    let log = Logger::new(Sink::C { logger: None, env: std::ptr::null_mut() }, "m", false);
    Instance::new(log, &dir, None, None).map_err(|e| e.0)
}

#[test]
fn the_fmu_refuses_a_huge_mesh_at_instantiation() {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("fmu/scenes/iso_plate_static.json")).unwrap())
            .unwrap();
    v["mesh"]["plate"]["nx"] = 4096.into();
    v["mesh"]["plate"]["ny"] = 4096.into();
    let e = instance(&v.to_string(), "huge").err().expect("refused");
    assert!(e.contains("needs an estimated") && e.contains("GiB"), "{e}");
    // the packager packages it (the FMU may run on a larger machine) and says why it did not
    // build the model
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("memory-package");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("huge.json"), v.to_string()).unwrap();
    std::fs::write(dir.join("lib.so"), b"not a library").unwrap();
    let info =
        ancf_shell_tools::package::package(&dir.join("huge.json"), &dir.join("lib.so"), &dir.join("huge.fmu")).unwrap();
    assert!(info.note.as_deref().is_some_and(|n| n.contains("needs an estimated")), "{:?}", info.note);
    assert!(dir.join("huge.fmu").is_file());
}

#[test]
fn the_fmu_parameter_limits_the_model_at_the_end_of_initialization() {
    use ancf_shell::fmi_internals::types::*;
    use std::sync::{Arc, Mutex};
    let text = std::fs::read_to_string(root().join("fmu/scenes/iso_plate_static.json")).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("memory-param").join("resources");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("scene.json"), &text).unwrap();
    let log: Arc<Mutex<Vec<String>>> = Arc::default();
    let l = log.clone();
    let sink = Sink::Rust(Box::new(move |_, _, m| l.lock().unwrap().push(m.to_string())));
    let mut i = Instance::new(Logger::new(sink, "p", false), &dir, None, None).unwrap();
    let var = i.table().by_name("memory_limit").expect("a memory_limit parameter");
    assert_eq!(var.start, Some(0.0));
    let vr = var.vr;
    assert_eq!(i.set_real(&[vr], &[0.01]), fmi2OK);
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.exit_initialization_mode(), fmi2Error);
    let msg = log.lock().unwrap().last().cloned().unwrap_or_default();
    assert!(msg.contains("needs an estimated") && msg.contains("memory_limit of 10.2 KiB"), "{msg}");
    // back to 0 (none): the model is built
    assert_eq!(i.reset(), fmi2OK);
    assert_eq!(i.set_real(&[vr], &[0.0]), fmi2OK);
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.exit_initialization_mode(), fmi2OK);
    // a scene's own limit applies from the instantiation on
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["memory_limit"] = 0.01.into();
    std::fs::write(dir.join("scene.json"), v.to_string()).unwrap();
    let sink = Sink::Rust(Box::new(|_, _, _| {}));
    let e = Instance::new(Logger::new(sink, "q", false), &dir, None, None).err().expect("refused at instantiation");
    assert!(e.0.contains("memory_limit of 10.2 KiB"), "{}", e.0);
}

#[test]
fn an_lu_fallback_beyond_the_limit_is_refused_and_the_increment_cut_back() {
    // one load increment of the 32x32 plate makes the tangent indefinite: Cholesky fails and
    // the LU factorization takes over (about 170 MB); under a limit of 60 MiB it is refused
    // and the increment is halved instead, to the same solution
    let sets = ["mesh.plate.nx=32", "mesh.plate.ny=32", "analysis.static.load_steps=1"];
    let tip = |limit: Option<f64>| {
        let mut s = scene("iso_plate_static.json", &sets);
        s.memory_limit = limit;
        let mut sim = Simulation::new(&s).unwrap();
        sim.solve_static(|_, _| {}).unwrap();
        (sim.outputs()[2], sim.stats.cutbacks)
    };
    let (free, cut_free) = tip(None);
    let (limited, cut_limited) = tip(Some(60.0));
    println!("tip z {free} ({cut_free} cut-backs) / {limited} ({cut_limited} under 60 MiB)");
    assert_eq!(cut_free, 0);
    assert!(cut_limited >= 1);
    assert!((free - limited).abs() < 1e-6, "{free} vs {limited}");
}
