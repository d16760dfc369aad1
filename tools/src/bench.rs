//! Benchmarks (`ancf-shell bench ...`): release build, warm-up, repeats, median and spread,
//! the CPU named. Results are written to BENCHMARKS.md by hand from this output, with the
//! command that regenerates them.

use ancf_shell::element::{evaluate, ElementOutput, ElementRef, EvalRequest, Quadrature, Remedies, Workspace};
use ancf_shell::material::Material;
use ancf_shell::math::*;
use ancf_shell::section::{Layer, Section};
use std::time::Instant;

/// CPU model name from /proc/cpuinfo.
pub fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Median and (min, max) of repeated timings.
pub use ancf_shell::run::thread_cpu_seconds;

/// Seconds since the first call (monotonic wall clock).
fn wall_seconds() -> f64 {
    static T0: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    T0.get_or_init(Instant::now).elapsed().as_secs_f64()
}

pub fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

fn element(layers: usize, damping: f64) -> (ElementRef, [V3; 8], [V3; 8]) {
    let m = Material { e: [2e8, 1e8, 1e8], nu: [0.3; 3], g: [3.84615e7; 3], rho: 500.0 };
    let section = Section {
        layers: (0..layers)
            .map(|k| Layer {
                material: m.clone(),
                thickness: 0.01 / layers as f64,
                angle: if k % 2 == 0 { 0.35 } else { -0.35 },
            })
            .collect(),
        damping,
    };
    let xy = [[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1]];
    let mut q0 = [[0.0; 3]; 8];
    for k in 0..4 {
        q0[2 * k] = [xy[k][0], xy[k][1], 0.0];
        q0[2 * k + 1] = [0.0, 0.0, 1.0];
    }
    let er = ElementRef::new(&q0, &section, Quadrature::default(), Remedies::default()).unwrap();
    let rot = rotation_axis_angle(&[0.2, 1.0, 0.3], 0.4);
    let mut q = q0;
    let mut qd = [[0.0; 3]; 8];
    for j in 0..8 {
        q[j] = matvec(&rot, &add(&q0[j], &[0.002 * (j as f64).sin(), 0.001 * (j as f64).cos(), 0.003]));
        qd[j] = [0.1 * (j as f64).cos(), 0.05, -0.02 * j as f64];
    }
    (er, q, qd)
}

/// Microseconds of thread CPU time per element call for `layers` plies: force only, force +
/// exact tangent, force + symmetric tangent (the same computation when undamped).
pub fn kernel_timing(layers: usize, damping: f64, calls: usize, repeats: usize) -> [(f64, f64, f64); 3] {
    let (er, q, qd) = element(layers, damping);
    let mut ws = Workspace::new(er.points.len());
    // as in a run: the strain energy only when an output asks for it
    ws.want_energy = false;
    // as the assembly asks: a symmetric tangent's upper triangle, which its scatter reads
    ws.upper_only = true;
    let mut alpha = vec![[0.0; 5]; layers];
    let mut out = Box::<ElementOutput>::default();
    let mut run = |want_h: bool, symmetric: bool| {
        let mut times = Vec::new();
        for r in 0..repeats + 1 {
            let t0 = thread_cpu_seconds();
            for _ in 0..calls {
                evaluate(
                    &er,
                    &EvalRequest { q: &q, qd: &qd, ck: 1.0, cd: 0.01, want_tangent: want_h, symmetric, next: None },
                    &mut ws,
                    &mut alpha,
                    &mut out,
                )
                .unwrap();
                std::hint::black_box(&out);
            }
            if r > 0 {
                times.push((thread_cpu_seconds() - t0) * 1e6 / calls as f64);
            }
        }
        stats(times)
    };
    [run(false, false), run(true, false), run(true, true)]
}

use ancf_shell::assembly::{Assembly, TangentWeights};
use ancf_shell::linsolve::Method;

use ancf_shell::linsolve::LinearSolver;
use ancf_shell::model::Model;
use ancf_shell::scene::Scene;
use ancf_shell::Simulation;
use serde_json::json;

