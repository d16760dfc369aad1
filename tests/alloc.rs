//! The time-stepping hot loop does not allocate: a counting global allocator around steps of
//! the bundled scenes after warm-up (Cholesky path: Iso plate; with the default Jacobian reuse;
//! the exact tangent by GMRES; not the exact tangent by LU, whose numeric factorization in faer
//! allocates).

use ancf_shell::{Scene, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
thread_local! {
    /// Allocations made by this thread (tests run on parallel threads).
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count_steps(scene: &str, sets: &[&str], steps: usize) -> usize {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fmu/scenes").join(scene);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let scene = Scene::load(&path, &sets).unwrap();
    let mut sim = Simulation::new(&scene).unwrap();
    let dt = sim.dynamic_spec().unwrap().dt;
    sim.initialize().unwrap();
    for _ in 0..5 {
        sim.advance(dt).unwrap();
    }
    let before = allocs();
    for _ in 0..steps {
        sim.advance(dt).unwrap();
    }
    allocs() - before
}

#[test]
fn stepping_allocates_nothing() {
    let n = count_steps("iso_plate.json", &[], 50);
    eprintln!("allocations in 50 Chrono-compatible Iso steps: {n}");
    assert_eq!(n, 0);
    let n = count_steps(
        "iso_plate.json",
        &["analysis.dynamic.integrator.jacobian=reuse", "analysis.dynamic.integrator.alpha=-0.1"],
        50,
    );
    eprintln!("allocations in 50 Iso steps, HHT alpha -0.1, Jacobian reuse: {n}");
    assert_eq!(n, 0);
    // error control: estimate, filter solve, refused steps and the controller
    let n = count_steps(
        "iso_plate.json",
        &[
            "analysis.dynamic.integrator.alpha=-0.05",
            "analysis.dynamic.integrator.initial_acceleration=consistent",
            "analysis.dynamic.integrator.error_tolerance=1e-3",
        ],
        50,
    );
    eprintln!("allocations in 50 error-controlled Iso advances: {n}");
    assert_eq!(n, 0);
    // the exact (unsymmetric, damped) tangent by GMRES on the symmetric part's Cholesky factor
    let n =
        count_steps("iso_plate.json", &["analysis.dynamic.integrator.tangent=exact", "unsymmetric_solver=krylov"], 50);
    eprintln!("allocations in 50 Iso steps, exact tangent by GMRES: {n}");
    assert_eq!(n, 0);
    let n = count_steps("ort_cylinder.json", &[], 20);
    eprintln!("allocations in 20 Ort cylinder steps: {n}");
    assert_eq!(n, 0);
}

/// The Iso plate's model (scene overrides `sets`), its assembly and a linear solver (the
/// nested dissection offered, on `threads` threads), the matrix assembled at the reference state
/// and factorized once: (model, assembly, solver, coordinates, velocities, forces, EAS).
#[allow(clippy::type_complexity)]
fn plate_system(
    sets: &[&str],
    threads: usize,
) -> (
    ancf_shell::model::Model,
    ancf_shell::assembly::Assembly,
    ancf_shell::linsolve::LinearSolver,
    [Vec<f64>; 3],
    Vec<[f64; 5]>,
) {
    use ancf_shell::assembly::Assembly;
    use ancf_shell::linsolve::{LinearSolver, Method};
    use ancf_shell::model::Model;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fmu/scenes/iso_plate.json");
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let model = Model::new(&Scene::load(&path, &sets).unwrap()).unwrap();
    let mut asm = Assembly::new(&model).expect("assembly");
    let mut lin = LinearSolver::with_method(asm.n, &asm.col_ptr, &asm.row_idx, Method::Auto).unwrap();
    ancf_shell::ordering::offer(&model, &mut lin);
    lin.set_threads(threads);
    let x = model.reference_state();
    let v = vec![0.0; x.len()];
    let mut f = vec![0.0; x.len()];
    let mut eas = vec![[0.0; 5]; model.elements.len()];
    asm.internal(&model, (&x, &v), Some(ancf_shell::assembly::TangentWeights::STIFFNESS), &mut eas, &mut f).unwrap();
    lin.factorize(&asm.vals, true).unwrap();
    (model, asm, lin, [x, v, f], eas)
}

#[test]
fn factorization_and_solve_allocate_nothing() {
    let (model, mut asm, mut lin, [x, v, mut f], mut eas) = plate_system(&[], 1);
    let mut rhs = vec![1.0; asm.n];
    let a0 = allocs();
    asm.internal(&model, (&x, &v), Some(ancf_shell::assembly::TangentWeights::STIFFNESS), &mut eas, &mut f).unwrap();
    let a1 = allocs();
    lin.factorize(&asm.vals, true).unwrap();
    let a2 = allocs();
    lin.solve(&mut rhs).unwrap();
    let a3 = allocs();
    eprintln!("allocations: assembly {}, factorization {}, solve {}", a1 - a0, a2 - a1, a3 - a2);
    assert_eq!((a1 - a0, a3 - a2), (0, 0));
}

/// The split factorization's solve (two threads, nested dissection) allocates nothing on the
/// calling thread either.
#[test]
fn split_solve_allocates_nothing() {
    let (_, asm, mut lin, _, _) = plate_system(&["mesh.plate.nx=32", "mesh.plate.ny=32"], 2);
    let mut rhs = vec![1.0; asm.n];
    lin.solve(&mut rhs).unwrap();
    lin.factorize(&asm.vals, true).unwrap();
    assert_eq!(lin.stats.split_llt, 2, "6,336 unknowns on two threads: the split runs");
    let a0 = allocs();
    lin.solve(&mut rhs).unwrap();
    assert_eq!(allocs() - a0, 0);
}

/// `fmi2DoStep` through the FMU adapter allocates nothing either (after the first steps): the
/// rollback copy of the state lives in buffers of the instance.
#[test]
fn fmu_do_step_allocates_nothing() {
    use ancf_shell::fmi_internals::types::fmi2OK;
    use ancf_shell::fmi_internals::{Instance, Logger, Sink};
    for (scene, dt) in [("iso_plate.json", 1e-3), ("ort_cylinder.json", 2e-3)] {
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("alloc-{scene}")).join("resources");
        std::fs::create_dir_all(&dir).unwrap();
        let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fmu/scenes").join(scene);
        std::fs::copy(&src, dir.join(scene)).unwrap();
        let sink = Sink::C { logger: None, env: std::ptr::null_mut() };
        let mut inst = Instance::new(Logger::new(sink, "alloc", false), &dir, None, None).unwrap();
        assert_eq!(inst.setup_experiment(None, 0.0, None), fmi2OK);
        assert_eq!(inst.enter_initialization_mode(), fmi2OK);
        assert_eq!(inst.exit_initialization_mode(), fmi2OK);
        let mut t = 0.0;
        for _ in 0..5 {
            assert_eq!(inst.do_step(t, dt), fmi2OK);
            t = inst.time();
        }
        let before = allocs();
        for _ in 0..20 {
            assert_eq!(inst.do_step(t, dt), fmi2OK);
            t = inst.time();
        }
        let n = allocs() - before;
        eprintln!("allocations in 20 fmi2DoStep calls of {scene}: {n}");
        assert_eq!(n, 0);
    }
}