/// Chrono's ANCF shell benchmark strip: 1 x 0.1 x 0.01 m, rho 500, E 2.1e7, nu 0.3, no damping,
/// x = 0 edge clamped, D along +y, gravity -9.8 along y, `n` elements in a row, dt 1e-4,
/// HHT alpha -0.2, abstol 1e-5.
pub fn strip_scene(n: usize, jacobian: &str) -> Scene {
    Scene::from_value(json!({
        "name": format!("strip_{n}"),
        "mesh": { "plate": { "x_axis": [1.0, 0.0, 0.0], "y_axis": [0.0, 0.0, -1.0], "length_x": 1.0, "length_y": 0.1, "nx": n, "ny": 1 } },
        "materials": { "m": { "isotropic": { "E": 2.1e7, "nu": 0.3, "rho": 500.0 } } },
        "layers": [ { "material": "m", "thickness": 0.01 } ],
        "gravity": [0.0, -9.8, 0.0],
        "node_sets": { "clamp": { "box": { "min": [-1e-9, -1.0, -1.0], "max": [1e-9, 1.0, 1.0] } } },
        "constraints": [ { "fix": { "set": "clamp" } } ],
        "analysis": { "dynamic": { "t_end": 1.0, "dt": 1e-4, "integrator": { "alpha": -0.2, "abstol": 1e-5, "jacobian": jacobian } } }
    }))
    .expect("strip scene")
}

/// (ms per step median, min, max; Newton iterations per step) over `repeats` runs of 100 timed
/// steps after 10 warm-up steps.
pub fn strip_timing(n: usize, jacobian: &str, repeats: usize) -> ((f64, f64, f64), f64) {
    let mut times = Vec::new();
    let mut its = 0.0;
    for _ in 0..repeats {
        let mut sim = Simulation::new(&strip_scene(n, jacobian)).expect("strip model");
        sim.initialize().expect("initial state");
        for _ in 0..10 {
            sim.advance(1e-4).expect("warm-up step");
        }
        let i0 = sim.stats.newton_iterations;
        let t0 = Instant::now();
        for _ in 0..100 {
            sim.advance(1e-4).expect("step");
        }
        times.push(t0.elapsed().as_secs_f64() * 1e3 / 100.0);
        its = (sim.stats.newton_iterations - i0) as f64 / 100.0;
    }
    (stats(times), its)
}

/// A clamped square plate of `n` x `n` elements with a corner load (static model).
pub fn square_plate(n: usize, threads: usize) -> Scene {
    Scene::from_value(json!({
        "mesh": { "plate": { "length_x": 1.0, "length_y": 1.0, "nx": n, "ny": n } },
        "materials": { "m": { "isotropic": { "E": 2.1e8, "nu": 0.3, "rho": 500.0 } } },
        "layers": [ { "material": "m", "thickness": 0.01 } ],
        "node_sets": { "clamp": { "box": { "min": [-1e-9, -1.0, -1.0], "max": [1e-9, 2.0, 1.0] } },
                       "tip": { "nearest": [1.0, 1.0, 0.0] } },
        "constraints": [ { "fix": { "set": "clamp" } } ],
        "loads": [ { "nodal_force": { "set": "tip", "force": [0.0, 0.0, -5.0] } } ],
        "analysis": { "static": {} },
        "threads": threads
    }))
    .expect("plate scene")
}

/// Peak resident memory of this process (MiB), from /proc/self/status.
pub fn peak_memory_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM")).and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// The clamped plate's static system at the reference state, assembled and factorized once
/// (the symbolic analysis done): what the iteration benchmarks time again.
struct PlateSystem {
    model: Model,
    asm: Assembly,
    lin: LinearSolver,
    /// Coordinates, velocities (zero), internal force, EAS parameters.
    x: Vec<f64>,
    v: Vec<f64>,
    f: Vec<f64>,
    eas: Vec<[f64; 5]>,
}

impl PlateSystem {
    fn new(n: usize, threads: usize) -> PlateSystem {
        let model = Model::new(&square_plate(n, threads)).expect("model");
        let mut asm = Assembly::new(&model).expect("assembly");
        let mut lin =
            LinearSolver::with_method(asm.n, &asm.col_ptr, &asm.row_idx, Method::Auto).expect("linear solver");
        ancf_shell::ordering::offer(&model, &mut lin);
        let x = model.reference_state();
        let v = vec![0.0; x.len()];
        let mut f = vec![0.0; x.len()];
        let mut eas = vec![[0.0; 5]; model.elements.len() * model.section.layers.len()];
        asm.internal(&model, (&x, &v), Some(TangentWeights::STIFFNESS), &mut eas, &mut f).expect("assembly");
        lin.factorize(&asm.vals, true).expect("factorization");
        PlateSystem { model, asm, lin, x, v, f, eas }
    }
}

/// One Newton iteration of the square plate split into parts (s of thread CPU time; element
/// evaluation in wall time when `threads` > 1; median of `repeats`):
/// (unknowns, element evaluation + assembly, numeric factorization, solve, set-up, peak MiB).
pub fn plate_iteration(n: usize, threads: usize, repeats: usize) -> (usize, f64, f64, f64, f64, f64) {
    let t_setup = Instant::now();
    // the first factorization includes the symbolic analysis: counted as set-up
    let PlateSystem { model, mut asm, mut lin, x, v, mut f, mut eas } = PlateSystem::new(n, threads);
    let setup = t_setup.elapsed().as_secs_f64();
    let (mut te, mut tf, mut ts) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeats {
        // thread CPU time with one thread (robust to machine load); wall time with more
        let clock = |threads: usize| if threads == 1 { thread_cpu_seconds() } else { wall_seconds() };
        let t0 = clock(threads);
        asm.internal(&model, (&x, &v), Some(TangentWeights::STIFFNESS), &mut eas, &mut f).expect("assembly");
        te.push(clock(threads) - t0);
        let t1 = thread_cpu_seconds();
        lin.factorize(&asm.vals, true).expect("factorization");
        tf.push(thread_cpu_seconds() - t1);
        let mut rhs: Vec<f64> = model.free.iter().map(|&g| 1.0 + f[g]).collect();
        let t2 = thread_cpu_seconds();
        lin.solve(&mut rhs).expect("solve");
        ts.push(thread_cpu_seconds() - t2);
    }
    (asm.n, stats(te).0, stats(tf).0, stats(ts).0, setup, peak_memory_mib())
}

/// Factorization + solve of the clamped plate's tangent (n x n elements) by each linear-solver
/// method, round-robin over the methods so that load drift hits them alike, timed in thread
/// CPU time: (unknowns, median
/// microseconds per factorization and solve for dense, sparse supernodal, sparse simplicial,
/// profile).
pub fn linear_timing(n: usize, repeats: usize) -> (usize, [f64; 4]) {
    let model = Model::new(&square_plate(n, 1)).expect("model");
    let mut asm = Assembly::new(&model).expect("assembly");
    let x = model.reference_state();
    let v = vec![0.0; x.len()];
    let mut f = vec![0.0; x.len()];
    let mut eas = vec![[0.0; 5]; model.elements.len() * model.section.layers.len()];
    asm.internal(&model, (&x, &v), Some(TangentWeights::STIFFNESS), &mut eas, &mut f).expect("assembly");
    let methods = [Method::Dense, Method::Supernodal, Method::Simplicial, Method::Profile];
    let mut solvers: Vec<LinearSolver> = methods
        .iter()
        .map(|&m| LinearSolver::with_method(asm.n, &asm.col_ptr, &asm.row_idx, m).expect("linear solver"))
        .collect();
    let rhs0: Vec<f64> = (0..asm.n).map(|i| 1.0 + (i % 7) as f64).collect();
    let mut rhs = rhs0.clone();
    for s in &mut solvers {
        // warm-up (symbolic analysis, buffers)
        s.factorize(&asm.vals, true).expect("factorization");
    }
    let mut times = vec![Vec::new(); methods.len()];
    // enough calls per sample for ~1 ms
    let inner = (200_000 / (asm.n * asm.n / 10 + 100)).clamp(1, 200);
    for _ in 0..repeats {
        for (k, s) in solvers.iter_mut().enumerate() {
            let t0 = thread_cpu_seconds();
            for _ in 0..inner {
                s.factorize(&asm.vals, true).expect("factorization");
                rhs.copy_from_slice(&rhs0);
                s.solve(&mut rhs).expect("solve");
            }
            times[k].push(1e6 * (thread_cpu_seconds() - t0) / inner as f64);
        }
    }
    let med: Vec<f64> = times.into_iter().map(|t| stats(t).0).collect();
    (asm.n, [med[0], med[1], med[2], med[3]])
}

/// Least-squares slope of log(y) against log(x).
pub fn growth_exponent(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let mx = lx.iter().sum::<f64>() / n;
    let my = ly.iter().sum::<f64>() / n;
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// One run of `steps` steps of `dt` through the FMU adapter (`adapter`) or on a bare
/// [`Simulation`], set-up included; returns the thread CPU seconds of the steps.
pub fn fmu_steps_once(scene_path: &std::path::Path, adapter: bool, dt: f64, steps: usize) -> f64 {
    use ancf_shell::fmi_internals::{Instance, Logger, Sink};
    use ancf_shell::Simulation;
    if adapter {
        let dir = std::env::temp_dir().join(format!("ancf-bench-fmu1-{}", std::process::id())).join("resources");
        std::fs::create_dir_all(&dir).expect("temp dir");
        std::fs::copy(scene_path, dir.join(scene_path.file_name().expect("scene file"))).expect("copy scene");
        let sink = Sink::C { logger: None, env: std::ptr::null_mut() };
        let mut inst = Instance::new(Logger::new(sink, "bench", false), &dir, None, None).expect("instance");
        inst.setup_experiment(None, 0.0, None);
        inst.enter_initialization_mode();
        inst.exit_initialization_mode();
        let c0 = thread_cpu_seconds();
        for k in 0..steps {
            inst.do_step(k as f64 * dt, dt);
        }
        let t = thread_cpu_seconds() - c0;
        let _ = std::fs::remove_dir_all(dir.parent().expect("parent"));
        t
    } else {
        let scene = Scene::load(scene_path, &[]).expect("scene");
        let mut sim = Simulation::new(&scene).expect("model");
        sim.initialize().expect("initial state");
        let c0 = thread_cpu_seconds();
        for _ in 0..steps {
            sim.advance(dt).expect("step");
        }
        thread_cpu_seconds() - c0
    }
}

/// Thread CPU seconds of `steps` communication steps of `dt` through the FMU adapter
/// ([`ancf_shell::fmi_internals::Instance::do_step`], no logger) and of the same steps on a bare
/// [`Simulation`] (`advance`), `repeats` times, alternating which goes first: (median adapter,
/// median bare).
pub fn fmu_adapter_timing(scene_path: &std::path::Path, dt: f64, steps: usize, repeats: usize) -> (f64, f64) {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for r in 0..repeats {
        for adapter in [r % 2 == 0, r % 2 == 1] {
            let t = fmu_steps_once(scene_path, adapter, dt, steps);
            if adapter {
                a.push(t)
            } else {
                b.push(t)
            }
        }
    }
    (stats(a).0, stats(b).0)
}

/// The memory of the clamped square plate of `n` x `n` elements solved statically in one load
/// step, with `structural_damping` (a damped plate is factorized by LU): (unknowns, the estimate
/// before the model is built, the estimate with the fill (bytes), the peak resident memory of
/// this process before and after (MiB), whether the solve succeeded). Run it in a fresh
/// process: the peak is the process's.
pub fn memory_once(n: usize, damping: f64) -> Result<(usize, u64, u64, f64, f64, bool), String> {
    let start = peak_memory_mib();
    let mut scene = square_plate(n, 1);
    scene.structural_damping = damping;
    if let ancf_shell::scene::AnalysisSpec::Static(s) = &mut scene.analysis {
        s.load_steps = 1;
    }
    let mut sim = Simulation::new(&scene).map_err(|e| e.to_string())?;
    let before = sim.model.memory_estimate().total();
    let after = sim.memory_estimate().total();
    let ok = sim.solve_static(|_, _| {}).is_ok();
    Ok((sim.model.free.len(), before, after, start, peak_memory_mib(), ok))
}

/// Seconds of wall time of `calls` calls of `f`.
fn wall_of(calls: usize, f: &mut dyn FnMut()) -> f64 {
    let t0 = wall_seconds();
    for _ in 0..calls {
        f();
    }
    (wall_seconds() - t0) / calls as f64
}

/// One element loop with tangent (internal forces + scatter assembly) of the clamped plate of
/// `n` x `n` elements on 1 and on 2 threads, the threshold lifted so that 2 threads run on
/// every mesh: alternating 1- and 2-thread samples of at least ~20 ms each, wall time:
/// (elements, median seconds per assembly on 1 thread, on 2 threads).
pub fn threads_timing(n: usize, repeats: usize) -> (usize, f64, f64) {
    let model = Model::new(&square_plate(n, 2)).expect("model");
    let mut asm = Assembly::new(&model).expect("assembly");
    asm.min_per_thread = 1;
    let x = model.reference_state();
    let v = vec![0.0; x.len()];
    let mut f = vec![0.0; x.len()];
    let mut eas = vec![[0.0; 5]; model.elements.len() * model.section.layers.len()];
    let nel = model.elements.len();
    // ~5 us per element and call: enough calls for ~20 ms per sample
    let calls = (4000 / nel).max(1);
    let mut times = [Vec::new(), Vec::new()];
    for r in 0..repeats + 1 {
        for k in [r % 2, 1 - r % 2] {
            asm.threads = k + 1;
            let mut one = || {
                asm.internal(&model, (&x, &v), Some(TangentWeights::STIFFNESS), &mut eas, &mut f).expect("assembly");
            };
            let t = wall_of(calls, &mut one);
            if r > 0 {
                times[k].push(t);
            }
        }
    }
    let [t1, t2] = times;
    (nel, stats(t1).0, stats(t2).0)
}

/// One Newton iteration (assembly with tangent, numeric factorization, solve) of the clamped
/// plate of `n` x `n` elements with the element loop on 1 and on 2 threads (the library's
/// threshold applies), alternating, wall time: (unknowns, median seconds on 1 thread, on 2).
pub fn iteration_threads(n: usize, repeats: usize) -> (usize, f64, f64) {
    let PlateSystem { model, mut asm, mut lin, x, v, mut f, mut eas } = PlateSystem::new(n, 2);
    let mut times = [Vec::new(), Vec::new()];
    for r in 0..repeats {
        for k in [r % 2, 1 - r % 2] {
            asm.threads = k + 1;
            lin.set_threads(k + 1);
            let mut one = || {
                asm.internal(&model, (&x, &v), Some(TangentWeights::STIFFNESS), &mut eas, &mut f).expect("assembly");
                lin.factorize(&asm.vals, true).expect("factorization");
                let mut rhs: Vec<f64> = model.free.iter().map(|&g| 1.0 + f[g]).collect();
                lin.solve(&mut rhs).expect("solve");
            };
            times[k].push(wall_of(1, &mut one));
        }
    }
    let [t1, t2] = times;
    (asm.n, stats(t1).0, stats(t2).0)
}

/// The clamped plate's numeric Cholesky factorization under the approximate minimum degree and
/// the nested-dissection ordering, on 1 and 2 threads, alternating, wall time:
/// (unknowns, factor values [AMD, ND], median seconds [[AMD 1, AMD 2], [ND 1, ND 2]]).
pub fn ordering_timing(n: usize, repeats: usize) -> (usize, [u64; 2], [[f64; 2]; 2]) {
    let PlateSystem { model, asm, .. } = PlateSystem::new(n, 2);
    let node_of: Vec<usize> = model.free.iter().map(|&g| g / 6).collect();
    let nd = ancf_shell::ordering::nested_dissection(&model.mesh.positions, &model.mesh.elements, &node_of)
        .expect("memory for the dissection");
    // one solver per ordering and thread count, so that no pool is rebuilt between samples
    let mut solvers: Vec<LinearSolver> = (0..4)
        .map(|i| {
            let mut s = LinearSolver::with_method(asm.n, &asm.col_ptr, &asm.row_idx, Method::Auto).expect("solver");
            if i >= 2 {
                s.set_ordering(nd.perm.clone(), nd.split);
            }
            s.set_threads(1 + i % 2);
            s
        })
        .collect();
    let mut values = [0; 2];
    for (i, s) in solvers.iter_mut().enumerate() {
        // the one-thread factors (the split adds its separator blocks)
        let v = s.analyze().expect("analysis").values;
        if i % 2 == 0 {
            values[i / 2] = v;
        }
        s.factorize(&asm.vals, true).expect("factorization");
    }
    // every solver gives the first one's solution
    let b: Vec<f64> = (0..asm.n).map(|i| 1.0 + (i as f64 * 0.37).sin()).collect();
    let sols: Vec<Vec<f64>> = solvers
        .iter_mut()
        .map(|s| {
            let mut x = b.clone();
            s.solve(&mut x).expect("solve");
            x
        })
        .collect();
    let scale = sols[0].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    for x in &sols[1..] {
        let d = x.iter().zip(&sols[0]).fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(d <= 1e-8 * scale, "solutions differ by {d:e} (scale {scale:e})");
    }
    let mut times = vec![Vec::new(); 4];
    for r in 0..repeats {
        for i in 0..4 {
            let i = if r % 2 == 0 { i } else { 3 - i };
            let s = &mut solvers[i];
            times[i].push(wall_of(1, &mut || s.factorize(&asm.vals, true).expect("factorization")));
        }
    }
    let med = |i: usize| stats(times[i].clone()).0;
    (asm.n, values, [[med(0), med(1)], [med(2), med(3)]])
}
